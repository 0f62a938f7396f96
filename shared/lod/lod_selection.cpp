#include "lod/lod_selection.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <numbers>
#include <numeric>
#include <span>

#include <glm/gtx/component_wise.hpp>
#include <xxhash.h>

#include "lod/lod_prefix.h"
#include "util/error.h"
#include "util/parse.h"

namespace tessera {

namespace {

constexpr size_t kMinChunk = 4096;

// The vertices of a seam point or a corner collapse one after the other (lod/simplify_mesh.h):
// stopping between them would move some sides of the point and open a crack, so the LOD goes on
// to the next vertex (finer, so its error stays within the threshold).
uint32_t pastSeams(const SceneView& scene, const Mesh& mesh, uint32_t vnum)
{
    const Vertex* vertices = scene.vertices.data() + mesh.first_vertex;
    while (vnum > mesh.min_vertex_count && vnum < mesh.vertex_count && vertices[vnum].position == vertices[vnum - 1].position)
        ++vnum;
    return vnum;
}

// How far on screen a drawn candidate of `size_pixels` may lie from full detail at threshold
// tau: tau, but never more than a share of its own size, so that what is drawn keeps its
// shape (a vessel 40 pixels wide under tau = 21 px could otherwise become a shard).
double errorAllowed(double tau, float size_pixels)
{
    return std::min(tau, kShapeErrorShare * double(size_pixels));
}

// The coarsest vNum in [coarse, fine] of `mesh` (with LOD data) that a candidate seen at
// `pixels_per_unit`, `size_pixels` across, may draw at threshold tau (before the seam rule):
// its error within errorAllowed, no fold wider than kFoldPixels.
uint32_t vertexCountWithinThreshold(const SceneView& scene, const Mesh& mesh, uint32_t coarse, uint32_t fine, double tau,
                                    float size_pixels, double pixels_per_unit)
{
    return vertexCountWithin(scene.lod_steps.data() + mesh.first_vertex, coarse, fine,
                             errorAllowed(tau, size_pixels) / pixels_per_unit, kFoldPixels / pixels_per_unit);
}

// The triangles `mesh` draws at vNum `raw` (before the seam rule; any vNum without LOD data).
uint32_t lodTriangles(const SceneView& scene, const Mesh& mesh, uint32_t raw)
{
    if (!mesh.hasLod()) return fullDetailOf(scene, mesh).triangles;
    return scene.lod_steps[mesh.first_vertex + pastSeams(scene, mesh, raw) - 1].triangles;
}

struct Candidates {
    const SceneView& scene;
    LodScratch& c;
    const std::function<void()>& passed;  // after each block of candidates, on the pool's threads
    const Mesh& meshOf(size_t i) const { return scene.meshes[scene.objects[c.visible[i].object].mesh]; }
    uint32_t trianglesAt(size_t i, uint32_t raw) const { return lodTriangles(scene, meshOf(i), raw); }
    bool isProxy(size_t i) const { return c.enter_pixels[i] >= 0.0f; }
    // Whether candidate i is drawn at threshold tau: larger than tau on screen, and (a proxy)
    // fine enough or (anything) not stood in for by a proxy above it.
    bool drawnAt(size_t i, double tau) const { return reachedAt(i, tau) && tau < double(c.size_pixels[i]); }
    // Whether the threshold's cut through the hierarchy reaches candidate i: drawn, or dropped
    // for its size; otherwise a proxy stands in for it, or its subtree for a proxy.
    bool reachedAt(size_t i, double tau) const { return double(c.enter_pixels[i]) <= tau && tau < double(c.cover_pixels[i]); }
};

// The triangles of every object candidate at full detail (where no proxy is drawn).
uint64_t fullTriangles(const Candidates& k)
{
    uint64_t full = 0;
    for (size_t i = 0; i < k.c.visible.size(); ++i)
        if (!k.isProxy(i)) full += k.trianglesAt(i, k.c.fine[i]);
    return full;
}

// A candidate's vNum at threshold `tau` (before the seam rule), searched within its bracket
// (an end at which it is not drawn bounds nothing); 0 when it is not drawn: no larger than tau
// on screen, so that leaving it out is within the threshold, or stood in for.
uint32_t vertexCountAt(const Candidates& k, size_t i, double tau)
{
    const LodScratch& c = k.c;
    if (!k.drawnAt(i, tau)) return 0;
    const Mesh& mesh = k.meshOf(i);
    if (!mesh.hasLod()) return mesh.vertex_count;
    return vertexCountWithinThreshold(k.scene, mesh, std::max(c.coarse[i], mesh.min_vertex_count),
                                      c.fine[i] != 0 ? c.fine[i] : mesh.vertex_count, tau, c.size_pixels[i], c.pixels_per_unit[i]);
}

// The vNum at threshold `tau` of every candidate in `which` into c.middle (searched within its
// bracket), and their triangles' sum. Integer sums per fixed block, so the total is the same
// for any number of threads.
uint64_t evaluate(const Candidates& k, std::span<const uint32_t> which, double tau, ThreadPool& pool)
{
    LodScratch& c = k.c;
    const size_t n = which.size();
    size_t blocks = std::max<size_t>(1, n / kMinChunk);
    std::vector<uint64_t> sums(blocks, 0);
    pool.parallelFor(blocks, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t b = begin; b < end; ++b) {
            uint64_t sum = 0;
            for (size_t j = b * n / blocks, last = (b + 1) * n / blocks; j < last; ++j) {
                uint32_t i = which[j];
                uint32_t raw = vertexCountAt(k, i, tau);
                c.middle[i] = raw;
                if (raw != 0) sum += k.trianglesAt(i, raw);
            }
            sums[b] = sum;
            k.passed();
        }
    });
    return std::accumulate(sums.begin(), sums.end(), uint64_t(0));
}

// One frame's view: what every walk over the objects needs.
struct Frame {
    const SceneView& scene;
    glm::mat4 view_projection;
    ErrorProjection projection;
    uint32_t width, height;
    std::function<void()> passed;
};

// How an object is seen: the projected error of one mesh unit, its size on screen, and the
// thresholds between which it may be drawn (FoundObject).
struct Seen {
    double pixels_per_unit;
    float size_pixels;
    float enter_pixels, cover_pixels;
};

constexpr float kInfinity = std::numeric_limits<float>::infinity();

// The size on screen of a box whose nearest point projects `per_world_unit` pixels per unit.
float sizeAt(const Aabb& box, double per_world_unit)
{
    return float(std::min(double(box.diagonal()) * per_world_unit, 1e30));
}

float sizeOnScreen(const ErrorProjection& projection, const Aabb& box)
{
    return sizeAt(box, projection.scaleAt(projection.nearestDepth(box)));
}

double pixelsPerUnit(const Object& object, double per_world_unit)
{
    double scale = per_world_unit * largestScale(object);
    return std::isfinite(scale) && scale > 0.0 ? scale : std::numeric_limits<double>::max();
}

// A bound on sizeOnScreen of every object below `node`, whose box moved to its copy is `box`:
// no object's diagonal is longer and none is nearer. The objects' boxes were moved by the
// same offset, which may round their diagonals and depths by an ulp of the coordinates; the
// margins cover that and the rounding of the two computations.
double largestOnScreen(const ErrorProjection& projection, const HierarchyNode& node, const Aabb& box)
{
    double coordinates = double(std::max(glm::compMax(glm::abs(box.min)), glm::compMax(glm::abs(box.max))));
    double slack = 1e-6 * coordinates;
    double depth = std::max(projection.nearestDepth(box) - slack, projection.nearPlane());
    return (double(node.largest_diagonal) + slack) * projection.scaleAt(depth) * (1.0 + 1e-4);
}

// Calls visit(footprint, seen, thread) for every object in view that is larger on screen than
// `tau` (every object in view when tau < 0) and not stood in for by a proxy fine enough at tau,
// and for every proxy on the way to them. With a hierarchy it walks only the subtrees that may
// hold one: a box holds boxes no larger on screen than itself (larger diagonal, nearer depth).
template <typename Visit>
double forEachLargerThan(const Frame& f, double tau, ThreadPool& pool, Visit&& visit)
{
    const SceneView& scene = f.scene;
    // The largest size on screen of what was left out for being no larger than tau: exact
    // for objects (in view), a bound for subtrees. Relaxed: read after the threads joined.
    std::atomic<double> left_out{0.0};
    auto leave_out = [&](double size) {
        double seen = left_out.load(std::memory_order_relaxed);
        while (size > seen && !left_out.compare_exchange_weak(seen, size, std::memory_order_relaxed)) {
        }
    };
    auto consider = [&](uint32_t o, uint32_t thread, float cover) {
        const Object& object = scene.objects[o];
        double per_world_unit = f.projection.scaleAt(f.projection.nearestDepth(object.world_bounds));
        float size = sizeAt(object.world_bounds, per_world_unit);
        const uint32_t triangles = scene.meshes[object.mesh].triangleCount();
        ObjectFootprint footprint;
        if (!(double(size) > tau)) {
            if (double(size) > left_out.load(std::memory_order_relaxed) &&
                footprintOf(object, o, triangles, f.view_projection, f.width, f.height, footprint))
                leave_out(double(size));
            return;
        }
        if (footprintOf(object, o, triangles, f.view_projection, f.width, f.height, footprint))
            visit(footprint, Seen{pixelsPerUnit(object, per_world_unit), size, -kInfinity, cover}, thread);
    };
    const HierarchyView& h = scene.hierarchy;
    if (h.covers(scene.staticObjects().size())) {
        auto enter = [&](NodeVisit& at) {
            if (at.node.proxy != 0) {
                // A proxy is a candidate wherever the walk reaches it larger than tau; below
                // it the walk goes on only while it is not fine enough.
                const uint32_t p = h.proxyObject(at.copy, at.node);
                const Object& proxy = scene.objects[p];
                const Mesh& mesh = scene.meshes[proxy.mesh];
                double per_world_unit = f.projection.scaleAt(f.projection.nearestDepth(proxy.world_bounds));
                double pixels_per_unit = pixelsPerUnit(proxy, per_world_unit);
                float size = sizeAt(proxy.world_bounds, per_world_unit);
                // It may stand in from the threshold at which it is fine enough and either its
                // node is small enough on screen (kProxySizeShare) or nothing below would be
                // drawn: where it replaces drawn objects it must not look unlike them, where
                // they would all vanish it keeps their mass.
                const double standing = std::min(kProxySizeShare * double(size), largestOnScreen(f.projection, at.node, at.box));
                float finest = std::max(float(double(fullDetailOf(scene, mesh).error) * pixels_per_unit), float(standing));
                if (!(double(size) > tau)) {
                    leave_out(double(size));
                    return false;
                }
                ObjectFootprint footprint;
                if (footprintOf(proxy, p, mesh.triangleCount(), f.view_projection, f.width, f.height, footprint))
                    visit(footprint, Seen{pixels_per_unit, size, finest, at.carried}, at.thread);
                if (double(finest) <= tau) return false;
                at.carried = std::min(at.carried, finest);
                return true;  // its children may have proxies fine enough, however small its objects
            }
            double bound = largestOnScreen(f.projection, at.node, at.box);
            if (bound > tau) return true;
            leave_out(bound);
            return false;
        };
        visitObjectsInView(h, f.view_projection, pool, enter, consider, f.passed);
    } else {
        const size_t placed = scene.placedObjects().size();
        pool.parallelFor(placed, kMinChunk, [&](size_t begin, size_t end, uint32_t thread) {
            for (size_t i = begin; i < end; ++i) consider(uint32_t(i), thread, kInfinity);
            f.passed();
        });
    }
    // A crowd moves every frame and is in no hierarchy: each instance is looked at.
    const size_t crowd_first = scene.staticObjects().size();
    pool.parallelFor(scene.crowd_objects, kMinChunk, [&](size_t begin, size_t end, uint32_t thread) {
        for (size_t i = begin; i < end; ++i) consider(uint32_t(crowd_first + i), thread, kInfinity);
        f.passed();
    });
    return left_out.load(std::memory_order_relaxed);
}

// The triangles of the selection at threshold `tau`, by one walk (an exact integer sum), the
// objects it draws into c.found (one list per thread, in no particular order) and the largest
// size of what it left out into c.left_out_pixels.
uint64_t walkAt(const Frame& f, double tau, ThreadPool& pool, LodScratch& c)
{
    std::vector<uint64_t> sums(pool.size(), 0);
    auto& found = c.found;
    found.resize(pool.size());
    for (auto& part : found) part.clear();
    c.left_out_pixels = forEachLargerThan(f, tau, pool, [&](const ObjectFootprint& footprint, const Seen& seen, uint32_t thread) {
        found[thread].push_back({footprint, seen.pixels_per_unit, seen.size_pixels, seen.enter_pixels, seen.cover_pixels});
        if (double(seen.enter_pixels) > tau) return;  // a proxy not fine enough: its subtree is drawn instead
        const Mesh& mesh = f.scene.meshes[f.scene.objects[footprint.object].mesh];
        uint32_t raw = mesh.hasLod() ? vertexCountWithinThreshold(f.scene, mesh, mesh.min_vertex_count, mesh.vertex_count, tau,
                                                                  seen.size_pixels, seen.pixels_per_unit)
                                     : mesh.vertex_count;
        sums[thread] += lodTriangles(f.scene, mesh, raw);
    });
    return std::accumulate(sums.begin(), sums.end(), uint64_t(0));
}

// Below this (pixels) the halving stops and every object in view is a candidate.
constexpr double kSmallestThreshold = 1.0 / 1024.0;

// The thresholds the bisection runs between: `low` too fine for the budget (or -1: none is),
// `high` fitting it. Halves from the largest size on screen until the budget no longer fits,
// each step a walk that visits only what is larger than its threshold, so the cost grows with
// what can be seen at the screen's resolution and not with the object count.
struct Bracket {
    double low = -1.0, high = 0.0;
    bool limit_fits = false;  // the error limit is the low end, and the budget fits at it
};

// Leaves in c the walk at `low` when low >= 0.
Bracket bracketThreshold(const Frame& f, uint64_t budget, double stop_at, ThreadPool& pool, LodScratch& c)
{
    Bracket b;
    float largest = 0.0f;
    const HierarchyView& h = f.scene.hierarchy;
    if (h.covers(f.scene.staticObjects().size())) {
        for (const glm::vec3& offset : h.copy_offsets) {
            const Aabb box{h.nodes[0].bounds.min + offset, h.nodes[0].bounds.max + offset};
            double bound = largestOnScreen(f.projection, h.nodes[0], box);
            if (h.nodes[0].proxy != 0) bound = std::max(bound, double(sizeOnScreen(f.projection, box)));  // the root's proxy
            largest = std::max(largest, float(std::min(bound, 1e30)));
        }
    } else {
        for (const Object& object : f.scene.placedObjects()) largest = std::max(largest, sizeOnScreen(f.projection, object.world_bounds));
    }
    for (const Object& object : f.scene.crowdObjects()) largest = std::max(largest, sizeOnScreen(f.projection, object.world_bounds));
    // A power of two at least as large as every object with its margin: nothing drawn fits.
    b.high = std::exp2(std::ceil(std::log2(std::max(double(largest), 1e-30) * 1.001)));
    for (double tau = b.high / 2.0; tau >= kSmallestThreshold; tau /= 2.0) {
        if (stop_at > 0.0 && tau <= stop_at) {  // no threshold below the error limit is wanted
            b.low = stop_at;
            b.limit_fits = walkAt(f, stop_at, pool, c) <= budget;
            return b;
        }
        if (walkAt(f, tau, pool, c) > budget) {
            b.low = tau;
            return b;
        }
        b.high = tau;
    }
    return b;
}

// Fills the candidates from what the last walk found and measured, in object order.
void gatherCandidates(const SceneView& scene, LodScratch& c)
{
    c.sorted.clear();
    for (const auto& part : c.found) c.sorted.insert(c.sorted.end(), part.begin(), part.end());
    std::sort(c.sorted.begin(), c.sorted.end(), [](const FoundObject& a, const FoundObject& b) { return a.footprint.object < b.footprint.object; });
    const size_t n = c.sorted.size();
    c.visible.resize(n);
    c.pixels_per_unit.resize(n);
    c.size_pixels.resize(n);
    c.enter_pixels.resize(n);
    c.cover_pixels.resize(n);
    for (auto* v : {&c.coarse, &c.fine, &c.middle}) v->resize(n);
    for (size_t i = 0; i < n; ++i) {
        const FoundObject& found = c.sorted[i];
        const Mesh& mesh = scene.meshes[scene.objects[found.footprint.object].mesh];
        c.visible[i] = found.footprint;
        c.pixels_per_unit[i] = found.pixels_per_unit;
        c.size_pixels[i] = found.size_pixels;
        c.enter_pixels[i] = found.enter_pixels;
        c.cover_pixels[i] = found.cover_pixels;
        c.coarse[i] = mesh.hasLod() ? mesh.min_vertex_count : mesh.vertex_count;
        c.fine[i] = mesh.vertex_count;
    }
}

// Thresholds closer than this many float steps (2^13 of the mantissa's 2^23: about 0.1%)
// are not told apart: a finer tau changes no picture, and each halving is a pass.
constexpr uint32_t kThresholdPrecision = 1u << 13;

// The smallest threshold in (bracket.low, bracket.high] (as float bits, bisected to within
// kThresholdPrecision) whose selection fits `budget`, leaving the answer at it in c.coarse.
// Stops early once the unused part is below 1/4096 of the budget.
//
// Candidates whose answer no threshold left in the interval can change (dropped below its low
// end, or the same vNum at both ends) leave the passes, their triangles kept as a constant:
// most of a large scene settles within a few passes.
float fittingThreshold(const Candidates& k, uint64_t budget, const Bracket& bracket, ThreadPool& pool)
{
    LodScratch& c = k.c;
    uint32_t fits = std::bit_cast<uint32_t>(float(bracket.high));
    uint32_t too_fine = bracket.low < 0.0 ? 0u : std::bit_cast<uint32_t>(float(bracket.low));
    c.active.resize(c.visible.size());
    std::iota(c.active.begin(), c.active.end(), 0u);
    evaluate(k, c.active, bracket.high, pool);  // the answer at the fitting end
    c.coarse.swap(c.middle);
    uint64_t settled = 0;  // triangles of the candidates that left
    const uint64_t slack = budget / 4096;
    while (fits - too_fine > kThresholdPrecision) {
        uint32_t mid = too_fine + (fits - too_fine) / 2;
        uint64_t total = settled + evaluate(k, c.active, double(std::bit_cast<float>(mid)), pool);
        std::vector<uint32_t>& end = total > budget ? c.fine : c.coarse;
        for (uint32_t i : c.active) end[i] = c.middle[i];
        (total > budget ? too_fine : fits) = mid;
        if (total <= budget && budget - total <= slack) break;
        const double low = double(std::bit_cast<float>(too_fine)), high = double(std::bit_cast<float>(fits));
        size_t kept = 0;
        for (uint32_t i : c.active) {
            // Drawn for tau in [enter, hi): never in (low, high], or throughout with one vNum.
            const double enter = double(c.enter_pixels[i]), hi = std::min(double(c.size_pixels[i]), double(c.cover_pixels[i]));
            if (low >= hi || high < enter) {
                c.coarse[i] = 0;
            } else if (enter <= low && high < hi && (c.coarse[i] == c.fine[i] || !k.meshOf(i).hasLod())) {
                settled += k.trianglesAt(i, c.coarse[i]);
            } else {
                c.active[kept++] = i;
            }
        }
        c.active.resize(kept);
    }
    return std::bit_cast<float>(fits);
}

}  // namespace

LodStep fullDetailOf(const SceneView& scene, const Mesh& mesh)
{
    if (!mesh.hasLod() || mesh.vertex_count == 0) return {mesh.triangleCount(), mesh.vertex_count};
    return scene.lod_steps[mesh.first_vertex + mesh.vertex_count - 1];
}

ErrorProjection::ErrorProjection(const Camera& camera, uint32_t screen_width, uint32_t screen_height)
    : eye_(camera.eye), forward_(glm::normalize(glm::dvec3(camera.target) - glm::dvec3(camera.eye))),
      near_plane_(camera.near_plane)
{
    double tan_y = std::tan(double(camera.fov_y_degrees) * std::numbers::pi / 360.0);
    double tan_x = tan_y * double(screen_width) / double(screen_height);
    double focal = double(screen_height) / (2.0 * tan_y);
    focal_stretch_ = focal * std::sqrt(1.0 + tan_x * tan_x + tan_y * tan_y);
}

double ErrorProjection::nearestDepth(const Aabb& box) const
{
    glm::dvec3 center(box.center()), half(box.size() * 0.5f);
    double depth = glm::dot(center - eye_, forward_) - glm::dot(half, glm::abs(forward_));
    return std::max(depth, near_plane_);
}

double largestScale(const Object& object)
{
    const glm::mat4& m = object.transform;
    return std::max({glm::length(glm::dvec3(m[0])), glm::length(glm::dvec3(m[1])), glm::length(glm::dvec3(m[2]))});
}

void clearDrawn(LodSelection& lod, size_t objects)
{
    // The per-object arrays are as long as the scene, but only the last selection's drawn
    // objects hold anything: clearing just those keeps the cost with what is seen.
    if (lod.vertices.size() == objects && lod.triangles.size() == objects) {
        for (uint32_t o : lod.scratch.written) lod.vertices[o] = lod.triangles[o] = 0;
    } else {
        lod.vertices.assign(objects, 0);
        lod.triangles.assign(objects, 0);
    }
    lod.scratch.written.clear();
    lod.footprints.clear();
}

void selectLod(const SceneView& scene, const Camera& camera, uint32_t screen_width, uint32_t screen_height,
               uint64_t budget, ThreadPool& pool, LodSelection& out, double max_error_pixels,
               const std::function<void()>& progress)
{
    auto passed = [&] {
        if (progress) progress();
    };
    LodScratch& c = out.scratch;
    clearDrawn(out, scene.objects.size());
    out.budget = budget;
    out.error_limit = max_error_pixels;
    out.selected_triangles = out.visible_objects = out.dropped_objects = out.drawn_proxies = 0;
    out.threshold_pixels = out.max_error_pixels = out.mean_error_pixels = 0.0;

    // Only objects larger on screen than the bracket's low end can be drawn at any threshold
    // the bisection tries: they are the candidates, found by walking the hierarchy.
    const Frame frame{scene, viewProjection(camera, float(screen_width) / float(screen_height)),
                      ErrorProjection(camera, screen_width, screen_height), screen_width, screen_height, passed};
    Bracket bracket;
    if (budget != kFullDetail) bracket = bracketThreshold(frame, budget, max_error_pixels, pool, c);
    if (bracket.low < 0.0) walkAt(frame, -1.0, pool, c);  // every object in view
    gatherCandidates(scene, c);
    const size_t n = c.visible.size();
    Candidates k{scene, c, passed};

    // Full detail when it fits and no error limit asks for less (tau = 0 would also coarsen
    // steps of zero error).
    double tau = 0.0;
    if (!bracket.limit_fits && (bracket.low >= 0.0 || (budget != kFullDetail && fullTriangles(k) > budget))) {
        tau = fittingThreshold(k, budget, bracket, pool);
    } else {
        for (size_t i = 0; i < n; ++i) c.coarse[i] = k.isProxy(i) ? 0 : c.fine[i];
    }
    if (max_error_pixels > tau) {
        // Coarser than the budget needs: search between nothing and the budget's answer.
        for (size_t i = 0; i < n; ++i) {
            if (c.coarse[i] != 0) c.fine[i] = c.coarse[i];
            c.coarse[i] = 0;
        }
        tau = max_error_pixels;
        c.active.resize(n);
        std::iota(c.active.begin(), c.active.end(), 0u);
        evaluate(k, c.active, tau, pool);
        std::swap(c.coarse, c.middle);
    }
    out.threshold_pixels = tau;

    double error_sum = 0.0, error_max = 0.0;
    out.visible_objects = 0;
    for (size_t i = 0; i < n; ++i) {
        uint32_t object = c.visible[i].object;
        const Mesh& mesh = k.meshOf(i);
        if (c.coarse[i] == 0 && !k.reachedAt(i, tau)) continue;  // stood in for, or standing in for nothing
        ++out.visible_objects;
        double error = double(c.size_pixels[i]);  // dropped: its whole size
        const uint32_t vnum = c.coarse[i] == 0 ? 0 : mesh.hasLod() ? pastSeams(scene, mesh, c.coarse[i]) : mesh.vertex_count;
        const uint32_t tnum = vnum == 0 ? 0 : k.trianglesAt(i, vnum);
        if (tnum != 0) {  // a coarsest LOD without a triangle draws nothing: dropped
            out.drawn_proxies += k.isProxy(i) ? 1 : 0;
            out.vertices[object] = vnum;
            out.triangles[object] = tnum;
            c.written.push_back(object);
            error = mesh.hasLod() ? double(scene.lod_steps[mesh.first_vertex + vnum - 1].error) * c.pixels_per_unit[i] : 0.0;
        } else {
            ++out.dropped_objects;
        }
        error_sum += error;
        error_max = std::max(error_max, error);
    }
    // What no walk reached was no larger on screen than the candidates' low end.
    out.max_error_pixels = std::max(error_max, c.left_out_pixels);
    out.mean_error_pixels = out.visible_objects > 0 ? error_sum / double(out.visible_objects) : 0.0;
    for (size_t i = 0; i < n; ++i) {
        ObjectFootprint f = c.visible[i];
        uint32_t t = out.triangles[f.object];
        out.selected_triangles += t;
        if (t == 0) continue;
        f.triangles = t;
        out.footprints.push_back(f);
    }
}

uint64_t selectionHash(const LodSelection& lod)
{
    // (object, vNum) of every object drawn, in object order: the same as hashing the whole
    // vNum array, at the cost of what is drawn.
    XXH3_state_t* state = XXH3_createState();
    XXH3_64bits_reset(state);
    for (uint32_t o : lod.scratch.written) {
        uint32_t pair[2] = {o, lod.vertices[o]};
        XXH3_64bits_update(state, pair, sizeof pair);
    }
    uint64_t hash = XXH3_64bits_digest(state);
    XXH3_freeState(state);
    return hash;
}

}  // namespace tessera
