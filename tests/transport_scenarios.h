#pragma once
// What the transport tests run through any Transport (shared memory, MPI): a wall of tiles,
// a random partition of its screen into the live workers' regions each frame, regions filled
// with a pattern of position and frame, and the check that every tile is assembled exactly.

#include <cstdint>
#include <vector>

#include "transport/transport.h"
#include "util/image.h"
#include "util/pixel_rect.h"

namespace tessera {

// A wall of rows x columns tiles, numbered column-major as the wall's are.
struct TestWall {
    uint32_t rows = 1, columns = 3, tile_width = 24, tile_height = 16;
    uint32_t workers() const { return rows * columns; }
    PixelRect screen() const { return {0, 0, columns * tile_width, rows * tile_height}; }
    PixelRect tile(uint32_t t) const { return {(t / rows) * tile_width, (t % rows) * tile_height, tile_width, tile_height}; }
};

// The pattern: a byte of every pixel's channel that depends on where it is and the frame.
uint8_t pixelByte(uint32_t x, uint32_t y, uint64_t frame, uint32_t channel);
ImageRgba8 filledImage(const PixelRect& rect, uint64_t frame);
bool imageIs(const ImageRgba8& image, const PixelRect& rect, uint64_t frame);

// A random guillotine partition of `screen` into `parts` rectangles, the same for a seed.
std::vector<PixelRect> partition(const PixelRect& screen, uint32_t parts, uint64_t seed);

// Who shows each tile: its own worker when live, else the first live one.
uint32_t ownerOf(const Membership& m, uint32_t tile);

// Worker `rank`'s region in frame f: its part of the frame's partition among the live workers.
PixelRect scenarioRegion(const TestWall& wall, const Membership& m, uint32_t rank, uint64_t f);

// Worker `rank`'s frame f: Camera barrier; its region filled; Render barrier; the exchange;
// every tile it shows checked; Display barrier. Returns what the exchange reported. Throws
// std::runtime_error naming the tile when one is wrong; the transport's errors propagate.
ExchangeStats runScenarioFrame(Transport& t, const TestWall& wall, const Membership& m, uint32_t rank, uint64_t f);

}  // namespace tessera
