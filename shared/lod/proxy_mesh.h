#pragma once
// Far-field proxies (docs/method.md 4): one merged, simplified stand-in for the objects below a
// hierarchy node, drawn instead of them once the node is small on screen.
//
// The node's objects, each at its coarsest LOD within `detail` world units, are merged into
// one mesh in world space (copy 0's: copies move it by their offset) and clustered
// (lod/cluster_mesh.h) from cells `detail` wide, which fuses nearby parts. Each step's error
// adds the largest error of the parts it was made from, so it bounds the distance from the
// subtree at full detail, as the triangle inequality gives for the sampled measures.

#include <cstdint>
#include <vector>

#include "scene/scene.h"

namespace tessera {

struct ProxyMesh {
    uint32_t node = 0;  // of the scene's hierarchy
    std::vector<Vertex> vertices;   // world space, in collapse order
    std::vector<uint32_t> indices;  // ordered by when they vanish
    std::vector<uint32_t> collapse_to;
    std::vector<LodStep> lod_steps;  // errors in world units, from the subtree at full detail
    uint32_t min_vertex_count = 0;
    float parts_error = 0.0f;  // the largest error of the parts' LODs, in every step's error
};

// The proxy of hierarchy node `node` (block-relative, copy 0). `detail` > 0 and finite.
ProxyMesh buildProxy(const SceneView& scene, uint32_t node, float detail);

// The world-space geometry of the objects below `node` at the LOD within `detail` world units
// (0: full detail), merged: what buildProxy starts from, and what tests measure it against.
void mergeSubtree(const SceneView& scene, uint32_t node, float detail, std::vector<Vertex>& vertices,
                  std::vector<uint32_t>& indices, float* parts_error = nullptr);

}  // namespace tessera
