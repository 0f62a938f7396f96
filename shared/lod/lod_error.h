#pragma once
// The geometric error of every LOD step of a prepared mesh: how far, in mesh units, the LOD
// with vNum vertices lies from full detail.
//
// Measured by replaying the collapse sequence from full detail down (the Metro idea of
// sampling, Cignoni et al. 1998, made incremental): full detail's vertices, triangle centres
// and edge midpoints, and the quarters of a sliver's edges, are sample points, each attached
// to the current triangle nearest it. A collapse changes only the triangles around the vertex
// that goes; their points are placed again on the nearest triangle around the position it
// goes into (any of the vertices there: a box corner's faces each have their own), so each
// point's distance is an upper bound of its true distance to the LOD. The other way round, each changed triangle's
// centre and edge midpoints are measured against the whole of full detail, through a tree
// over its triangles (triangle_tree.h). A step's error is the
// largest distance so far: the stored errors never increase with vNum, so a coarser LOD never
// claims less error than a finer one (the selection's bisection relies on it), and full
// detail has error 0.
//
// It is a sampled measure, not a proof: between the sample points the true distance can be
// larger (tests check the Hausdorff distance at many more points against it). Unlike the
// distance each vertex moves, it does not count motion within the surface: a pipe that loses
// rings along its length keeps error 0.

#include <cstdint>
#include <span>

#include "scene/scene.h"

namespace tessera {

// Fills lod_steps[v].error for every v of a mesh whose collapse_to and lod_steps (triangles,
// referenced) are already written. Only full detail's triangles (the first
// lod_steps.back().triangles) and the vertices they reference count.
void measureLodErrors(std::span<const Vertex> vertices, std::span<const uint32_t> indices,
                      std::span<const uint32_t> collapse_to, std::span<LodStep> lod_steps);

}  // namespace tessera
