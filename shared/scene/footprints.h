#pragma once
// Object footprints: where each object's bounding box lands on the full screen, and how many
// triangles it brings (T_i of the dissertation's Algorithm 2). What LOD selection measures
// objects by and the input every balancing step works on; everyone computes the same list
// from the same camera, so all agree.
//
// Pixel-coverage convention, used by LOD selection and every part of the balancer: a footprint covers pixel
// columns [floor(x0), max(floor(x0) + 1, ceil(x1))) and pixel rows likewise, intersected with
// the region considered. So a footprint is never narrower than one pixel (a zero-width box
// still holds triangles that must land somewhere), and one that ends exactly on a pixel edge
// does not reach into the next pixel.

#include <algorithm>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <glm/glm.hpp>

#include "scene/scene.h"
#include "scene/screen_rect.h"
#include "util/thread_pool.h"

namespace tessera {

struct ObjectFootprint {
    // Continuous pixel coordinates of the full W x H screen, y down, as projectBox returns
    // them, clamped to [0, W] x [0, H].
    float x0 = 0.0f, y0 = 0.0f, x1 = 0.0f, y1 = 0.0f;
    uint32_t triangles = 0;  // > 0
    uint32_t object = 0;     // index into the object array it came from
    bool operator==(const ObjectFootprint&) const = default;
};

// Pixels [begin, end) covered along one axis; empty when begin >= end.
struct PixelSpan {
    uint32_t begin = 0, end = 0;
    bool empty() const { return begin >= end; }
};

// The pixels of [lo, hi) that the continuous interval [a0, a1] covers, by the convention above.
inline PixelSpan coveredSpan(float a0, float a1, uint32_t lo, uint32_t hi);
// Whether the footprint covers at least one pixel of `region` (both axes).
inline bool overlaps(const ObjectFootprint& footprint, const PixelRect& region);
// Sum of the triangles of the footprints overlapping `region`: the balancer's estimate of a
// region's load (an object straddling regions counts in each, since each must draw it).
uint64_t trianglesIn(std::span<const ObjectFootprint> footprints, const PixelRect& region);

// Object `index`'s footprint with T = `triangles` into `out`, by the rules below; false (and
// `out` untouched) when it has none.
bool footprintOf(const Object& object, uint32_t index, uint32_t triangles, const glm::mat4& view_projection,
                 uint32_t screen_width, uint32_t screen_height, ObjectFootprint& out);

// One footprint per object that can be on screen with T > 0, in object order (identical for
// any number of threads). T = meshes[object.mesh].index_count / 3. Objects projectBox calls
// Outside are dropped; Unbounded ones (a corner at or behind the eye) cover the whole screen;
// Partial ones are clamped to the screen (and dropped if they then cover no pixel of it).
std::vector<ObjectFootprint> computeFootprints(std::span<const Object> objects, std::span<const Mesh> meshes,
                                               const glm::mat4& view_projection, uint32_t screen_width,
                                               uint32_t screen_height, ThreadPool& pool);
// The same into `out`, reusing its capacity and `scratch`'s: for every frame, where fresh
// memory costs page faults (docs/machine.md).
struct FootprintScratch {
    std::vector<ObjectFootprint> all;  // one slot per object
    std::vector<uint8_t> kept;
};
// With a hierarchy over `objects` (scene/object_hierarchy.h), only the objects of subtrees
// that may be in view are projected; the result is the same. `progress`, if given, is called
// now and then from the pool's threads (a worker's heartbeat: it must be thread-safe).
void computeFootprints(std::span<const Object> objects, std::span<const Mesh> meshes, const glm::mat4& view_projection,
                       uint32_t screen_width, uint32_t screen_height, ThreadPool& pool, FootprintScratch& scratch,
                       std::vector<ObjectFootprint>& out, const HierarchyView& hierarchy = {},
                       const std::function<void()>& progress = {});
// The same with T given per object (triangles.size() == objects.size()), e.g. by LOD selection.
std::vector<ObjectFootprint> computeFootprints(std::span<const Object> objects, std::span<const uint32_t> triangles,
                                               const glm::mat4& view_projection, uint32_t screen_width,
                                               uint32_t screen_height, ThreadPool& pool);

// The footprints that overlap `region`, in their order: T' of the next level (Algorithm 1),
// objects outside a sub-frustum dropping out.
std::vector<ObjectFootprint> footprintsIn(std::span<const ObjectFootprint> footprints, const PixelRect& region,
                                          ThreadPool& pool);
// The same into `out`, reusing its capacity; `out` must not alias `footprints`.
void footprintsIn(std::span<const ObjectFootprint> footprints, const PixelRect& region, ThreadPool& pool,
                  std::vector<ObjectFootprint>& out);

// Inline: they run several times per object in every balancing step.

namespace detail {
// floor and ceil by integer conversion (without SSE4.1 std::floor is a libm call); `v`
// must fit in int64.
inline int64_t floorToInt(double v)
{
    int64_t i = int64_t(v);
    return i - int64_t(double(i) > v);
}

inline int64_t ceilToInt(double v)
{
    int64_t i = int64_t(v);
    return i + int64_t(double(i) < v);
}
}  // namespace detail

inline PixelSpan coveredSpan(float a0, float a1, uint32_t lo, uint32_t hi)
{
    // Clamped to [lo - 1, hi + 1] first, which changes no result and keeps the conversions
    // exact for footprints built by hand anywhere; a NaN start covers nothing, a NaN end
    // gives the one-pixel minimum.
    double limit_lo = double(lo) - 1.0, limit_hi = double(hi) + 1.0;
    double x0 = double(a0), x1 = double(a1);
    if (!(x0 < limit_hi)) return {hi, hi};
    x0 = std::max(x0, limit_lo);
    x1 = x1 >= limit_lo ? std::min(x1, limit_hi) : limit_lo;
    int64_t b = detail::floorToInt(x0);
    int64_t e = std::max(b + 1, detail::ceilToInt(x1));
    b = std::max(b, int64_t(lo));
    e = std::min(e, int64_t(hi));
    if (b >= e) return {hi, hi};
    return {uint32_t(b), uint32_t(e)};
}

inline bool overlaps(const ObjectFootprint& f, const PixelRect& region)
{
    return !coveredSpan(f.x0, f.x1, region.x, region.x + region.width).empty() &&
           !coveredSpan(f.y0, f.y1, region.y, region.y + region.height).empty();
}

}  // namespace tessera
