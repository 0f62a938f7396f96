#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench simplify`: our LOD prefixes against meshoptimizer's meshopt_simplify on the
// same meshes, time and symmetric Hausdorff error at 50%, 10% and 2% of the triangles;
// prints the Markdown table for docs/RESULTS.md.
void addBenchSimplifyCommand(CLI::App& bench);

}  // namespace tessera
