#pragma once
// One far-field proxy (docs/algorithms.md 4): a merged, simplified stand-in for the objects below a
// hierarchy node, drawn instead of them once the node is small on screen.
//
// The parts (the node's objects, or the proxies of proxied nodes below it, each at its coarsest
// LOD within `detail` world units) are merged into one mesh in world space (copy 0's: copies
// move it by their offset) and clustered (lod/cluster_mesh.h) from cells `detail` wide, which
// fuses nearby parts. The proxy's finest LOD is the first clustered level: finer, it would cost
// what its parts cost. Each step's error adds the largest error of the parts it was made from,
// so by the triangle inequality it bounds the distance from the subtree at full detail.

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "scene/scene.h"

namespace tessera {

struct ProxyMesh {
    std::vector<Vertex> vertices;   // world space, in collapse order
    std::vector<uint32_t> indices;  // ordered by when they vanish
    std::vector<uint32_t> collapse_to;
    std::vector<LodStep> lod_steps;  // errors in world units, from the subtree at full detail
    uint32_t min_vertex_count = 0;
    float parts_error = 0.0f;  // the largest error of the parts' LODs, in every step's error
    // Merging: each triangle's colour (RGBA8, as Object::color). Built: the colour the parts
    // show from above (topDownColor), the one colour the proxy is drawn in.
    std::vector<uint32_t> triangle_colors;
    uint32_t color = 0;
};

// The mean colour of what a view from straight above sees of `triangles` (the highest
// triangle in each cell of a grid over their extent): a proxy's one colour, which the tops of
// a plant's pads, tanks and racks dominate as its views do, rather than faces no one sees.
uint32_t topDownColor(std::span<const Vertex> vertices, std::span<const uint32_t> indices, std::span<const uint32_t> triangle_colors);

// Appends the parts below hierarchy node `node` (block-relative, copy 0) at their LOD within
// `detail` world units (0: full detail) to `out`'s vertices, indices and triangle colours, and
// their largest error to out.parts_error. `proxy_of(n)` gives the built proxy of a node
// below, or nullptr: where it gives one whose finest LOD is within `detail`, that proxy
// stands for its subtree; if not given, only objects are merged.
void mergeParts(const SceneView& scene, uint32_t node, float detail, const std::function<const ProxyMesh*(uint32_t)>& proxy_of,
                ProxyMesh& out);

// The proxy of `node`: its parts merged and clustered. `detail` > 0 and finite.
ProxyMesh buildProxy(const SceneView& scene, uint32_t node, float detail,
                     const std::function<const ProxyMesh*(uint32_t)>& proxy_of = {});

}  // namespace tessera
