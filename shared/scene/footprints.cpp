#include "scene/footprints.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>

namespace tessera {

// Below this many objects a loop is not worth waking the pool for.
static constexpr size_t kMinChunk = 4096;

uint64_t trianglesIn(std::span<const ObjectFootprint> footprints, const PixelRect& region)
{
    uint64_t sum = 0;
    for (const ObjectFootprint& f : footprints)
        if (overlaps(f, region)) sum += f.triangles;
    return sum;
}

bool footprintOf(const Object& object, uint32_t index, uint32_t triangles, const glm::mat4& view_projection,
                 uint32_t width, uint32_t height, ObjectFootprint& out)
{
    if (triangles == 0) return false;
    ScreenExtent extent = projectBox(object.world_bounds, view_projection, width, height);
    if (extent.kind == ScreenExtent::Kind::Outside) return false;
    float w = float(width), h = float(height);
    ObjectFootprint f{0.0f, 0.0f, w, h, triangles, index};
    // A non-finite corner (a degenerate matrix) is taken as covering everything.
    if (extent.kind == ScreenExtent::Kind::Partial && std::isfinite(extent.min.x) && std::isfinite(extent.min.y) &&
        std::isfinite(extent.max.x) && std::isfinite(extent.max.y)) {
        f.x0 = std::clamp(extent.min.x, 0.0f, w);
        f.y0 = std::clamp(extent.min.y, 0.0f, h);
        f.x1 = std::clamp(extent.max.x, 0.0f, w);
        f.y1 = std::clamp(extent.max.y, 0.0f, h);
        if (!overlaps(f, PixelRect{0, 0, width, height})) return false;  // touches the screen's far edge only
    }
    out = f;
    return true;
}

// Every overload: `triangles_of(i)` gives object i's T. Each object's footprint is written to
// its own slot in parallel, then the kept ones are packed in object order.
template <typename TrianglesOf>
static void footprintsOf(std::span<const Object> objects, const HierarchyView& hierarchy, TrianglesOf triangles_of,
                         const glm::mat4& view_projection, uint32_t width, uint32_t height, ThreadPool& pool,
                         FootprintScratch& scratch, std::vector<ObjectFootprint>& out,
                         const std::function<void()>& progress = {})
{
    scratch.all.resize(objects.size());
    scratch.kept.resize(objects.size());
    auto footprint = [&](size_t i) {
        return footprintOf(objects[i], uint32_t(i), triangles_of(i), view_projection, width, height, scratch.all[i]);
    };
    if (hierarchy.covers(objects.size())) {
        markVisibleObjects(hierarchy, objects, view_projection, pool, [&](uint32_t i) { return footprint(i); }, scratch.kept,
                           progress);
    } else {
        pool.parallelFor(objects.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t) {
            for (size_t i = begin; i < end; ++i) scratch.kept[i] = footprint(i) ? 1 : 0;
            if (progress) progress();
        });
    }
    out.clear();
    // Eight flags at a time: most are zero when the hierarchy culled most of the scene.
    const size_t n = objects.size();
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
        if (progress && i % (1 << 16) == 0) progress();  // millions of objects take seconds, the first time
        uint64_t word;
        std::memcpy(&word, scratch.kept.data() + i, 8);
        if (word == 0) continue;
        for (size_t j = i; j < i + 8; ++j)
            if (scratch.kept[j]) out.push_back(scratch.all[j]);
    }
    for (; i < n; ++i)
        if (scratch.kept[i]) out.push_back(scratch.all[i]);
    if (progress) progress();
}

void computeFootprints(std::span<const Object> objects, std::span<const Mesh> meshes, const glm::mat4& view_projection,
                       uint32_t screen_width, uint32_t screen_height, ThreadPool& pool, FootprintScratch& scratch,
                       std::vector<ObjectFootprint>& out, const HierarchyView& hierarchy,
                       const std::function<void()>& progress)
{
    auto triangles_of = [&](size_t i) {
        assert(objects[i].mesh < meshes.size());
        return meshes[objects[i].mesh].triangleCount();
    };
    footprintsOf(objects, hierarchy, triangles_of, view_projection, screen_width, screen_height, pool, scratch, out,
                 progress);
}

std::vector<ObjectFootprint> computeFootprints(std::span<const Object> objects, std::span<const Mesh> meshes,
                                               const glm::mat4& view_projection, uint32_t screen_width,
                                               uint32_t screen_height, ThreadPool& pool)
{
    FootprintScratch scratch;
    std::vector<ObjectFootprint> out;
    computeFootprints(objects, meshes, view_projection, screen_width, screen_height, pool, scratch, out);
    return out;
}

std::vector<ObjectFootprint> computeFootprints(std::span<const Object> objects, std::span<const uint32_t> triangles,
                                               const glm::mat4& view_projection, uint32_t screen_width,
                                               uint32_t screen_height, ThreadPool& pool)
{
    assert(triangles.size() == objects.size());
    auto triangles_of = [&](size_t i) { return triangles[i]; };
    FootprintScratch scratch;
    std::vector<ObjectFootprint> out;
    footprintsOf(objects, HierarchyView{}, triangles_of, view_projection, screen_width, screen_height, pool, scratch, out);
    return out;
}

std::vector<ObjectFootprint> footprintsIn(std::span<const ObjectFootprint> footprints, const PixelRect& region,
                                          ThreadPool& pool)
{
    std::vector<ObjectFootprint> out;
    footprintsIn(footprints, region, pool, out);
    return out;
}

void footprintsIn(std::span<const ObjectFootprint> footprints, const PixelRect& region, ThreadPool& pool,
                  std::vector<ObjectFootprint>& out)
{
    parallelFilter(
        pool, footprints.size(), kMinChunk, out, [&](size_t i) { return overlaps(footprints[i], region); },
        [&](size_t i) { return footprints[i]; });
}

}  // namespace tessera
