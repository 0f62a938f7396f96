// Sampled Hausdorff distance with a bounding volume hierarchy over the target's triangles.
// Closest point on a triangle: hausdorff.h.
// Ours: the R2 low-discrepancy sequence (Roberts, 2018) places the samples in each triangle,
// and each query starts from the previous sample's closest triangle as its bound, which
// prunes most of the tree because samples come in surface order.

#include "lod/hausdorff.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace tessera {

namespace {

float boxDistance2(const glm::vec3& p, const glm::vec3& lo, const glm::vec3& hi)
{
    glm::vec3 d = glm::max(glm::max(lo - p, p - hi), glm::vec3(0.0f));
    return glm::dot(d, d);
}

class TriangleTree {
public:
    explicit TriangleTree(const TriangleMesh& mesh) : mesh_(mesh)
    {
        uint32_t count = uint32_t(mesh.indices.size() / 3);
        triangles_.resize(count);
        std::iota(triangles_.begin(), triangles_.end(), 0u);
        centroids_.resize(count);
        for (uint32_t t = 0; t < count; ++t) centroids_[t] = (corner(t, 0) + corner(t, 1) + corner(t, 2)) / 3.0f;
        if (count) build(0, count);
    }

    // Squared distance from p to the nearest triangle; `hint` (a triangle) is tried first and
    // updated to the nearest one.
    float nearest2(const glm::vec3& p, uint32_t& hint) const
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

private:
    struct Node {
        glm::vec3 lo, hi;
        uint32_t first;  // leaf: into triangles_; inner: the left child (right is first + 1)
        uint32_t count;  // leaf: triangles; 0 for an inner node
    };

    glm::vec3 corner(uint32_t t, int k) const { return mesh_.vertices[mesh_.indices[3 * t + k]].position; }
    float distance2(const glm::vec3& p, uint32_t t) const
    {
        glm::vec3 d = p - closestOnTriangle(p, corner(t, 0), corner(t, 1), corner(t, 2));
        return glm::dot(d, d);
    }

    void build(uint32_t begin, uint32_t end)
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

    TriangleMesh mesh_;
    std::vector<uint32_t> triangles_;
    std::vector<glm::vec3> centroids_;
    std::vector<Node> nodes_;
};

}  // namespace

double oneSidedHausdorff(const TriangleMesh& from, const TriangleMesh& to, uint32_t samples)
{
    uint32_t from_triangles = uint32_t(from.indices.size() / 3);
    if (from_triangles == 0) return 0.0;
    if (to.indices.size() < 3) return std::numeric_limits<double>::infinity();
    TriangleTree tree(to);
    auto corner = [&](uint32_t t, int k) { return from.vertices[from.indices[3 * t + k]].position; };

    double total_area = 0;
    for (uint32_t t = 0; t < from_triangles; ++t)
        total_area += 0.5 * double(glm::length(glm::cross(corner(t, 1) - corner(t, 0), corner(t, 2) - corner(t, 0))));

    float worst = 0;
    uint32_t hint = 0;
    double area_so_far = 0;
    uint64_t placed = 0, sequence = 0;
    for (uint32_t t = 0; t < from_triangles; ++t) {
        glm::vec3 a = corner(t, 0), ab = corner(t, 1) - a, ac = corner(t, 2) - a;
        worst = std::max(worst, tree.nearest2(a, hint));  // the vertices, each once per use: cheap with the hint
        area_so_far += 0.5 * double(glm::length(glm::cross(ab, ac)));
        uint64_t until = total_area > 0 ? uint64_t(area_so_far / total_area * samples) : 0;
        for (; placed < until; ++placed, ++sequence) {
            // R2: the plastic number's powers; folded into the triangle by reflection.
            double u = std::fmod(0.5 + 0.7548776662466927 * double(sequence), 1.0);
            double v = std::fmod(0.5 + 0.5698402909980532 * double(sequence), 1.0);
            if (u + v > 1) u = 1 - u, v = 1 - v;
            glm::vec3 p = a + ab * float(u) + ac * float(v);
            worst = std::max(worst, tree.nearest2(p, hint));
        }
    }
    for (uint32_t t = 0; t < from_triangles; ++t)
        for (int k = 1; k < 3; ++k) worst = std::max(worst, tree.nearest2(corner(t, k), hint));
    return std::sqrt(double(worst));
}

double hausdorffDistance(const TriangleMesh& a, const TriangleMesh& b, uint32_t samples)
{
    return std::max(oneSidedHausdorff(a, b, samples), oneSidedHausdorff(b, a, samples));
}

}  // namespace tessera
