#pragma once
// Rectangles of whole pixels on the screen: regions, tiles, pieces, canvas blocks.

#include <algorithm>
#include <cstdint>

namespace tessera {

// [x, x + width) x [y, y + height), y down from the top row.
struct PixelRect {
    uint32_t x = 0;
    uint32_t y = 0;
    uint32_t width = 0;
    uint32_t height = 0;

    bool empty() const { return width == 0 || height == 0; }
    uint64_t area() const { return uint64_t(width) * height; }
    uint64_t right() const { return uint64_t(x) + width; }
    uint64_t bottom() const { return uint64_t(y) + height; }
    bool operator==(const PixelRect&) const = default;
};

inline PixelRect intersect(const PixelRect& a, const PixelRect& b)
{
    uint64_t x0 = std::max(a.x, b.x), y0 = std::max(a.y, b.y);
    uint64_t x1 = std::min(a.right(), b.right()), y1 = std::min(a.bottom(), b.bottom());
    if (x1 <= x0 || y1 <= y0) return {};
    return {uint32_t(x0), uint32_t(y0), uint32_t(x1 - x0), uint32_t(y1 - y0)};
}

// Whether `inner` lies inside `outer` (an empty inner lies anywhere).
inline bool inside(const PixelRect& inner, const PixelRect& outer)
{
    if (inner.empty()) return true;
    return inner.x >= outer.x && inner.y >= outer.y && inner.right() <= outer.right() && inner.bottom() <= outer.bottom();
}

}  // namespace tessera
