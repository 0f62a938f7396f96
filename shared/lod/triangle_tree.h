#pragma once
// A bounding volume hierarchy over a triangle mesh's triangles, for nearest-surface queries:
// the Hausdorff measure (hausdorff.h) and the LOD error replay (lod_error.h) both ask how far
// a point lies from a fixed mesh.

#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "lod/hausdorff.h"

namespace tessera {

class TriangleTree {
public:
    // Over every triangle of `mesh`, which must outlive the tree. An empty mesh gives a tree
    // that nearest2 must not be asked.
    explicit TriangleTree(const TriangleMesh& mesh);

    // Squared distance from p to the nearest triangle; `hint` (a triangle) is tried first and
    // updated to the nearest one.
    float nearest2(const glm::vec3& p, uint32_t& hint) const;

private:
    struct Node {
        glm::vec3 lo, hi;
        uint32_t first;  // leaf: into triangles_; inner: the left child (right is first + 1)
        uint32_t count;  // leaf: triangles; 0 for an inner node
    };

    glm::vec3 corner(uint32_t t, int k) const { return mesh_.vertices[mesh_.indices[3 * t + k]].position; }
    float distance2(const glm::vec3& p, uint32_t t) const;
    void build(uint32_t begin, uint32_t end);

    TriangleMesh mesh_;
    std::vector<uint32_t> triangles_;
    std::vector<glm::vec3> centroids_;
    std::vector<Node> nodes_;
};

}  // namespace tessera
