#include "synthetic_lod.h"

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "lod/lod_prefix.h"

namespace tessera::test {

static bool degenerateAt(std::span<const uint32_t> collapse, const uint32_t* t, uint32_t vnum)
{
    uint32_t a = collapsedIndex(collapse, t[0], vnum), b = collapsedIndex(collapse, t[1], vnum),
             c = collapsedIndex(collapse, t[2], vnum);
    return a == b || b == c || a == c;
}

void prepareSyntheticLod(Scene& scene, uint64_t seed, float coarsest)
{
    std::mt19937_64 rng(seed);
    scene.collapse_to.assign(scene.vertices.size(), 0);
    scene.lod_steps.assign(scene.vertices.size(), LodStep{0, 0});
    for (Mesh& mesh : scene.meshes) {
        const uint32_t n = mesh.vertex_count;
        if (n == 0) continue;
        std::span<uint32_t> collapse(scene.collapse_to.data() + mesh.first_vertex, n);
        const uint32_t base = std::min(n, std::max(3u, uint32_t(float(n) * coarsest)));
        for (uint32_t v = 0; v < n; ++v) {
            if (v < base) {
                collapse[v] = v;
                continue;
            }
            // Mostly into a near predecessor (like an edge collapse), sometimes anywhere below.
            uint32_t reach = rng() % 4 == 0 ? v : std::min(v, 8u);
            collapse[v] = v - std::uniform_int_distribution<uint32_t>(1, reach)(rng);
        }
        // vanish[t]: the largest vNum at which t is degenerate (0: never, down to `base`).
        const uint32_t triangles = mesh.triangleCount();
        uint32_t* indices = scene.indices.data() + mesh.first_index;
        std::vector<uint32_t> vanish(triangles);
        for (uint32_t t = 0; t < triangles; ++t) {
            const uint32_t* tri = indices + 3 * t;
            if (degenerateAt(collapse, tri, n)) {
                vanish[t] = n;  // degenerate input
                continue;
            }
            if (!degenerateAt(collapse, tri, base)) {
                vanish[t] = 0;  // survives to the coarsest LOD
                continue;
            }
            uint32_t alive = n, dead = base;
            while (alive - dead > 1) {
                uint32_t mid = dead + (alive - dead) / 2;
                (degenerateAt(collapse, tri, mid) ? dead : alive) = mid;
            }
            vanish[t] = dead;
        }
        std::vector<uint32_t> order(triangles);
        std::iota(order.begin(), order.end(), 0u);
        std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return vanish[a] < vanish[b]; });
        std::vector<uint32_t> sorted(size_t(triangles) * 3);
        std::vector<uint32_t> sorted_vanish(triangles);
        for (uint32_t i = 0; i < triangles; ++i) {
            std::copy_n(indices + 3 * order[i], 3, sorted.begin() + 3 * i);
            sorted_vanish[i] = vanish[order[i]];
        }
        std::copy(sorted.begin(), sorted.end(), indices);
        // tNum(vNum) = triangles alive at vNum = those with vanish < vNum.
        LodStep* steps = scene.lod_steps.data() + mesh.first_vertex;
        uint32_t alive = 0, referenced = 0;
        for (uint32_t vnum = 1; vnum <= n; ++vnum) {
            while (alive < triangles && sorted_vanish[alive] < vnum) {
                for (int c = 0; c < 3; ++c) referenced = std::max(referenced, sorted[3 * alive + c] + 1);
                ++alive;
            }
            steps[vnum - 1] = {alive, referenced};
        }
        // Errors as made up as the forest: growing linearly from 0 at full detail to the mesh's size.
        for (uint32_t vnum = 1; vnum <= n; ++vnum) steps[vnum - 1].error = mesh.bounds.diagonal() * float(n - vnum) / float(n);
        mesh.min_vertex_count = base;
    }
}

}  // namespace tessera::test
