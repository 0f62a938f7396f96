#include "lod/lod_selection.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "util/error.h"
#include "util/parse.h"

namespace tessera {

namespace {

constexpr size_t kMinChunk = 4096;

struct Candidate {
    double weight;   // importance: projected area of the bounding sphere, (r / d)^2
    uint32_t object;
    uint32_t lo, hi;  // tNum of the coarsest LOD and of full detail
    ObjectFootprint footprint;
};

// The budget share of a candidate at water level `lambda`. Integer, so sums are exact and
// independent of how the objects are split among threads.
uint32_t shareAt(const Candidate& c, double lambda)
{
    double t = std::floor(lambda * c.weight);
    if (!(t < double(c.hi))) return c.hi;  // also NaN and infinity
    return std::max(c.lo, uint32_t(t));
}

uint64_t totalAt(std::span<const Candidate> candidates, double lambda, ThreadPool& pool)
{
    size_t blocks = std::max<size_t>(1, candidates.size() / kMinChunk);
    std::vector<uint64_t> sums(blocks, 0);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            uint64_t sum = 0;
            for (size_t i = b * candidates.size() / blocks, last = (b + 1) * candidates.size() / blocks; i < last; ++i)
                sum += shareAt(candidates[i], lambda);
            sums[b] = sum;
        }
    });
    return std::accumulate(sums.begin(), sums.end(), uint64_t(0));
}

// The largest vNum of `mesh` whose tNum does not exceed `share` (at least the coarsest LOD).
uint32_t vertexCountFor(const SceneView& scene, const Mesh& mesh, uint32_t share)
{
    if (!mesh.hasLod()) return mesh.vertex_count;
    const LodStep* steps = scene.lod_steps.data() + mesh.first_vertex;
    // steps[v - 1].triangles is non-decreasing in v.
    const LodStep* first = steps + mesh.min_vertex_count - 1;
    const LodStep* last = steps + mesh.vertex_count;
    const LodStep* above = std::upper_bound(first, last, share, [](uint32_t s, const LodStep& step) { return s < step.triangles; });
    uint32_t vnum = above == first ? mesh.min_vertex_count : uint32_t(above - steps);
    // The two vertices of a seam point collapse one after the other (lod/simplify_mesh.h):
    // stopping between them would move one side of the seam and open a crack.
    const Vertex* vertices = scene.vertices.data() + mesh.first_vertex;
    while (vnum > mesh.min_vertex_count && vnum < mesh.vertex_count && vertices[vnum].position == vertices[vnum - 1].position)
        --vnum;
    return vnum;
}

}  // namespace

LodStep fullDetailOf(const SceneView& scene, const Mesh& mesh)
{
    if (!mesh.hasLod() || mesh.vertex_count == 0) return {mesh.triangleCount(), mesh.vertex_count};
    return scene.lod_steps[mesh.first_vertex + mesh.vertex_count - 1];
}

void selectLod(const SceneView& scene, const glm::mat4& view_projection, const glm::vec3& eye, uint32_t screen_width,
               uint32_t screen_height, uint64_t budget, ThreadPool& pool, LodSelection& out)
{
    const size_t count = scene.objects.size();
    out.vertices.assign(count, 0);
    out.triangles.assign(count, 0);
    out.footprints.clear();
    out.budget = budget;
    out.selected_triangles = out.visible_objects = out.dropped_objects = 0;

    // Visibility as the balancer sees it: an object is visible when it has a footprint.
    std::vector<ObjectFootprint> visible = computeFootprints(scene.objects, scene.meshes, view_projection, screen_width,
                                                             screen_height, pool);
    std::vector<Candidate> candidates(visible.size());
    pool.parallelFor(visible.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            const Object& object = scene.objects[visible[i].object];
            const Mesh& mesh = scene.meshes[object.mesh];
            glm::vec3 center = object.world_bounds.center();
            double r = 0.5 * double(glm::length(object.world_bounds.size()));
            double d = std::max(double(glm::length(center - eye)), r);
            double weight = d > 0.0 ? (r / d) * (r / d) : 1.0;
            uint32_t hi = fullDetailOf(scene, mesh).triangles;
            uint32_t lo = mesh.hasLod() ? scene.lod_steps[mesh.first_vertex + mesh.min_vertex_count - 1].triangles : hi;
            candidates[i] = {std::isfinite(weight) ? weight : 0.0, visible[i].object, lo, hi, visible[i]};
        }
    });
    std::erase_if(candidates, [](const Candidate& c) { return c.hi == 0; });
    out.visible_objects = candidates.size();

    uint64_t full = 0, coarsest = 0;
    for (const Candidate& c : candidates) {
        full += c.hi;
        coarsest += c.lo;
    }

    double lambda = std::numeric_limits<double>::infinity();  // everything at full detail
    if (full > budget) {
        if (coarsest > budget) {
            // Keep the most important objects whose coarsest LODs fit; drop the rest.
            std::vector<uint32_t> order(candidates.size());
            std::iota(order.begin(), order.end(), 0u);
            std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
                if (candidates[a].weight != candidates[b].weight) return candidates[a].weight > candidates[b].weight;
                return a < b;
            });
            std::vector<char> keep(candidates.size(), 0);
            uint64_t sum = 0;
            for (uint32_t i : order) {
                if (sum + candidates[i].lo > budget) break;
                sum += candidates[i].lo;
                keep[i] = 1;
            }
            size_t kept = 0;
            for (size_t i = 0; i < candidates.size(); ++i)
                if (keep[i]) candidates[kept++] = candidates[i];
            out.dropped_objects = candidates.size() - kept;
            candidates.resize(kept);
        }
        // Bisect the water level: totalAt is non-decreasing in lambda, totalAt(0) fits.
        double low = 0.0, high = 0.0;
        for (const Candidate& c : candidates)
            if (c.weight > 0.0) high = std::max(high, double(c.hi) / c.weight);
        high = high * 2.0 + 1.0;
        if (totalAt(candidates, high, pool) <= budget) {
            low = high;
        } else {
            for (int iteration = 0; iteration < 64 && high - low > 1e-9 * high; ++iteration) {
                double mid = 0.5 * (low + high);
                (totalAt(candidates, mid, pool) <= budget ? low : high) = mid;
            }
        }
        lambda = low;
    }

    pool.parallelFor(candidates.size(), kMinChunk, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            const Candidate& c = candidates[i];
            const Mesh& mesh = scene.meshes[scene.objects[c.object].mesh];
            uint32_t vnum = vertexCountFor(scene, mesh, shareAt(c, lambda));
            out.vertices[c.object] = vnum;
            out.triangles[c.object] = mesh.hasLod() ? scene.lod_steps[mesh.first_vertex + vnum - 1].triangles : c.hi;
        }
    });
    out.footprints.reserve(candidates.size());
    for (const Candidate& c : candidates) {
        uint32_t t = out.triangles[c.object];
        out.selected_triangles += t;
        if (t == 0) continue;
        ObjectFootprint f = c.footprint;
        f.triangles = t;
        out.footprints.push_back(f);
    }
}

void selectLod(const SceneView& scene, const Camera& camera, uint32_t screen_width, uint32_t screen_height,
               uint64_t budget, ThreadPool& pool, LodSelection& out)
{
    glm::mat4 vp = viewProjection(camera, float(screen_width) / float(screen_height));
    selectLod(scene, vp, camera.eye, screen_width, screen_height, budget, pool, out);
}

uint64_t parseTriangleBudget(const std::string& text, const char* option)
{
    if (text == "full") return kFullDetail;
    uint64_t n = parseCount(text, option);
    if (n == 0) failInput("{}: expected a positive triangle count or 'full', got '{}'", option, text);
    return n;
}

}  // namespace tessera
