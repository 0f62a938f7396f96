#pragma once
// Who shows each tile of the wall when some workers are gone (fault isolation): a survivor
// takes over a dead worker's tile, receives its pieces and assembles it, so the wall's
// picture stays whole.

#include <cstdint>
#include <vector>

#include "wall/wall_layout.h"

namespace tessera {

// For every tile, the live rank that shows it: its own when live; otherwise, tile by tile
// in order, the live rank showing the fewest tiles so far, the nearest in the tile grid
// (Manhattan) among those, the lowest among those. `live` has bit r set for each live rank
// (at least one). Deterministic: every process computes the same from the same inputs.
std::vector<uint32_t> assignTiles(const WallLayout& wall, uint64_t live);

}  // namespace tessera
