#include "lod/lod_selection.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>

#include <xxhash.h>

#include "util/error.h"
#include "util/parse.h"

namespace tessera {

namespace {

constexpr size_t kMinChunk = 4096;

// A candidate's budget share at water level `lambda`. Integer, so sums are exact and
// independent of how the objects are split among threads.
uint32_t shareAt(double weight, uint32_t lo, uint32_t hi, double lambda)
{
    double t = std::floor(lambda * weight);
    if (!(t < double(hi))) return hi;  // also NaN and infinity
    return std::max(lo, uint32_t(t));
}

uint64_t totalAt(const LodScratch& c, double lambda, ThreadPool& pool)
{
    const size_t n = c.weight.size();
    size_t blocks = std::max<size_t>(1, n / kMinChunk);
    std::vector<uint64_t> sums(blocks, 0);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            uint64_t sum = 0;
            for (size_t i = b * n / blocks, last = (b + 1) * n / blocks; i < last; ++i)
                sum += shareAt(c.weight[i], c.lo[i], c.hi[i], lambda);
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

// Keeps the most important candidates whose coarsest LODs fit `budget` together; returns how
// many were dropped. Importance order is by weight, then object order.
uint64_t dropLeastImportant(LodScratch& c, uint64_t budget)
{
    const size_t n = c.weight.size();
    // One sort key per candidate: the weight's float bits (monotone for non-negative floats),
    // inverted for descending order, above the candidate's position.
    c.order.resize(n);
    for (size_t i = 0; i < n; ++i) {
        uint32_t bits = std::bit_cast<uint32_t>(float(c.weight[i]));
        c.order[i] = (uint64_t(~bits) << 32) | i;
    }
    std::sort(c.order.begin(), c.order.end());
    std::vector<char>& keep = c.keep;
    keep.assign(n, 0);
    uint64_t sum = 0;
    for (uint64_t key : c.order) {
        uint32_t i = uint32_t(key);
        if (sum + c.lo[i] > budget) break;
        sum += c.lo[i];
        keep[i] = 1;
    }
    size_t kept = 0;
    for (size_t i = 0; i < n; ++i) {
        if (!keep[i]) continue;
        c.index[kept] = c.index[i];
        c.weight[kept] = c.weight[i];
        c.lo[kept] = c.lo[i];
        c.hi[kept] = c.hi[i];
        ++kept;
    }
    for (auto* v : {&c.index, &c.lo, &c.hi}) v->resize(kept);
    c.weight.resize(kept);
    return n - kept;
}

// The largest water level whose total fits `budget` (totalAt is non-decreasing in lambda and
// totalAt(0) fits). Bisection stops once the unused part is below 1/4096 of the budget.
double waterLevel(const LodScratch& c, uint64_t budget, ThreadPool& pool)
{
    double low = 0.0, high = 0.0;
    for (size_t i = 0; i < c.weight.size(); ++i)
        if (c.weight[i] > 0.0) high = std::max(high, double(c.hi[i]) / c.weight[i]);
    high = high * 2.0 + 1.0;
    if (totalAt(c, high, pool) <= budget) return high;
    uint64_t slack = budget / 4096;
    for (int iteration = 0; iteration < 64 && high - low > 1e-12 * high; ++iteration) {
        double mid = 0.5 * (low + high);
        uint64_t total = totalAt(c, mid, pool);
        if (total > budget) {
            high = mid;
        } else {
            low = mid;
            if (budget - total <= slack) break;
        }
    }
    return low;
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
    LodScratch& c = out.scratch;
    out.vertices.assign(count, 0);
    out.triangles.assign(count, 0);
    out.footprints.clear();
    out.budget = budget;
    out.selected_triangles = out.visible_objects = out.dropped_objects = 0;

    // Visibility as the balancer sees it: an object is visible when it has a footprint.
    computeFootprints(scene.objects, scene.meshes, view_projection, screen_width, screen_height, pool, c.footprints,
                      c.visible);
    const size_t n = c.visible.size();
    c.index.resize(n);
    c.weight.resize(n);
    c.lo.resize(n);
    c.hi.resize(n);
    pool.parallelFor(n, kMinChunk, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            const Object& object = scene.objects[c.visible[i].object];
            const Mesh& mesh = scene.meshes[object.mesh];
            glm::vec3 center = object.world_bounds.center();
            double r = 0.5 * double(glm::length(object.world_bounds.size()));
            double d = std::max(double(glm::length(center - eye)), r);
            double weight = d > 0.0 ? (r / d) * (r / d) : 1.0;
            c.index[i] = uint32_t(i);
            c.weight[i] = std::isfinite(weight) ? weight : 0.0;
            c.hi[i] = fullDetailOf(scene, mesh).triangles;
            c.lo[i] = mesh.hasLod() ? scene.lod_steps[mesh.first_vertex + mesh.min_vertex_count - 1].triangles : c.hi[i];
        }
    });
    uint64_t full = 0, coarsest = 0;
    for (size_t i = 0; i < n; ++i) {
        full += c.hi[i];
        coarsest += c.lo[i];
        out.visible_objects += c.hi[i] > 0;
    }

    double lambda = std::numeric_limits<double>::infinity();  // everything at full detail
    if (full > budget) {
        if (coarsest > budget) out.dropped_objects = dropLeastImportant(c, budget);
        lambda = waterLevel(c, budget, pool);
    }

    const size_t kept = c.weight.size();
    pool.parallelFor(kept, kMinChunk, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            uint32_t object = c.visible[c.index[i]].object;
            const Mesh& mesh = scene.meshes[scene.objects[object].mesh];
            uint32_t vnum = vertexCountFor(scene, mesh, shareAt(c.weight[i], c.lo[i], c.hi[i], lambda));
            out.vertices[object] = vnum;
            out.triangles[object] = mesh.hasLod() ? scene.lod_steps[mesh.first_vertex + vnum - 1].triangles : c.hi[i];
        }
    });
    for (size_t i = 0; i < kept; ++i) {
        ObjectFootprint f = c.visible[c.index[i]];
        uint32_t t = out.triangles[f.object];
        out.selected_triangles += t;
        if (t == 0) continue;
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
