#include "balance/wall_layout.h"

#include "util/error.h"

namespace tessera {

PixelRect WallLayout::tile(uint32_t worker) const
{
    return {tileColumn(worker) * tile_width, tileRow(worker) * tile_height, tile_width, tile_height};
}

WallLayout defaultWallFor(uint32_t workers)
{
    if (workers == 0) failInput("a wall needs at least one worker");
    WallLayout wall;
    // Integer test r * r <= K: no floating-point sqrt to round the wrong way.
    for (uint32_t r = 1; uint64_t(r) * r <= workers; ++r)
        if (workers % r == 0) wall.rows = r;
    wall.columns = workers / wall.rows;
    return wall;
}

}  // namespace tessera
