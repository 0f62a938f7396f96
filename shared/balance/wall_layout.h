#pragma once
// The display wall: R x C monitor tiles of equal size, one worker (GPU) per tile.
// Workers are numbered column-major, as the monitors in the dissertation's fig. 3.3:
// worker j = column * rows + row, so 0 is the top-left tile and 1 the one below it.

#include <cstdint>

#include "scene/screen_rect.h"

namespace tessera {

struct WallLayout {
    uint32_t rows = 1;
    uint32_t columns = 1;
    uint32_t tile_width = 960;  // pixels of one monitor
    uint32_t tile_height = 540;

    uint32_t workers() const { return rows * columns; }
    uint32_t screenWidth() const { return columns * tile_width; }
    uint32_t screenHeight() const { return rows * tile_height; }
    uint32_t tileColumn(uint32_t worker) const { return worker / rows; }
    uint32_t tileRow(uint32_t worker) const { return worker % rows; }
    // The pixels of `worker`'s monitor on the full W x H screen.
    PixelRect tile(uint32_t worker) const;
    bool operator==(const WallLayout&) const = default;
};

// The squarest wall of `workers` tiles: rows = the largest divisor of K that is <= sqrt(K),
// columns = K / rows (4 -> 2x2, 6 -> 2x3, 8 -> 2x4, 5 -> 1x5). Throws InputError for 0.
WallLayout defaultWallFor(uint32_t workers);

}  // namespace tessera
