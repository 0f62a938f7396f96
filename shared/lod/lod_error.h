#pragma once
// The geometric error of every LOD step of a prepared mesh: how far, in mesh units, the LOD
// with vNum vertices may lie from full detail (and full detail from it).
//
// The bound: a LOD is the image of full detail under the vertex map m(p) (collapsedIndex),
// each triangle mapped linearly onto the triangle, edge or point of its mapped corners. A point
// of a full-detail triangle therefore moves by at most the largest |p - m(p)| of the triangle's
// corners, and every point of the LOD is the image of such a point, so
//     Hausdorff(LOD(vNum), full detail) <= max over referenced p of |p - m_vNum(p)|.
// Stored is the non-increasing envelope of that maximum (the largest over every finer LOD too),
// so that a coarser LOD never claims less error than a finer one, which the selection's
// bisection relies on. Full detail has error 0.

#include <cstdint>
#include <span>

#include "scene/scene.h"

namespace tessera {

// Fills lod_steps[v].error for every v of a mesh whose collapse_to and lod_steps (triangles,
// referenced) are already written. Only vertices that full detail's triangles reference count.
// O(sum of the collapse chains' lengths).
void measureLodErrors(std::span<const Vertex> vertices, std::span<const uint32_t> indices,
                      std::span<const uint32_t> collapse_to, std::span<LodStep> lod_steps);

}  // namespace tessera
