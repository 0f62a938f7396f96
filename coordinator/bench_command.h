#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench raster|load|wall|simplify`: the measurements behind docs/RESULTS.md.
void addBenchCommand(CLI::App& app);

}  // namespace tessera
