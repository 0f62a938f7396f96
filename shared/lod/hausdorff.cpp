// Sampled Hausdorff distance with a bounding volume hierarchy over the target's triangles
// (triangle_tree.h).
// Closest point on a triangle: hausdorff.h.
// Ours: the R2 low-discrepancy sequence (Roberts, 2018) places the samples in each triangle,
// and each query starts from the previous sample's closest triangle as its bound, which
// prunes most of the tree because samples come in surface order.

#include "lod/hausdorff.h"
#include "lod/triangle_tree.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace tessera {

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
