#include "lod/cluster_mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>
#include <vector>

#include "lod/lod_prefix.h"

namespace tessera {

namespace {

constexpr uint32_t kSurvivor = std::numeric_limits<uint32_t>::max();  // the level of the last vertex

// The level at which each vertex (input order) stops representing its cell, and the vertex
// (input order) it collapses into there.
struct Deaths {
    std::vector<uint32_t> level;
    std::vector<uint32_t> into;
};

Deaths clusterLevels(std::span<const Vertex> vertices, float cell_size)
{
    const uint32_t n = uint32_t(vertices.size());
    Aabb box;
    for (const Vertex& v : vertices) box.extend(v.position);
    Deaths d{std::vector<uint32_t>(n, kSurvivor), std::vector<uint32_t>(n, 0)};
    std::vector<uint32_t> alive(n);  // the representatives left, ascending input index
    std::iota(alive.begin(), alive.end(), 0u);
    std::unordered_map<uint64_t, uint32_t> representative;
    for (uint32_t level = 0; alive.size() > 1; ++level) {
        const double cell = double(cell_size) * std::exp2(double(level));
        representative.clear();
        std::vector<uint32_t> next;
        for (uint32_t v : alive) {
            glm::dvec3 at = (glm::dvec3(vertices[v].position) - glm::dvec3(box.min)) / cell;
            // 21 bits a coordinate: the levels end long before a cell index needs more.
            uint64_t key = 0;
            for (int axis = 0; axis < 3; ++axis) key = (key << 21) | (uint64_t(std::max(0.0, std::floor(at[axis]))) & 0x1fffff);
            auto [it, first] = representative.try_emplace(key, v);
            if (first) {
                next.push_back(v);  // the lowest index of its cell, since `alive` ascends
            } else {
                d.level[v] = level;
                d.into[v] = it->second;
            }
        }
        alive.swap(next);
    }
    return d;
}

}  // namespace

uint32_t clusterMesh(std::span<Vertex> vertices, std::span<uint32_t> indices, std::span<uint32_t> collapse_to,
                     std::span<LodStep> lod_steps, float cell_size)
{
    const uint32_t n = uint32_t(vertices.size());
    if (n == 0) return 0;
    Deaths deaths = clusterLevels(vertices, cell_size);

    // New order: the vertices that leave last first; within a level, by input index.
    std::vector<uint32_t> order(n), rank(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
        uint32_t la = deaths.level[a], lb = deaths.level[b];
        return la > lb;  // kSurvivor is the largest
    });
    for (uint32_t i = 0; i < n; ++i) rank[order[i]] = i;
    std::vector<Vertex> reordered(n);
    for (uint32_t i = 0; i < n; ++i) {
        reordered[i] = vertices[order[i]];
        uint32_t v = order[i];
        collapse_to[i] = deaths.level[v] == kSurvivor ? i : rank[deaths.into[v]];
    }
    std::copy(reordered.begin(), reordered.end(), vertices.begin());
    for (uint32_t& index : indices) index = rank[index];

    // A triangle vanishes at the largest vNum at which two of its corners are one vertex;
    // that only grows more true as vNum falls, so it is found by bisection.
    auto degenerateAt = [&](size_t t, uint32_t vnum) {
        uint32_t a = collapsedIndex(collapse_to, indices[3 * t], vnum), b = collapsedIndex(collapse_to, indices[3 * t + 1], vnum),
                 c = collapsedIndex(collapse_to, indices[3 * t + 2], vnum);
        return a == b || b == c || a == c;
    };
    const size_t triangles = indices.size() / 3;
    std::vector<uint32_t> vanish(triangles);
    for (size_t t = 0; t < triangles; ++t) {
        uint32_t lo = 1, hi = n;  // degenerate at lo (everything is one vertex at vNum 1)
        if (degenerateAt(t, n)) {
            vanish[t] = n;  // degenerate on input: never drawn
            continue;
        }
        while (hi - lo > 1) {
            uint32_t mid = lo + (hi - lo) / 2;
            (degenerateAt(t, mid) ? lo : hi) = mid;
        }
        vanish[t] = lo;
    }
    std::vector<uint32_t> by_vanish(triangles);
    std::iota(by_vanish.begin(), by_vanish.end(), 0u);
    std::stable_sort(by_vanish.begin(), by_vanish.end(), [&](uint32_t a, uint32_t b) { return vanish[a] < vanish[b]; });
    std::vector<uint32_t> sorted(indices.size());
    std::vector<uint32_t> sorted_vanish(triangles);
    for (size_t i = 0; i < triangles; ++i) {
        std::copy_n(indices.begin() + 3 * by_vanish[i], 3, sorted.begin() + 3 * i);
        sorted_vanish[i] = vanish[by_vanish[i]];
    }
    std::copy(sorted.begin(), sorted.end(), indices.begin());

    // Steps: the LOD with vNum vertices draws the triangles that vanish below vNum.
    uint32_t min_vertex_count = n;
    size_t drawn = 0;
    uint32_t referenced = 0;
    for (uint32_t vnum = 1; vnum <= n; ++vnum) {
        while (drawn < triangles && sorted_vanish[drawn] < vnum) {
            for (int k = 0; k < 3; ++k) referenced = std::max(referenced, indices[3 * drawn + k] + 1);
            ++drawn;
        }
        lod_steps[vnum - 1] = LodStep{uint32_t(drawn), referenced, 0.0f};
        if (drawn > 0) min_vertex_count = std::min(min_vertex_count, vnum);
    }
    // Every vertex of the LOD with vNum vertices has moved to a vertex of its own cell at the
    // coarsest level merged so far, the level of vertex vNum (levels fall with the index): no
    // point of a triangle moves farther than that cell's diagonal, nor does any LOD point lie
    // farther from the input (each is the same convex combination of moved corners).
    // Features thinner than the cell may fold flat and vanish.
    for (uint32_t vnum = min_vertex_count; vnum < n; ++vnum) {
        const double cell = double(cell_size) * std::exp2(double(deaths.level[order[vnum]]));
        lod_steps[vnum - 1].error = float(cell * std::sqrt(3.0) * (1.0 + 1e-6));
    }
    // Below the coarsest LOD nothing collapses further, and the steps repeat it.
    for (uint32_t v = 0; v < min_vertex_count; ++v) {
        collapse_to[v] = v;
        lod_steps[v] = lod_steps[min_vertex_count - 1];
    }
    return min_vertex_count;
}

}  // namespace tessera
