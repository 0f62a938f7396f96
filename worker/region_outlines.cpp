#include "region_outlines.h"

#include <array>
#include <cstring>

namespace tessera {

namespace {

constexpr uint32_t kBorder = 2;

void fill(ImageRgba8& tile, const PixelRect& tile_rect, const PixelRect& rect, uint32_t color)
{
    PixelRect r = intersect(rect, tile_rect);
    for (uint32_t y = r.y; y < r.y + r.height; ++y)
        for (uint32_t x = r.x; x < r.x + r.width; ++x)
            std::memcpy(tile.row(y - tile_rect.y) + size_t(x - tile_rect.x) * 4, &color, 4);
}

}  // namespace

uint32_t regionOutlineColor(uint32_t worker)
{
    // Saturated, easy to tell apart, none close to the sky-blue background.
    static constexpr std::array<uint32_t, 8> kColors{0xff2020e0, 0xff20c020, 0xffe06020, 0xff00d0e0,
                                                     0xffe020c0, 0xff20a0ff, 0xff8020ff, 0xffffffff};
    return kColors[worker % kColors.size()];
}

void drawRegionOutlines(ImageRgba8& tile, const PixelRect& tile_rect, std::span<const PixelRect> regions)
{
    for (uint32_t w = 0; w < regions.size(); ++w) {
        const PixelRect& r = regions[w];
        if (r.empty()) continue;
        uint32_t color = regionOutlineColor(w);
        uint32_t bw = std::min(kBorder, r.width), bh = std::min(kBorder, r.height);
        fill(tile, tile_rect, {r.x, r.y, r.width, bh}, color);
        fill(tile, tile_rect, {r.x, r.y + r.height - bh, r.width, bh}, color);
        fill(tile, tile_rect, {r.x, r.y, bw, r.height}, color);
        fill(tile, tile_rect, {r.x + r.width - bw, r.y, bw, r.height}, color);
    }
}

}  // namespace tessera
