#pragma once
// Geometric distance between two triangle meshes, for judging simplification: the symmetric
// Hausdorff distance, estimated by dense sampling (the Metro approach: Cignoni, Rocchini and
// Scopigno, "Metro: measuring error on simplified surfaces", 1998).

#include <cstdint>
#include <span>

#include "scene/scene.h"

namespace tessera {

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
