#pragma once
// Geometric distance between two triangle meshes, for judging simplification: the symmetric
// Hausdorff distance, estimated by dense sampling (the Metro approach: Cignoni, Rocchini and
// Scopigno, "Metro: measuring error on simplified surfaces", 1998).

#include <algorithm>
#include <cstdint>
#include <span>
#include <utility>

#include "scene/scene.h"

namespace tessera {

// The point of triangle abc nearest to p (a degenerate triangle: of its edges), in float or
// double vectors. Ericson, "Real-Time Collision Detection" (2005), 5.1.5.
template <typename Vec>
Vec closestOnTriangle(const Vec& p, const Vec& a, const Vec& b, const Vec& c)
{
    using Scalar = typename Vec::value_type;
    Vec ab = b - a, ac = c - a, ap = p - a;
    Scalar d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) return a;
    Vec bp = p - b;
    Scalar d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) return b;
    Scalar vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
    Vec cp = p - c;
    Scalar d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) return c;
    Scalar vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
    Scalar va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    Scalar denom = va + vb + vc;
    if (!(denom > 0)) {  // degenerate triangle: the closest of its edges' points
        Vec best = a;
        for (auto [s, e] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
            Vec d = e - s;
            Scalar len2 = glm::dot(d, d);
            Vec q = len2 > 0 ? s + d * std::clamp(glm::dot(p - s, d) / len2, Scalar(0), Scalar(1)) : s;
            if (glm::dot(p - q, p - q) < glm::dot(p - best, p - best)) best = q;
        }
        return best;
    }
    Scalar v = vb / denom, w = vc / denom;
    return a + ab * v + ac * w;
}

// Squared distance from p to triangle abc. Computed in double, relative to a: in float the
// barycentric terms cancel on slivers, and the face of a 1 m x 5 mm bar put its own centre
// 0.2 mm off itself (a mesh 2.6 mm from itself by sampled Hausdorff distance).
inline float distanceToTriangle2(const glm::vec3& p, const glm::vec3& a, const glm::vec3& b, const glm::vec3& c)
{
    const glm::dvec3 origin(a), q(glm::dvec3(p) - origin);
    glm::dvec3 d = q - closestOnTriangle(q, glm::dvec3(0.0), glm::dvec3(b) - origin, glm::dvec3(c) - origin);
    return float(glm::dot(d, d));
}

struct TriangleMesh {
    std::span<const Vertex> vertices;
    std::span<const uint32_t> indices;  // 3 per triangle, each < vertices.size()
};

// The largest distance from a point of `from` to the surface of `to`, over about `samples`
// points spread over `from` in proportion to area (a fixed low-discrepancy pattern per
// triangle) plus every vertex its triangles use. Deterministic. 0 if `from` has no triangle,
// infinity if only `to` has none.
double oneSidedHausdorff(const TriangleMesh& from, const TriangleMesh& to, uint32_t samples = 200000);

// max(oneSidedHausdorff(a, b), oneSidedHausdorff(b, a)).
double hausdorffDistance(const TriangleMesh& a, const TriangleMesh& b, uint32_t samples = 200000);

}  // namespace tessera
