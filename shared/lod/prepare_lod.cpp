#include "lod/prepare_lod.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "lod/simplify_mesh.h"
#include "util/error.h"
#include "util/process_memory.h"
#include "util/thread_pool.h"
#include "util/time.h"

namespace tessera {

namespace {

using Clock = SteadyClock;

// In-place rewriting needs every mesh to own its vertex and index ranges.
void checkDisjoint(const Scene& scene)
{
    auto check = [&](auto first, auto count, const char* what, uint64_t size) {
        std::vector<uint32_t> order(scene.meshes.size());
        std::iota(order.begin(), order.end(), 0u);
        std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return first(a) < first(b); });
        uint64_t end = 0;
        for (uint32_t m : order) {
            if (count(m) == 0) continue;
            if (first(m) < end || first(m) + count(m) > size)
                failInput("{}: mesh {} shares {} with another mesh; LOD preprocessing needs them apart", scene.name,
                          m, what);
            end = first(m) + count(m);
        }
    };
    check([&](uint32_t m) { return scene.meshes[m].first_vertex; },
          [&](uint32_t m) { return uint64_t(scene.meshes[m].vertex_count); }, "vertices", scene.vertices.size());
    check([&](uint32_t m) { return scene.meshes[m].first_index; },
          [&](uint32_t m) { return uint64_t(scene.meshes[m].index_count); }, "indices", scene.indices.size());
}

}  // namespace

void prepareLod(Scene& scene, uint32_t threads)
{
    checkDisjoint(scene);
    auto start = Clock::now();
    // As much room as the vertices have: what the far field appends to all three then fits.
    scene.collapse_to.reserve(scene.vertices.capacity());
    scene.lod_steps.reserve(scene.vertices.capacity());
    scene.collapse_to.assign(scene.vertices.size(), 0);
    scene.lod_steps.assign(scene.vertices.size(), LodStep{});

    std::vector<uint32_t> order(scene.meshes.size());
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        return scene.meshes[a].index_count > scene.meshes[b].index_count;
    });
    uint64_t total_triangles = 0;
    for (const Mesh& mesh : scene.meshes) total_triangles += mesh.triangleCount();

    std::atomic<uint64_t> meshes_done{0}, triangles_done{0};  // relaxed: progress display only
    std::mutex log_mutex;
    auto last_log = start;
    ThreadPool pool(threads ? threads : std::max(1u, std::thread::hardware_concurrency()));
    pool.parallelFor(order.size(), 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i) {
            Mesh& mesh = scene.meshes[order[i]];
            std::span<Vertex> vertices(scene.vertices.data() + mesh.first_vertex, mesh.vertex_count);
            std::span<uint32_t> indices(scene.indices.data() + mesh.first_index, mesh.index_count);
            std::span<uint32_t> collapse_to(scene.collapse_to.data() + mesh.first_vertex, mesh.vertex_count);
            std::span<LodStep> steps(scene.lod_steps.data() + mesh.first_vertex, mesh.vertex_count);
            mesh.min_vertex_count = simplifyMesh(vertices, indices, collapse_to, steps);

            uint64_t meshes = meshes_done.fetch_add(1, std::memory_order_relaxed) + 1;
            uint64_t triangles = triangles_done.fetch_add(mesh.triangleCount(), std::memory_order_relaxed) +
                                 mesh.triangleCount();
            std::lock_guard lock(log_mutex);
            if (secondsSince(last_log) < 2.0) continue;
            last_log = Clock::now();
            double seconds = secondsSince(start), rate = double(triangles) / seconds;
            spdlog::info("lod: {}/{} meshes, {:.2f} M triangles/s, ETA {:.0f} s", meshes, scene.meshes.size(),
                         rate * 1e-6, double(total_triangles - triangles) / rate);
        }
    });
    double seconds = secondsSince(start);
    spdlog::info("lod: {} meshes, {} triangles in {:.2f} s ({:.2f} M triangles/s); {}", scene.meshes.size(), total_triangles,
                 seconds, double(total_triangles) / std::max(seconds, 1e-9) * 1e-6, describeMemory(processMemory()));
}

void validateLod(const SceneView& scene, const std::string& source)
{
    if (!scene.hasLod()) {
        for (size_t m = 0; m < scene.meshes.size(); ++m)
            if (scene.meshes[m].min_vertex_count != 0)
                failInput("{}: mesh {} claims a LOD but the scene has no LOD arrays", source, m);
        return;
    }
    if (scene.collapse_to.size() != scene.vertices.size() || scene.lod_steps.size() != scene.vertices.size())
        failInput("{}: LOD arrays hold {} and {} entries for {} vertices", source, scene.collapse_to.size(),
                  scene.lod_steps.size(), scene.vertices.size());
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        uint32_t n = mesh.vertex_count, min = mesh.min_vertex_count;
        if (n == 0) {
            if (min != 0) failInput("{}: mesh {} has no vertices but min_vertex_count {}", source, m, min);
            continue;
        }
        if (!rangeInside(mesh.first_vertex, n, scene.vertices.size()))
            failInput("{}: mesh {} vertices out of range", source, m);
        if (min == 0 || min > n)
            failInput("{}: mesh {} min_vertex_count {} outside [1, {}]", source, m, min, n);
        auto collapse = scene.collapse_to.subspan(mesh.first_vertex, n);
        auto steps = scene.lod_steps.subspan(mesh.first_vertex, n);
        for (uint32_t v = 0; v < n; ++v) {
            if (v < min ? collapse[v] != v : collapse[v] >= v)
                failInput("{}: mesh {} vertex {} collapses into {} (min_vertex_count {})", source, m, v, collapse[v],
                          min);
        }
        LodStep previous{0, 0, std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity()};
        for (uint32_t vnum = min; vnum <= n; ++vnum) {
            LodStep s = steps[vnum - 1];
            if (s.triangles > mesh.triangleCount() || s.referenced > n)
                failInput("{}: mesh {} LOD {} draws {} triangles over {} vertices, the mesh has {} and {}", source, m,
                          vnum, s.triangles, s.referenced, mesh.triangleCount(), n);
            if (s.triangles < previous.triangles || s.referenced < previous.referenced)
                failInput("{}: mesh {} LOD {} shrinks against LOD {}", source, m, vnum, vnum - 1);
            if (!(s.error >= 0.0f && s.error <= previous.error) || !std::isfinite(s.error))
                failInput("{}: mesh {} LOD {} has error {}, not finite, non-negative and at most the coarser LOD's",
                          source, m, vnum, s.error);
            if (!(s.fold >= 0.0f && s.fold <= previous.fold) || !std::isfinite(s.fold))
                failInput("{}: mesh {} LOD {} has fold {}, not finite, non-negative and at most the coarser LOD's", source,
                          m, vnum, s.fold);
            previous = s;
        }
    }
}

}  // namespace tessera
