// Median split on the longest axis of the centroids, four triangles a leaf; queries visit
// the nearer child first and prune by box distance.
#include "lod/triangle_tree.h"

#include <algorithm>
#include <numeric>

namespace tessera {

namespace {

float boxDistance2(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& hi)
{
    glm::vec3 d = glm::max(glm::max(lo - p, p - hi), glm::vec3(0.0f));
    return glm::dot(d, d);
}

}  // namespace

TriangleTree::TriangleTree(const TriangleMesh& mesh) : mesh_(mesh)
{
    uint32_t count = uint32_t(mesh.indices.size() / 3);
    triangles_.resize(count);
    std::iota(triangles_.begin(), triangles_.end(), 0u);
    centroids_.resize(count);
    for (uint32_t t = 0; t < count; ++t) centroids_[t] = (corner(t, 0) + corner(t, 1) + corner(t, 2)) / 3.0f;
    if (count) build(0, count);
}

float TriangleTree::nearest2(const glm::vec3& p, uint32_t& hint) const
{
    float best = distance2(p, hint);
    uint32_t stack[64], depth = 0;
    stack[depth++] = 0;
    while (depth) {
        const Node& node = nodes_[stack[--depth]];
        if (boxDistance2(p, node.lo, node.hi) >= best) continue;
        if (node.count) {
            for (uint32_t i = node.first; i < node.first + node.count; ++i) {
                float d = distance2(p, triangles_[i]);
                if (d < best) best = d, hint = triangles_[i];
            }
            continue;
        }
        uint32_t l = node.first, r = node.first + 1;
        float dl = boxDistance2(p, nodes_[l].lo, nodes_[l].hi), dr = boxDistance2(p, nodes_[r].lo, nodes_[r].hi);
        if (dl < dr) std::swap(l, r), std::swap(dl, dr);
        if (dl < best) stack[depth++] = l;  // farther first onto the stack, nearer popped first
        if (dr < best) stack[depth++] = r;
    }
    return best;
}

float TriangleTree::distance2(const glm::vec3& p, uint32_t t) const
{
    return distanceToTriangle2(p, corner(t, 0), corner(t, 1), corner(t, 2));
}

void TriangleTree::build(uint32_t begin, uint32_t end)
{
    // Iterative over an explicit list keeps deep trees off the call stack.
    struct Job { uint32_t node, begin, end; };
    nodes_.push_back({});
    std::vector<Job> jobs{{0, begin, end}};
    while (!jobs.empty()) {
        Job job = jobs.back();
        jobs.pop_back();
        Aabb box, centres;
        for (uint32_t i = job.begin; i < job.end; ++i) {
            for (int k = 0; k < 3; ++k) box.extend(corner(triangles_[i], k));
            centres.extend(centroids_[triangles_[i]]);
        }
        nodes_[job.node].lo = box.min, nodes_[job.node].hi = box.max;
        if (job.end - job.begin <= 4) {
            nodes_[job.node].first = job.begin, nodes_[job.node].count = job.end - job.begin;
            continue;
        }
        glm::vec3 size = centres.size();
        int axis = size.x >= size.y && size.x >= size.z ? 0 : (size.y >= size.z ? 1 : 2);
        uint32_t mid = job.begin + (job.end - job.begin) / 2;
        std::nth_element(triangles_.begin() + job.begin, triangles_.begin() + mid, triangles_.begin() + job.end,
                         [&](uint32_t a, uint32_t b) {
                             return centroids_[a][axis] != centroids_[b][axis] ? centroids_[a][axis] < centroids_[b][axis]
                                                                               : a < b;
                         });
        uint32_t left = uint32_t(nodes_.size());
        nodes_.push_back({});
        nodes_.push_back({});
        nodes_[job.node].first = left, nodes_[job.node].count = 0;
        jobs.push_back({left, job.begin, mid});
        jobs.push_back({left + 1, mid, job.end});
    }
}

}  // namespace tessera
