#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench trace`: what --trace (and --overlay) cost a frame, runs with and without
// interleaved in one process.
void addBenchTraceCommand(CLI::App& bench);

}  // namespace tessera
