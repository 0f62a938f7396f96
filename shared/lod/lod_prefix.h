#pragma once
// What a LOD of a prepared mesh is (scene/scene.h): the first tNum triangles of the mesh, each
// index remapped along the collapse chain until it falls below vNum. The GPU's reformation
// shader runs the same loop; this is the CPU reference that tests and tools use.

#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "scene/scene.h"

namespace tessera {

// The vertex that `index` has become in the LOD with `vnum` vertices. collapse_to[v] < v for
// every collapsed vertex, so the loop ends.
inline uint32_t collapsedIndex(std::span<const uint32_t> collapse_to, uint32_t index, uint32_t vnum)
{
    while (index >= vnum) index = collapse_to[index];
    return index;
}

// The smallest vNum in [coarse, fine] whose error and fold, in the steps' units, are at most
// `limit` and `fold_limit`; `steps` is a mesh's LodStep array (steps[v - 1] describes vNum = v).
// The caller guarantees that `fine` qualifies or is the finest there is, and that nothing
// below `coarse` does.
inline uint32_t vertexCountWithin(const LodStep* steps, uint32_t coarse, uint32_t fine, double limit,
                                  double fold_limit = std::numeric_limits<double>::infinity())
{
    const LodStep* first = steps + coarse - 1;
    const LodStep* last = steps + fine;  // one past vNum = fine
    const LodStep* found = std::partition_point(
        first, last, [&](const LodStep& s) { return double(s.error) > limit || double(s.fold) > fold_limit; });
    return std::min(uint32_t(found - steps) + 1, fine);
}

// The LOD step of a prepared mesh with `vnum` vertices, min_vertex_count <= vnum <= vertex_count.
inline LodStep lodStepOf(const SceneView& scene, const Mesh& mesh, uint32_t vnum)
{
    return scene.lod_steps[mesh.first_vertex + vnum - 1];
}

// The remapped indices (mesh-local, 3 per triangle) of the LOD of `mesh` with `vnum` vertices.
inline std::vector<uint32_t> lodIndices(const SceneView& scene, const Mesh& mesh, uint32_t vnum)
{
    auto collapse = scene.collapse_to.subspan(mesh.first_vertex, mesh.vertex_count);
    uint32_t triangles = lodStepOf(scene, mesh, vnum).triangles;
    std::vector<uint32_t> out(size_t(triangles) * 3);
    for (size_t i = 0; i < out.size(); ++i) out[i] = collapsedIndex(collapse, scene.indices[mesh.first_index + i], vnum);
    return out;
}

}  // namespace tessera
