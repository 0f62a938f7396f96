#pragma once
// LOD selection (docs/method.md 4 [design]): share a triangle budget N among the objects in
// the full-screen view frustum by their view-dependent importance, so that each gets a
// vertex count vNum (and with it a triangle count tNum, a prefix of its mesh).
//
// Importance is the projected area of the object's bounding sphere, (r / d)^2 (d clamped to
// at least r). The budget is water-filled: every visible object gets clamp(lambda * w, its
// coarsest LOD, full detail) triangles for the largest lambda whose total fits N, which hands
// what clamping frees to the others. The vNum chosen is the largest whose tNum does not exceed
// that share. When even the coarsest LODs of all visible objects exceed N, the least important
// objects are dropped (not drawn) until the rest fit.
//
// The result depends only on the scene, the camera, the screen and N: never on the screen
// partition or the number of threads (all sums are exact integer sums), so every worker
// computes the same selection.

#include <cstdint>
#include <limits>
#include <vector>

#include "balance/footprints.h"
#include "scene/camera.h"
#include "scene/scene.h"
#include "util/thread_pool.h"

namespace tessera {

inline constexpr uint64_t kFullDetail = std::numeric_limits<uint64_t>::max();  // N = everything
inline constexpr uint64_t kDefaultTriangleBudget = 2'000'000;  // about 4 fps of lavapipe, all cores

// Working memory of selectLod, kept from frame to frame (fresh memory costs page faults).
struct LodScratch {
    FootprintScratch footprints;
    std::vector<ObjectFootprint> visible;
    // The visible objects with at least one triangle, in object order:
    std::vector<uint32_t> index;   // into `visible`
    std::vector<double> weight;    // importance (r / d)^2
    std::vector<uint32_t> lo, hi;  // tNum of the coarsest LOD and of full detail
    std::vector<uint64_t> order;   // importance order, for dropping
    std::vector<char> keep;        // which candidates survive dropping
};

struct LodSelection {
    std::vector<uint32_t> vertices;   // vNum per object; 0: not drawn (outside the frustum, or dropped)
    std::vector<uint32_t> triangles;  // tNum per object; 0 where vertices is 0
    // One per drawn object, in object order, triangles = tNum: what the balancer works on.
    std::vector<ObjectFootprint> footprints;
    uint64_t budget = 0;              // N it was selected for
    uint64_t selected_triangles = 0;  // sum of triangles, <= budget
    uint64_t visible_objects = 0;     // in the frustum, with at least one triangle
    uint64_t dropped_objects = 0;     // visible, but not even their coarsest LOD fitted
    LodScratch scratch;
};

// The LOD step of `mesh` at full detail (vNum = vertex_count): the triangles that are not
// degenerate (all of them without LOD data) and the vertices they reference.
LodStep fullDetailOf(const SceneView& scene, const Mesh& mesh);

// Selects the LOD of every object of `scene` seen by `view_projection` on a W x H screen,
// eye at `eye`, under `budget` triangles (kFullDetail: every visible object at full detail).
// Reuses `out`'s capacity.
void selectLod(const SceneView& scene, const glm::mat4& view_projection, const glm::vec3& eye, uint32_t screen_width,
               uint32_t screen_height, uint64_t budget, ThreadPool& pool, LodSelection& out);

// The same from a camera.
void selectLod(const SceneView& scene, const Camera& camera, uint32_t screen_width, uint32_t screen_height,
               uint64_t budget, ThreadPool& pool, LodSelection& out);

// A hash of the selection's vNum of every object: equal in every worker of a frame.
uint64_t selectionHash(const LodSelection& lod);

// "full" -> kFullDetail, otherwise a positive count with an optional K/M/G suffix ("500K",
// "2M", "1500000"). Throws InputError naming `option` on anything else.
uint64_t parseTriangleBudget(const std::string& text, const char* option);

}  // namespace tessera
