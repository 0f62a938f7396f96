#pragma once
// The LOD of one mesh by half-edge collapse (docs/algorithms.md 4): a greedy sequence of
// collapses, cheapest quadric error first, run down to the coarsest mesh it can reach, and
// the mesh's arrays reordered so that every LOD of the sequence is a prefix (scene/scene.h,
// lod/lod_prefix.h).
//
// Topology is that of positions: vertices with equal positions are one point of the surface.
// A point with one normal is manifold (interior), border (on one boundary loop) or locked; a
// point with two normals on one seam line is a seam; one with up to four normals otherwise is
// a corner (a faceted surface's points, a box's corners, a seam meeting a boundary), on a
// boundary loop or not; anything else (more normals, non-manifold edges, several boundary
// loops) is locked. Border points and corners on a boundary move only along it, seam points
// only along their seam, and all vertices of a seam point or a corner move in the same
// collapse onto vertices of the target point: a seam's side by side, so the seam never opens
// (but see below); a corner's on the edge's triangles likewise, the others onto the target's
// vertex with the nearest normal, which must lie within 30 degrees of theirs or be opposite
// (the renderer shades a normal's line, not its sign): a box's top never takes its side's
// normal, but a thin bar's back face may fold onto its front. A fold loses the faces between
// (a bar's top and bottom), which the distance it moves does not measure: each step records
// the widest fold so far (LodStep::fold), and the selection draws a fold only once it is a
// tenth of a pixel wide (kFoldPixels); folds are ordered after the collapses that cost as much
// at 8 times their distance. Collapses that flip a
// triangle or break the link condition (would make the surface non-manifold) are rejected,
// except that a closed part down to a tetrahedron folds flat and vanishes, and a boundary
// loop of three edges closes.

#include <cstdint>
#include <span>

#include "scene/scene.h"

namespace tessera {

// Simplifies one mesh and reorders it in place.
//
// `vertices` (the mesh's, any order) are permuted into collapse order: the vertex collapsed
// first gets the highest index, the coarsest mesh's vertices the lowest ones. `indices` (3
// per triangle, each < vertices.size()) are renumbered accordingly and their triangles
// reordered by when they vanish: the coarsest mesh's first, then the others in the order
// opposite to their collapse, then the triangles that are degenerate on input (two equal
// positions), which no LOD draws.
//
// Writes `collapse_to` and `lod_steps`, each vertices.size() long: collapse_to[v] < v is the
// vertex v collapses into (v itself for v < the returned count), and lod_steps[v] describes
// the LOD with vNum = v + 1, its geometric error included (lod/lod_error.h); entries below
// the coarsest LOD repeat the coarsest one.
// Unreferenced vertices collapse first, then exact duplicates (same position and normal)
// into their first copy, at no error.
//
// Returns min_vertex_count, the vNum of the coarsest LOD (at least 1 for a mesh with vertices,
// 0 for one without). For every vNum in [min_vertex_count, vertices.size()], the first
// lod_steps[vNum - 1].triangles triangles, each index remapped by collapsedIndex(), hold no
// index >= vNum and no triangle with two equal indices.
//
// `attribute_keys`, if given (one per vertex), tell apart vertices of equal position and normal
// that differ in attributes the mesh does not store (a texture seam's two sides, named by their
// chart): they are distinct vertices of the point, a seam like one of two normals, never merged,
// and no vertex collapses onto one of another key, so no LOD's triangle spans two keys.
// `original_vertex`, if given (one per vertex), receives for each new index the vertex's index
// on input: what parallel per-vertex data (skin weights) is permuted by.
//
// Caveat: the vertices of a seam point or a corner take adjacent indices; at a vNum between
// them the point has moved on some sides only, which leaves a crack for that vNum; LOD
// selection (lod_selection.cpp) never stops there.
uint32_t simplifyMesh(std::span<Vertex> vertices, std::span<uint32_t> indices, std::span<uint32_t> collapse_to,
                      std::span<LodStep> lod_steps, std::span<const uint32_t> attribute_keys = {},
                      std::span<uint32_t> original_vertex = {});

}  // namespace tessera
