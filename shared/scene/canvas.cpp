#include "scene/canvas.h"

#include <cassert>

namespace tessera {

namespace {

// n = ceil(extent / limit) blocks of ceil(extent / n) pixels.
uint32_t blockSide(uint32_t extent, uint32_t limit)
{
    uint32_t n = (extent + limit - 1) / limit;
    return (extent + n - 1) / n;
}

}  // namespace

Canvas canvasFor(uint32_t width, uint32_t height, uint32_t block_limit)
{
    assert(width >= 1 && height >= 1 && block_limit >= 1);
    Canvas c;
    c.width = width;
    c.height = height;
    c.block_width = blockSide(width, block_limit);
    c.block_height = blockSide(height, block_limit);
    c.columns = (width + c.block_width - 1) / c.block_width;
    c.rows = (height + c.block_height - 1) / c.block_height;
    return c;
}

PixelRect Canvas::block(uint32_t column, uint32_t row) const
{
    return intersect(nominalBlock(column, row), screen());
}

std::vector<CanvasBlock> blocksOf(const Canvas& canvas, const PixelRect& rect)
{
    std::vector<CanvasBlock> blocks;
    if (rect.empty()) return blocks;
    uint32_t c0 = rect.x / canvas.block_width, c1 = uint32_t((rect.right() - 1) / canvas.block_width);
    uint32_t r0 = rect.y / canvas.block_height, r1 = uint32_t((rect.bottom() - 1) / canvas.block_height);
    for (uint32_t r = r0; r <= r1 && r < canvas.rows; ++r)
        for (uint32_t c = c0; c <= c1 && c < canvas.columns; ++c) blocks.push_back({c, r, intersect(canvas.block(c, r), rect)});
    return blocks;
}

glm::mat4 blockProjection(const glm::mat4& view_projection, const Canvas& canvas, uint32_t column, uint32_t row)
{
    if (canvas.columns == 1 && canvas.rows == 1) return view_projection;
    PixelRect b = canvas.nominalBlock(column, row);
    // Screen NDC x maps to block NDC x * (W / bw) + (W - 2 bx - bw) / bw (and so for y; Vulkan's
    // y runs down in both). In clip space the offset is scaled by w. The integers are exact in
    // float below 2^24 pixels, and everyone computes the same floats from them.
    float sx = float(canvas.width) / float(b.width), sy = float(canvas.height) / float(b.height);
    float tx = float(int64_t(canvas.width) - 2 * int64_t(b.x) - int64_t(b.width)) / float(b.width);
    float ty = float(int64_t(canvas.height) - 2 * int64_t(b.y) - int64_t(b.height)) / float(b.height);
    glm::mat4 to_block(1.0f);
    to_block[0][0] = sx;
    to_block[3][0] = tx;
    to_block[1][1] = sy;
    to_block[3][1] = ty;
    return to_block * view_projection;
}

}  // namespace tessera
