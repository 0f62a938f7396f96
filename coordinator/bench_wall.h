#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench wall`: every --balance mode at every worker count over the same camera
// path, side by side in one run; prints the Markdown table for docs/RESULTS.md.
void addBenchWallCommand(CLI::App& bench);

}  // namespace tessera
