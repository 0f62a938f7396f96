#pragma once
// LOD preprocessing of a whole scene (docs/algorithms.md 4), and the check of its result that every
// loaded cache goes through.

#include <cstdint>
#include <string>

#include "scene/scene.h"

namespace tessera {

// Simplifies every mesh of `scene` once (instances share it) with simplifyMesh(), on
// `threads` threads (0: all cores), largest meshes first. Rewrites each mesh's range of
// scene.vertices and scene.indices in place (offsets and counts unchanged), sizes and fills
// scene.collapse_to and scene.lod_steps (parallel to scene.vertices) and sets every mesh's
// min_vertex_count. The result does not depend on `threads`. Logs progress at most every
// ~2 s, and one line at the end. Throws InputError if two meshes share vertices.
void prepareLod(Scene& scene, uint32_t threads);

// Checks what the renderer relies on in the LOD arrays, in O(vertices): both arrays parallel to
// the vertices; per mesh 1 <= min_vertex_count <= vertex_count; collapse_to[v] == v below
// min_vertex_count and < v from there on; for vNum in [min_vertex_count, vertex_count] steps
// that never decrease, with triangles <= the mesh's and referenced <= vertex_count, and errors
// that are finite, non-negative and never grow with vNum.
// A scene without LOD arrays passes if no mesh claims a LOD. Throws InputError naming
// `source`, the mesh and the problem.
void validateLod(const SceneView& scene, const std::string& source);

}  // namespace tessera
