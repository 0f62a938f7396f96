#include "wall/wall_layout.h"

#include "util/error.h"

namespace tessera {

PixelRect WallLayout::tile(uint32_t t) const
{
    return {tileColumn(t) * (tile_width + bezel_x), tileRow(t) * (tile_height + bezel_y), tile_width, tile_height};
}

TileWindow WallLayout::windowOf(uint32_t t) const
{
    if (t < windows.size()) return windows[t];
    PixelRect place = tile(t);
    return {"", int32_t(place.x), int32_t(place.y)};
}

WallLayout defaultWallFor(uint32_t workers)
{
    if (workers == 0) failInput("a wall needs at least one worker");
    WallLayout wall;
    TreeShape shape = squarestShape(workers);
    wall.rows = shape.rows;
    wall.columns = shape.columns;
    return wall;
}

}  // namespace tessera
