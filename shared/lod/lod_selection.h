#pragma once
// LOD selection (docs/algorithms.md 4 [design]): share a triangle budget N among the objects in
// the full-screen view frustum so that the largest error on screen is as small as it can be,
// giving each object a vertex count vNum (and with it a triangle count tNum, a prefix of its
// mesh).
//
// Each LOD step records how far it lies from full detail (lod/lod_error.h). Seen from the
// camera, a displacement of e world units at view depth z moves a point by at most
// e * F * c / z pixels (ErrorProjection). Not drawing an object at all is off by its whole
// size on screen. For a threshold tau in pixels every object takes the cheapest choice within
// tau: nothing when it is no larger than tau, else its coarsest LOD whose projected error is
// at most tau, and [design] at most kShapeErrorShare of its own size on screen, folding nothing
// wider than kFoldPixels (a far-field proxy whose finest LOD is coarser than that draws its
// finest). Without that share an object
// a few times larger than tau may be drawn anywhere within tau of its surface: a vessel 40
// pixels wide under tau = 21 px came out as shards. The selection is the smallest tau whose
// triangles fit N (bisection over tau's float bits, so at most 31 passes): it minimises the
// largest error on screen under the budget, dropping the smallest objects exactly when that
// frees triangles for larger errors elsewhere. `max_error_pixels` optionally stops earlier:
// tau is never below it.
//
// The threshold picks a cut through the object hierarchy where it has far-field proxies
// (lod/far_field.h): a node no larger than tau is dropped; a node whose proxy's finest error
// is within tau, and which is either no larger on screen than tau / kProxySizeShare or holds
// nothing larger than tau, is drawn as its proxy, at the proxy's coarsest LOD within tau, and
// nothing below it is; otherwise the cut goes on to its children. So a distant cluster of objects, each
// too small to draw, keeps its mass in a few triangles.
//
// The result depends only on the scene, the camera, the screen, N and the error limit: never
// on the screen partition or the number of threads (all sums are exact integer sums), so a
// wall computes it once a frame, in the coordinator, for every worker (wall/published_selection.h).

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "scene/footprints.h"
#include "scene/camera.h"
#include "scene/scene.h"
#include "util/thread_pool.h"

namespace tessera {

inline constexpr uint64_t kFullDetail = std::numeric_limits<uint64_t>::max();  // N = everything (util/parse.h reads "full" as it)
inline constexpr uint64_t kDefaultTriangleBudget = 2'000'000;  // about 4 fps of lavapipe, all cores
// The most a drawn object's LOD may lie from full detail, as a share of its size on screen
// (docs/RESULTS.md: 1/8 to 1/128 measured).
inline constexpr double kShapeErrorShare = 1.0 / 64.0;
// [design] A LOD that folds a thin part flat (LodStep::fold) is drawn only where the fold is
// at most this wide on screen, whatever the threshold: a grating's bars folded onto their
// sides keep their outline within millimetres, but lose the tops and bottoms that a grating
// seen from below shows even where they are half a pixel wide (docs/RESULTS.md: 0.5 px cost
// 3 dB in such frames, 0.1 px nothing).
inline constexpr double kFoldPixels = 0.1;
// [design] A proxy stands in for objects that would be drawn only once its node is at most
// 1/kProxySizeShare thresholds across on screen: a proxy may lie within tau of the geometry it
// replaces yet not look like it (a rack's gratings and rails clustered into a few shards,
// docs/RESULTS.md), so it replaces drawn objects only where a shard cannot be told from a rack.
// Where everything below would be dropped it stands in whatever its size: mass, not nothing.
inline constexpr double kProxySizeShare = 1.0 / 4.0;

// An object a walk of the hierarchy found in view and large enough, as it measured it.
// A far-field proxy is found like an object, with the threshold from which it may stand in.
struct FoundObject {
    ObjectFootprint footprint;
    double pixels_per_unit;  // projected error of one mesh unit of deviation
    float size_pixels;       // how large it is on screen
    // It is drawn at a threshold tau with enter_pixels <= tau < min(size_pixels, cover_pixels).
    float enter_pixels;  // a proxy: the threshold from which it may stand in (above); an object: -infinity
    float cover_pixels;  // the smallest enter_pixels of the proxies above it (+infinity: none)
};

// Working memory of selectLod, kept from frame to frame (fresh memory costs page faults).
// One entry per candidate (a visible object with at least one triangle), in object order.
struct LodScratch {
    FootprintScratch footprints;
    std::vector<ObjectFootprint> visible;
    std::vector<double> pixels_per_unit;  // projected error of one mesh unit of deviation
    std::vector<float> size_pixels;       // how large it is on screen: the error of not drawing it
    std::vector<float> enter_pixels, cover_pixels;  // as FoundObject's
    // vNum brackets of the bisection (before the seam rule; 0: not drawn): the answers at the
    // two ends of the threshold interval, and the one at its middle.
    std::vector<uint32_t> coarse, fine, middle;
    std::vector<uint32_t> active;  // the candidates whose answer the bisection has not settled
    std::vector<uint32_t> written;  // the objects drawn (tNum > 0), ascending: all that is not 0
    std::vector<std::vector<FoundObject>> found;  // per thread: what the last walk drew
    std::vector<FoundObject> sorted;              // all of it, in object order
    double left_out_pixels = 0.0;  // the largest size on screen the last walk left out (a bound)
};

struct LodSelection {
    std::vector<uint32_t> vertices;   // vNum per object; 0: not drawn (outside the frustum, or dropped)
    std::vector<uint32_t> triangles;  // tNum per object; 0 where vertices is 0
    // One per drawn object, in object order, triangles = tNum: what the balancer works on.
    std::vector<ObjectFootprint> footprints;
    uint64_t budget = 0;              // N it was selected for
    double error_limit = 0.0;         // the max_error_pixels it was selected with (0: none)
    uint64_t selected_triangles = 0;  // sum of triangles, <= budget
    // Candidates the threshold's cut reaches (in the frustum, with a triangle, larger on screen
    // than the bracket's low end, and not stood in for by a proxy), far-field proxies included.
    uint64_t visible_objects = 0;
    uint64_t dropped_objects = 0;     // visible, but no larger on screen than the threshold: not drawn
    uint64_t drawn_proxies = 0;       // far-field proxies drawn, each for a subtree of objects
    double threshold_pixels = 0.0;    // tau: no drawn object's projected error exceeds it
    // Projected errors in pixels (bounds, lod_error.h) of what is drawn; a dropped object
    // counts with its whole size on screen. The largest includes what the hierarchy walk left
    // out without looking at each object (bounded by the subtree's largest object); the mean is
    // over the candidates (visible_objects).
    double max_error_pixels = 0.0;
    double mean_error_pixels = 0.0;
    LodScratch scratch;
};

// The LOD step of `mesh` at full detail (vNum = vertex_count): the triangles that are not
// degenerate (all of them without LOD data) and the vertices they reference.
LodStep fullDetailOf(const SceneView& scene, const Mesh& mesh);

// How far on screen a deviation in the world may move a point, for one camera and screen:
// computed once a frame, asked once per object.
class ErrorProjection {
public:
    ErrorProjection(const Camera& camera, uint32_t screen_width, uint32_t screen_height);
    // Pixels a deviation of one world unit at view depth `depth` may move a point by, anywhere
    // in the view: F * c / depth with the focal length F = H / (2 tan(fov_y / 2)) and
    // c = sqrt(1 + tan_x^2 + tan_y^2) of the screen's half angles (the largest stretch of the
    // perspective divide at the screen's corners).
    double scaleAt(double depth) const { return focal_stretch_ / depth; }
    // The depth at which `object` is nearest the eye along the view direction, at least the
    // near plane: what its projected error is measured at.
    double nearestDepth(const Object& object) const { return nearestDepth(object.world_bounds); }
    double nearestDepth(const Aabb& box) const;
    double nearPlane() const { return near_plane_; }

private:
    double focal_stretch_;  // F * c
    glm::dvec3 eye_, forward_;
    double near_plane_;
};

// How much `object`'s transform may stretch a length (its largest column norm).
double largestScale(const Object& object);

// Selects the LOD of every object of `scene` seen by `camera` on a W x H screen under `budget`
// triangles (kFullDetail: every visible object at full detail) and, when max_error_pixels > 0,
// no finer than that error needs. Reuses `out`'s capacity. `progress`, if given, is called
// between passes and now and then during them, also from the pool's threads (a worker's
// heartbeat on large scenes: it must be thread-safe).
void selectLod(const SceneView& scene, const Camera& camera, uint32_t screen_width, uint32_t screen_height,
               uint64_t budget, ThreadPool& pool, LodSelection& out, double max_error_pixels = 0.0,
               const std::function<void()>& progress = {});

// Draws nothing in `lod`, for a scene of `objects` objects: zeroes the per-object entries its
// last selection wrote (or sizes the arrays afresh) and empties its drawn list and footprints.
void clearDrawn(LodSelection& lod, size_t objects);

// A hash of the selection's vNum of every object: equal in every worker of a frame.
uint64_t selectionHash(const LodSelection& lod);

}  // namespace tessera
