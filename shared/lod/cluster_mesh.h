#pragma once
// Level of detail by vertex clustering, in the same prefix layout as simplifyMesh
// (scene/scene.h, lod/lod_prefix.h): the simplifier of far-field proxies.
//
// Half-edge collapse only merges vertices that share an edge, so a mesh made of many separate
// parts (a subtree's objects merged) can never come down below a few triangles per part.
// Clustering merges any vertices that fall into one cell of a grid, whether or not they are
// connected: at level k the cells are cell_size * 2^k wide, nested, and every cell is
// represented by the vertex of lowest input index in it. A vertex leaves at the first level at
// which it no longer represents its cell, collapsing into the vertex that does; the levels run
// until one cell holds everything. Nearby parts fuse and small ones vanish, so a far cluster
// keeps its mass in a handful of triangles.

#include <cstdint>
#include <span>

#include "scene/scene.h"

namespace tessera {

// Clusters one mesh and reorders it in place, with simplifyMesh's contract (lod/simplify_mesh.h):
// `vertices` permuted into collapse order, `indices` renumbered and their triangles ordered by
// when they vanish (those degenerate on input last), `collapse_to` and `lod_steps` written.
// A step's error is the diagonal of the coarsest cell merged at it: no vertex has moved farther
// (the classic bound of vertex clustering), so neither has any point of a triangle. `cell_size` (> 0, finite) is the finest level's cell width.
// Returns min_vertex_count: the vNum of the coarsest LOD that still draws a triangle (the
// vertex count when none does).
uint32_t clusterMesh(std::span<Vertex> vertices, std::span<uint32_t> indices, std::span<uint32_t> collapse_to,
                     std::span<LodStep> lod_steps, float cell_size);

}  // namespace tessera
