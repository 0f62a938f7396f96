#include "lod/lod_selection.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <numeric>
#include <span>

#include <xxhash.h>

#include "util/error.h"
#include "util/parse.h"

namespace tessera {

namespace {

constexpr size_t kMinChunk = 4096;

// The smallest vNum in [coarse, fine] whose error is at most `limit` (mesh units). The caller
// guarantees that `fine` qualifies and nothing below `coarse` does.
uint32_t vertexCountWithin(const LodStep* steps, uint32_t coarse, uint32_t fine, double limit)
{
    const LodStep* first = steps + coarse - 1;
    const LodStep* last = steps + fine;  // one past vNum = fine
    const LodStep* found = std::partition_point(first, last, [&](const LodStep& s) { return double(s.error) > limit; });
    return std::min(uint32_t(found - steps) + 1, fine);
}

// The two vertices of a seam point collapse one after the other (lod/simplify_mesh.h):
// stopping between them would move one side of the seam and open a crack, so the LOD goes on
// to the next vertex (finer, so its error stays within the threshold).
uint32_t pastSeams(const SceneView& scene, const Mesh& mesh, uint32_t vnum)
{
    const Vertex* vertices = scene.vertices.data() + mesh.first_vertex;
    while (vnum > mesh.min_vertex_count && vnum < mesh.vertex_count && vertices[vnum].position == vertices[vnum - 1].position)
        ++vnum;
    return vnum;
}

struct Candidates {
    const SceneView& scene;
    LodScratch& c;
    const std::function<void()>& passed;  // after each block of candidates, on the pool's threads
    const Mesh& meshOf(size_t i) const { return scene.meshes[scene.objects[c.visible[i].object].mesh]; }
    uint32_t trianglesAt(size_t i, uint32_t raw) const
    {
        const Mesh& mesh = meshOf(i);
        if (!mesh.hasLod()) return fullDetailOf(scene, mesh).triangles;
        return scene.lod_steps[mesh.first_vertex + pastSeams(scene, mesh, raw) - 1].triangles;
    }
};

// A candidate's vNum at threshold `tau` (before the seam rule), searched within its bracket;
// 0 when it is no larger than tau on screen: not drawing it is then within the threshold.
uint32_t vertexCountAt(const Candidates& k, size_t i, double tau)
{
    const LodScratch& c = k.c;
    if (double(c.size_pixels[i]) <= tau) return 0;
    const Mesh& mesh = k.meshOf(i);
    if (!mesh.hasLod()) return mesh.vertex_count;
    return vertexCountWithin(k.scene.lod_steps.data() + mesh.first_vertex, std::max(c.coarse[i], mesh.min_vertex_count),
                             c.fine[i], tau / c.pixels_per_unit[i]);
}

// The vNum at threshold `tau` of every candidate in `which` into c.middle (searched within its
// bracket), and their triangles' sum. Integer sums per fixed block, so the total is the same
// for any number of threads.
uint64_t evaluate(const Candidates& k, std::span<const uint32_t> which, double tau, ThreadPool& pool)
{
    LodScratch& c = k.c;
    const size_t n = which.size();
    size_t blocks = std::max<size_t>(1, n / kMinChunk);
    std::vector<uint64_t> sums(blocks, 0);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            uint64_t sum = 0;
            for (size_t j = b * n / blocks, last = (b + 1) * n / blocks; j < last; ++j) {
                uint32_t i = which[j];
                uint32_t raw = vertexCountAt(k, i, tau);
                c.middle[i] = raw;
                if (raw != 0) sum += k.trianglesAt(i, raw);
            }
            sums[b] = sum;
            k.passed();
        }
    });
    return std::accumulate(sums.begin(), sums.end(), uint64_t(0));
}

// The smallest threshold (as float bits, bisected) whose selection fits `budget`, leaving the
// answer at it in c.coarse. `largest` is the largest candidate's size on screen: at it nothing
// is drawn, which fits. Stops early once the unused part is below 1/4096 of the budget.
//
// Candidates whose answer no threshold left in the interval can change (dropped below its low
// end, or the same vNum at both ends) leave the passes, their triangles kept as a constant:
// most of a large scene settles within a few passes.
float fittingThreshold(const Candidates& k, uint64_t budget, float largest, ThreadPool& pool)
{
    LodScratch& c = k.c;
    uint32_t fits = std::bit_cast<uint32_t>(largest), too_fine = 0;
    std::fill(c.coarse.begin(), c.coarse.end(), 0u);  // the answer at `largest`: nothing drawn
    c.active.resize(c.visible.size());
    std::iota(c.active.begin(), c.active.end(), 0u);
    uint64_t settled = 0;  // triangles of the candidates that left
    const uint64_t slack = budget / 4096;
    while (fits - too_fine > 1) {
        uint32_t mid = too_fine + (fits - too_fine) / 2;
        uint64_t total = settled + evaluate(k, c.active, double(std::bit_cast<float>(mid)), pool);
        std::vector<uint32_t>& end = total > budget ? c.fine : c.coarse;
        for (uint32_t i : c.active) end[i] = c.middle[i];
        (total > budget ? too_fine : fits) = mid;
        if (total <= budget && budget - total <= slack) break;
        const double low = double(std::bit_cast<float>(too_fine)), high = double(std::bit_cast<float>(fits));
        size_t kept = 0;
        for (uint32_t i : c.active) {
            double size = double(c.size_pixels[i]);
            if (size <= low) {
                c.coarse[i] = 0;
            } else if (size > high && (c.coarse[i] == c.fine[i] || !k.meshOf(i).hasLod())) {
                settled += k.trianglesAt(i, c.coarse[i]);
            } else {
                c.active[kept++] = i;
            }
        }
        c.active.resize(kept);
    }
    return std::bit_cast<float>(fits);
}

}  // namespace

LodStep fullDetailOf(const SceneView& scene, const Mesh& mesh)
{
    if (!mesh.hasLod() || mesh.vertex_count == 0) return {mesh.triangleCount(), mesh.vertex_count};
    return scene.lod_steps[mesh.first_vertex + mesh.vertex_count - 1];
}

ErrorProjection::ErrorProjection(const Camera& camera, uint32_t screen_width, uint32_t screen_height)
    : eye_(camera.eye), forward_(glm::normalize(glm::dvec3(camera.target) - glm::dvec3(camera.eye))),
      near_plane_(camera.near_plane)
{
    double tan_y = std::tan(double(camera.fov_y_degrees) * std::numbers::pi / 360.0);
    double tan_x = tan_y * double(screen_width) / double(screen_height);
    double focal = double(screen_height) / (2.0 * tan_y);
    focal_stretch_ = focal * std::sqrt(1.0 + tan_x * tan_x + tan_y * tan_y);
}

double ErrorProjection::nearestDepth(const Object& object) const
{
    glm::dvec3 center(object.world_bounds.center()), half(object.world_bounds.size() * 0.5f);
    double depth = glm::dot(center - eye_, forward_) - glm::dot(half, glm::abs(forward_));
    return std::max(depth, near_plane_);
}

double largestScale(const Object& object)
{
    const glm::mat4& m = object.transform;
    return std::max({glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2]))});
}

void selectLod(const SceneView& scene, const Camera& camera, uint32_t screen_width, uint32_t screen_height,
               uint64_t budget, ThreadPool& pool, LodSelection& out, double max_error_pixels,
               const std::function<void()>& progress)
{
    auto passed = [&] {
        if (progress) progress();
    };
    const size_t count = scene.objects.size();
    LodScratch& c = out.scratch;
    out.vertices.assign(count, 0);
    out.triangles.assign(count, 0);
    out.footprints.clear();
    out.budget = budget;
    out.error_limit = max_error_pixels;
    out.selected_triangles = out.visible_objects = out.dropped_objects = 0;
    out.threshold_pixels = out.max_error_pixels = out.mean_error_pixels = 0.0;

    // Visibility as the balancer sees it: an object is visible when it has a footprint.
    glm::mat4 vp = viewProjection(camera, float(screen_width) / float(screen_height));
    computeFootprints(scene.objects, scene.meshes, vp, screen_width, screen_height, pool, c.footprints, c.visible, scene.hierarchy,
                      progress);
    const size_t n = c.visible.size();
    const ErrorProjection projection(camera, screen_width, screen_height);
    c.pixels_per_unit.resize(n);
    c.size_pixels.resize(n);
    for (auto* v : {&c.coarse, &c.fine, &c.middle}) v->resize(n);
    pool.parallelFor(n, kMinChunk, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            const Object& object = scene.objects[c.visible[i].object];
            const Mesh& mesh = scene.meshes[object.mesh];
            double per_world_unit = projection.scaleAt(projection.nearestDepth(object));
            double scale = per_world_unit * largestScale(object);
            c.pixels_per_unit[i] = std::isfinite(scale) && scale > 0.0 ? scale : std::numeric_limits<double>::max();
            c.size_pixels[i] = float(std::min(double(object.world_bounds.diagonal()) * per_world_unit, 1e30));
            c.coarse[i] = mesh.hasLod() ? mesh.min_vertex_count : mesh.vertex_count;
            c.fine[i] = mesh.vertex_count;
        }
        passed();
    });
    Candidates k{scene, c, passed};
    uint64_t full = 0;
    float largest = 0.0f;
    for (size_t i = 0; i < n; ++i) {
        full += k.trianglesAt(i, c.fine[i]);
        largest = std::max(largest, c.size_pixels[i]);
    }
    out.visible_objects = n;

    // Full detail when it fits and no error limit asks for less (tau = 0 would also coarsen
    // steps of zero error).
    double tau = 0.0;
    if (full > budget) {
        tau = fittingThreshold(k, budget, largest, pool);
    } else {
        c.coarse = c.fine;
    }
    if (max_error_pixels > tau) {
        // Coarser than the budget needs: search between nothing and the budget's answer.
        for (size_t i = 0; i < n; ++i) {
            if (c.coarse[i] != 0) c.fine[i] = c.coarse[i];
            c.coarse[i] = 0;
        }
        tau = max_error_pixels;
        c.active.resize(n);
        std::iota(c.active.begin(), c.active.end(), 0u);
        evaluate(k, c.active, tau, pool);
        std::swap(c.coarse, c.middle);
    }
    out.threshold_pixels = tau;

    double error_sum = 0.0, error_max = 0.0;
    for (size_t i = 0; i < n; ++i) {
        uint32_t object = c.visible[i].object;
        const Mesh& mesh = k.meshOf(i);
        double error = double(c.size_pixels[i]);  // dropped: its whole size
        if (c.coarse[i] != 0) {
            uint32_t vnum = mesh.hasLod() ? pastSeams(scene, mesh, c.coarse[i]) : mesh.vertex_count;
            out.vertices[object] = vnum;
            out.triangles[object] = k.trianglesAt(i, vnum);
            error = mesh.hasLod() ? double(scene.lod_steps[mesh.first_vertex + vnum - 1].error) * c.pixels_per_unit[i] : 0.0;
        } else {
            ++out.dropped_objects;
        }
        error_sum += error;
        error_max = std::max(error_max, error);
    }
    out.max_error_pixels = error_max;
    out.mean_error_pixels = n > 0 ? error_sum / double(n) : 0.0;
    for (size_t i = 0; i < n; ++i) {
        ObjectFootprint f = c.visible[i];
        uint32_t t = out.triangles[f.object];
        out.selected_triangles += t;
        if (t == 0) continue;
        f.triangles = t;
        out.footprints.push_back(f);
    }
}

uint64_t selectionHash(const LodSelection& lod)
{
    return XXH3_64bits(lod.vertices.data(), lod.vertices.size() * sizeof(uint32_t));
}

uint64_t parseTriangleBudget(const std::string& text, const char* option)
{
    if (text == "full") return kFullDetail;
    uint64_t n = parseCount(text, option);
    if (n == 0) failInput("{}: expected a positive triangle count or 'full', got '{}'", option, text);
    return n;
}

}  // namespace tessera
