#pragma once
// The display wall: R x C monitor tiles of equal size, one worker (GPU) per tile, and where
// each tile's window goes. Tiles are numbered column-major, as the monitors of the
// dissertation's fig. 3.3: tile j = column * rows + row, so 0 is the top-left tile and 1 the
// one below it; worker j drives tile j.
//
// Bezel compensation: a real wall's monitors have frames, and the picture continues behind
// them. The screen that is rendered (the canvas) therefore includes bezel_x pixels between
// neighbouring columns and bezel_y between rows; those pixels are drawn by the regions that
// cover them but shown on no tile.

#include <cstdint>
#include <string>
#include <vector>

#include "balance/gpu_tree.h"
#include "util/pixel_rect.h"

namespace tessera {

// Where a tile's window appears in window mode (--display x11).
struct TileWindow {
    std::string display;   // X display name, such as ":0" or "host:0.1"; empty: $DISPLAY
    int32_t x = 0, y = 0;  // window position on that display's screen
    std::string host;      // the machine whose worker drives the tile (an MPI wall, launch/mpi-wall); empty: not named
    bool operator==(const TileWindow&) const = default;
};

struct WallLayout {
    uint32_t rows = 1;
    uint32_t columns = 1;
    uint32_t tile_width = 960;  // pixels of one monitor
    uint32_t tile_height = 540;
    uint32_t bezel_x = 0;       // hidden pixels between two columns of tiles
    uint32_t bezel_y = 0;       // ... between two rows
    // Per tile, in tile order; empty means every tile at its own place on the screen of
    // $DISPLAY (windowOf).
    std::vector<TileWindow> windows;

    uint32_t workers() const { return rows * columns; }
    uint32_t tiles() const { return rows * columns; }
    uint64_t screenWidth64() const { return uint64_t(columns) * tile_width + uint64_t(columns - 1) * bezel_x; }
    uint64_t screenHeight64() const { return uint64_t(rows) * tile_height + uint64_t(rows - 1) * bezel_y; }
    // The canvas, bezels included; validateWall() keeps it within 32 bits.
    uint32_t screenWidth() const { return uint32_t(screenWidth64()); }
    uint32_t screenHeight() const { return uint32_t(screenHeight64()); }
    uint32_t tileColumn(uint32_t tile) const { return tile / rows; }
    uint32_t tileRow(uint32_t tile) const { return tile % rows; }
    TreeShape shape() const { return {rows, columns}; }
    // The pixels of `tile`'s monitor on the canvas.
    PixelRect tile(uint32_t tile) const;
    // Where `tile`'s window goes: its entry in `windows`, or its place on the canvas.
    TileWindow windowOf(uint32_t tile) const;
    bool operator==(const WallLayout&) const = default;
};

// The squarest wall of `workers` tiles (squarestShape: 4 -> 2x2, 6 -> 2x3, 5 -> 1x5), tiles of
// the default size. Throws InputError for 0.
WallLayout defaultWallFor(uint32_t workers);

}  // namespace tessera
