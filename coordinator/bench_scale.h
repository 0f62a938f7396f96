#pragma once
#include <CLI/CLI.hpp>

namespace tessera {

// `tessera bench scale`: the same wall and triangle budget over scenes of growing object
// counts (a scene and its replications), in one table of selection, balancing and drawing
// times and frames/s, for docs/RESULTS.md.
void addBenchScaleCommand(CLI::App& bench);

}  // namespace tessera
