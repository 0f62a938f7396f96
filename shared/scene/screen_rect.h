#pragma once
// Where an object's bounds land on the screen: the worker's culling and the load balancer's
// footprints.

#include <algorithm>
#include <cstdint>
#include <limits>

#include <glm/glm.hpp>

#include "scene/aabb.h"
#include "util/pixel_rect.h"

namespace tessera {

// Screen-space extent of a box, in continuous pixel coordinates of a W x H screen.
struct ScreenExtent {
    enum class Kind { Outside, Partial, Unbounded } kind = Kind::Outside;
    glm::vec2 min{0.0f};  // valid for Partial
    glm::vec2 max{0.0f};
};

// Projects the eight corners of `box` with `view_projection` (reversed-Z, see camera.h).
// Unbounded: some corner is at or behind the eye plane, so the projection is not bounded
// by the corners and the box must be treated as covering the whole screen where it is in
// front of the camera. Outside: the box lies entirely off one side of the frustum.
inline ScreenExtent projectBox(const Aabb& box, const glm::mat4& view_projection, uint32_t screen_width,
                               uint32_t screen_height)
{
    ScreenExtent out;
    if (box.empty()) return out;
    glm::vec2 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    int left = 0, right = 0, above = 0, below = 0, behind = 0;
    // The corners as the min corner plus the matrix's columns scaled by the box's size: three
    // additions a corner instead of a matrix product (this runs for every object every frame).
    const glm::vec3 extent = box.max - box.min;
    const glm::vec4 base = view_projection * glm::vec4(box.min, 1.0f);
    const glm::vec4 ex = view_projection[0] * extent.x, ey = view_projection[1] * extent.y, ez = view_projection[2] * extent.z;
    for (int c = 0; c < 8; ++c) {
        glm::vec4 clip = base;
        if (c & 1) clip += ex;
        if (c & 2) clip += ey;
        if (c & 4) clip += ez;
        left += clip.x < -clip.w;
        right += clip.x > clip.w;
        above += clip.y < -clip.w;
        below += clip.y > clip.w;
        if (clip.w <= 1e-6f) {
            ++behind;
            continue;
        }
        glm::vec2 ndc(clip.x / clip.w, clip.y / clip.w);
        lo = glm::min(lo, ndc);
        hi = glm::max(hi, ndc);
    }
    if (left == 8 || right == 8 || above == 8 || below == 8 || behind == 8) return out;
    if (behind > 0) {
        out.kind = ScreenExtent::Kind::Unbounded;
        return out;
    }
    glm::vec2 size{float(screen_width), float(screen_height)};
    out.kind = ScreenExtent::Kind::Partial;
    out.min = (lo * 0.5f + 0.5f) * size;
    out.max = (hi * 0.5f + 0.5f) * size;
    return out;
}

// How far outside a rectangle mayCover still takes a box to reach into it, in pixels.
inline constexpr float kCoverGuardPixels = 1.0f;

// Whether a box may put a fragment into `rect`: conservative, with a pixel of margin for
// the rounding between this projection and the rasteriser's.
inline bool mayCover(const ScreenExtent& extent, const PixelRect& rect)
{
    switch (extent.kind) {
    case ScreenExtent::Kind::Outside: return false;
    case ScreenExtent::Kind::Unbounded: return true;
    case ScreenExtent::Kind::Partial:
        return extent.max.x >= float(rect.x) - kCoverGuardPixels && extent.min.x <= float(rect.x + rect.width) + kCoverGuardPixels &&
               extent.max.y >= float(rect.y) - kCoverGuardPixels && extent.min.y <= float(rect.y + rect.height) + kCoverGuardPixels;
    }
    return true;
}

}  // namespace tessera
