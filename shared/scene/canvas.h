#pragma once
// The screen as a grid of fixed canvas blocks: the unit of rasterisation arithmetic.
//
// Why blocks. A pixel's value depends on the arithmetic that produced it: the projection
// matrix, the viewport transform and where the framebuffer's origin lies. Two renders of the
// same pixel agree bit for bit only if that arithmetic is the same. A region drawn into an
// image of its own, with the viewport shifted by the region's origin, rounds the viewport
// transform differently from a full-screen render and moves vertices by a sub-pixel step
// now and then (docs/architecture.md, "Regions are exact"). A full-screen viewport and
// full-screen attachments keep the arithmetic but cost a whole-screen image per worker and
// stop at the device's largest viewport (16384 pixels on lavapipe).
//
// So the screen is cut into blocks of at most kCanvasBlockLimit pixels a side, laid out the
// same way for everyone who draws the screen, the single worker included. Every pixel of
// block b is drawn with b's own projection (the screen's, followed by the exact NDC scale and
// offset that maps b onto the whole viewport) and the viewport (0, 0, block width, block
// height) in an attachment whose origin is b's origin. Whoever draws a pixel inside b does
// exactly the same arithmetic, so regions compose into the single-worker frame bit for bit on
// any GPU, whatever their size or place, and no worker holds more than one block of render
// targets. 1024 is far below every device's viewport limit (the Vulkan minimum is 4096).
//
// Blocks divide each axis evenly: n = ceil(W / limit) blocks of ceil(W / n) pixels, the last
// one cut by the screen's edge (its viewport and projection stay those of a whole block). A
// screen within the limit is one block whose projection is the screen's own, unchanged.

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "util/pixel_rect.h"

namespace tessera {

inline constexpr uint32_t kCanvasBlockLimit = 1024;

struct Canvas {
    uint32_t width = 0, height = 0;              // the screen
    uint32_t block_width = 0, block_height = 0;  // nominal block size (the viewport of every block)
    uint32_t columns = 0, rows = 0;              // blocks per axis

    // Block (column, row): its nominal rectangle, which may reach past the screen.
    PixelRect nominalBlock(uint32_t column, uint32_t row) const
    {
        return {column * block_width, row * block_height, block_width, block_height};
    }
    // Its pixels on the screen.
    PixelRect block(uint32_t column, uint32_t row) const;
    PixelRect screen() const { return {0, 0, width, height}; }
    bool operator==(const Canvas&) const = default;
};

// The canvas of a width x height screen (both >= 1) with blocks of at most `block_limit`.
Canvas canvasFor(uint32_t width, uint32_t height, uint32_t block_limit = kCanvasBlockLimit);

struct CanvasBlock {
    uint32_t column = 0, row = 0;
    PixelRect part;  // the part of the block a rectangle covers
};

// The blocks `rect` (inside the screen) overlaps, row by row, with the part of each it covers.
std::vector<CanvasBlock> blocksOf(const Canvas& canvas, const PixelRect& rect);

// The projection of block (column, row): `view_projection` (the screen's) followed by the
// scale and offset that take the block's part of the screen's NDC square onto the whole of
// [-1, 1]^2. Returns `view_projection` itself, bit for bit, when the block is the screen.
glm::mat4 blockProjection(const glm::mat4& view_projection, const Canvas& canvas, uint32_t column, uint32_t row);

}  // namespace tessera
