// LOD selection: the budget holds, the answer depends only on camera, screen and N (never on
// threads), LODs grow finer with N, what is dropped is the smallest on screen, and the
// projected error it reports bounds what the screen shows.
#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "lod/hausdorff.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"
#include "lod/prepare_lod.h"
#include "plant/plant.h"
#include "scene/camera_path.h"
#include "synthetic_lod.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr uint32_t kWidth = 960, kHeight = 540;

const Scene& lodPlant()
{
    static const Scene scene = [] {
        Scene s = generatePlant({2'000'000, 3});
        test::prepareSyntheticLod(s, 7);
        return s;
    }();
    return scene;
}

// The plant simplified for real: LOD errors that mean something.
const Scene& simplifiedPlant()
{
    static const Scene scene = [] {
        Scene s = generatePlant({500'000, 6});
        prepareLod(s, 2);
        return s;
    }();
    return scene;
}

std::vector<Camera> someCameras(const SceneView& view, uint32_t count)
{
    return sampledWalkthrough(view, float(kWidth) / float(kHeight), count).frames;
}

// Everything an object's entry must satisfy, whatever the budget.
void expectConsistent(const SceneView& view, const LodSelection& lod)
{
    uint64_t sum = 0;
    for (size_t o = 0; o < view.objects.size(); ++o) {
        const Mesh& mesh = view.meshes[view.objects[o].mesh];
        uint32_t vnum = lod.vertices[o];
        if (vnum == 0) {
            ASSERT_EQ(lod.triangles[o], 0u);
            continue;
        }
        ASSERT_GE(vnum, mesh.min_vertex_count);
        ASSERT_LE(vnum, mesh.vertex_count);
        ASSERT_EQ(lod.triangles[o], lodStepOf(view, mesh, vnum).triangles);
        sum += lod.triangles[o];
    }
    EXPECT_EQ(sum, lod.selected_triangles);
    for (const ObjectFootprint& f : lod.footprints) ASSERT_EQ(f.triangles, lod.triangles[f.object]);
}

TEST(LodSelection, SumsToAtMostTheBudgetForManyCamerasAndBudgets)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    std::mt19937 rng(11);
    LodSelection lod;
    for (const Camera& camera : someCameras(view, 24)) {
        for (int trial = 0; trial < 4; ++trial) {
            uint64_t budget = std::uniform_int_distribution<uint64_t>(1'000, 3'000'000)(rng);
            selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
            ASSERT_LE(lod.selected_triangles, budget);
            expectConsistent(view, lod);
        }
    }
}

TEST(LodSelection, UsesMostOfTheBudgetWhenCoarsestLodsFit)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    LodSelection full, lod;
    for (const Camera& camera : someCameras(view, 8)) {
        selectLod(view, camera, kWidth, kHeight, kFullDetail, pool, full);
        uint64_t coarsest = 0;
        for (const ObjectFootprint& f : full.footprints) {
            const Mesh& mesh = view.meshes[view.objects[f.object].mesh];
            coarsest += lodStepOf(view, mesh, mesh.min_vertex_count).triangles;
        }
        uint64_t budget = coarsest + (full.selected_triangles - coarsest) / 3;
        selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
        EXPECT_LE(lod.selected_triangles, budget);
        // The bisection leaves only rounding to whole LOD steps unused.
        EXPECT_GT(double(lod.selected_triangles), 0.9 * double(budget));
    }
}

TEST(LodSelection, IsIdenticalForAnyThreadCount)
{
    SceneView view = lodPlant().view();
    ThreadPool one(1), three(3);
    LodSelection a, b;
    for (const Camera& camera : someCameras(view, 10)) {
        for (uint64_t budget : {uint64_t(5'000), uint64_t(400'000), uint64_t(1'500'000), kFullDetail}) {
            selectLod(view, camera, kWidth, kHeight, budget, one, a);
            selectLod(view, camera, kWidth, kHeight, budget, three, b);
            ASSERT_EQ(a.vertices, b.vertices);
            ASSERT_EQ(a.triangles, b.triangles);
            ASSERT_EQ(a.footprints, b.footprints);
        }
    }
}

TEST(LodSelection, FullBudgetDrawsEveryVisibleObjectAtFullDetail)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    LodSelection lod, large;
    Camera camera = someCameras(view, 3)[1];
    selectLod(view, camera, kWidth, kHeight, kFullDetail, pool, lod);
    ASSERT_GT(lod.visible_objects, 0u);
    EXPECT_EQ(lod.footprints.size(), lod.visible_objects);
    for (const ObjectFootprint& f : lod.footprints) {
        const Mesh& mesh = view.meshes[view.objects[f.object].mesh];
        ASSERT_EQ(lod.vertices[f.object], mesh.vertex_count);
    }
    // A budget above the full total is the same selection.
    selectLod(view, camera, kWidth, kHeight, lod.selected_triangles + 1, pool, large);
    EXPECT_EQ(large.vertices, lod.vertices);
    // Objects outside the frustum get nothing, whatever the budget.
    std::vector<ObjectFootprint> visible = computeFootprints(view.objects, view.meshes,
                                                             viewProjection(camera, float(kWidth) / kHeight), kWidth, kHeight, pool);
    std::vector<char> on_screen(view.objects.size(), 0);
    for (const ObjectFootprint& f : visible) on_screen[f.object] = 1;
    for (size_t o = 0; o < view.objects.size(); ++o) {
        if (!on_screen[o]) { ASSERT_EQ(lod.vertices[o], 0u); }
    }
}

TEST(LodSelection, SharesGrowWithTheBudget)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    LodSelection smaller, larger;
    for (const Camera& camera : someCameras(view, 6)) {
        selectLod(view, camera, kWidth, kHeight, 300'000, pool, smaller);
        selectLod(view, camera, kWidth, kHeight, 900'000, pool, larger);
        if (smaller.dropped_objects > 0) continue;
        for (size_t o = 0; o < view.objects.size(); ++o) ASSERT_GE(larger.vertices[o], smaller.vertices[o]) << o;
    }
}

TEST(LodSelection, DropsTheSmallestObjectsOnScreenWhenEvenCoarsestLodsExceedTheBudget)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    Camera camera = someCameras(view, 4)[0];
    selectLod(view, camera, kWidth, kHeight, 2'000, pool, lod);
    ASSERT_GT(lod.dropped_objects, 0u);
    EXPECT_LE(lod.selected_triangles, 2'000u);
    expectConsistent(view, lod);
    // Every drawn object is at least as large on screen as every dropped one.
    const ErrorProjection projection(camera, kWidth, kHeight);
    auto importance = [&](uint32_t o) {
        return double(float(projection.scaleAt(projection.nearestDepth(view.objects[o])) *
                     view.objects[o].world_bounds.diagonal()));
    };
    double least_drawn = 1e30, most_dropped = 0.0;
    std::vector<ObjectFootprint> visible = computeFootprints(view.objects, view.meshes,
                                                             viewProjection(camera, float(kWidth) / kHeight), kWidth, kHeight, pool);
    for (const ObjectFootprint& f : visible) {
        if (lod.vertices[f.object] > 0) least_drawn = std::min(least_drawn, importance(f.object));
        else most_dropped = std::max(most_dropped, importance(f.object));
    }
    EXPECT_GE(least_drawn, most_dropped * (1.0 - 1e-6));
}

TEST(LodSelection, SceneWithoutLodIsDrawnAtFullDetailOrDropped)
{
    Scene plain = generatePlant({300'000, 2});
    SceneView view = plain.view();
    ThreadPool pool(1);
    LodSelection lod;
    Camera camera = defaultCamera(view.bounds, float(kWidth) / kHeight);
    selectLod(view, camera, kWidth, kHeight, 50'000, pool, lod);
    EXPECT_LE(lod.selected_triangles, 50'000u);
    for (size_t o = 0; o < view.objects.size(); ++o) {
        if (lod.vertices[o]) { ASSERT_EQ(lod.triangles[o], view.meshes[view.objects[o].mesh].triangleCount()); }
    }
}

TEST(LodSelection, NeverStopsBetweenTheTwoVerticesOfASeamPoint)
{
    SceneView view = simplifiedPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    uint64_t checked = 0;
    for (const Camera& camera : someCameras(view, 6)) {
        for (uint64_t budget : {uint64_t(3'000), uint64_t(30'000), uint64_t(150'000), uint64_t(300'000)}) {
            selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
            for (const ObjectFootprint& f : lod.footprints) {
                const Mesh& mesh = view.meshes[view.objects[f.object].mesh];
                uint32_t vnum = lod.vertices[f.object];
                if (vnum == mesh.vertex_count || vnum == mesh.min_vertex_count) continue;
                const Vertex* v = view.vertices.data() + mesh.first_vertex;
                ASSERT_NE(v[vnum].position, v[vnum - 1].position) << "object " << f.object << " vNum " << vnum;
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 200u);
}

// Sample points of a drawn object's full detail and the nearest points of its LOD, both
// projected, and the other way round: on screen they lie within the selection's reported
// error (the error is measured at sample points, lod/lod_error.h: half as much again allowed).
TEST(LodSelection, ReportedErrorBoundsTheScreenSpaceDeviation)
{
    SceneView view = simplifiedPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    std::mt19937 rng(5);
    uint64_t measured = 0;
    double largest_seen = 0.0;
    struct World {
        std::vector<glm::dvec3> corners;  // 3 per triangle, in double: float closest points on long triangles are off
    };
    auto worldTriangles = [&](const Object& object, const Mesh& mesh, const std::vector<uint32_t>& indices) {
        World w;
        for (uint32_t i : indices)
            w.corners.push_back(glm::dmat4(object.transform) * glm::dvec4(glm::dvec3(view.vertices[mesh.first_vertex + i].position), 1.0));
        return w;
    };
    auto nearest = [](const World& w, const glm::dvec3& p) {
        glm::dvec3 best = w.corners[0];
        for (size_t t = 0; t < w.corners.size(); t += 3) {
            glm::dvec3 q = closestOnTriangle(p, w.corners[t], w.corners[t + 1], w.corners[t + 2]);
            if (glm::dot(q - p, q - p) < glm::dot(best - p, best - p)) best = q;
        }
        return best;
    };
    for (const Camera& camera : someCameras(view, 8)) {
        const ErrorProjection projection(camera, kWidth, kHeight);
        glm::mat4 vp = viewProjection(camera, float(kWidth) / kHeight);
        auto project = [&](const glm::dvec3& p, glm::dvec2& pixel) {
            glm::dvec4 clip = glm::dmat4(vp) * glm::dvec4(p, 1.0);
            if (clip.w <= camera.near_plane) return false;
            pixel = {(clip.x / clip.w * 0.5 + 0.5) * kWidth, (clip.y / clip.w * 0.5 + 0.5) * kHeight};
            return pixel.x >= 0 && pixel.x <= kWidth && pixel.y >= 0 && pixel.y <= kHeight;
        };
        for (uint64_t budget : {uint64_t(20'000), uint64_t(120'000)}) {
            selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
            ASSERT_LE(lod.mean_error_pixels, lod.max_error_pixels);
            if (lod.dropped_objects == 0) { ASSERT_LE(lod.max_error_pixels, lod.threshold_pixels); }
            for (int sample = 0; sample < 30 && !lod.footprints.empty(); ++sample) {
                const ObjectFootprint& f = lod.footprints[rng() % lod.footprints.size()];
                const Object& object = view.objects[f.object];
                const Mesh& mesh = view.meshes[object.mesh];
                uint32_t vnum = lod.vertices[f.object];
                if (mesh.triangleCount() > 3000 || lodStepOf(view, mesh, vnum).triangles == 0) continue;
                double reported = double(lodStepOf(view, mesh, vnum).error) * largestScale(object) *
                                  projection.scaleAt(projection.nearestDepth(object));
                ASSERT_LE(reported, lod.max_error_pixels * (1 + 1e-9));
                World full = worldTriangles(object, mesh, lodIndices(view, mesh, mesh.vertex_count));
                World coarse = worldTriangles(object, mesh, lodIndices(view, mesh, vnum));
                for (auto [from, to] : {std::pair{&full, &coarse}, std::pair{&coarse, &full}}) {
                    for (int k = 0; k < 60; ++k) {
                        size_t t = 3 * (rng() % (from->corners.size() / 3));
                        double a = double(rng() % 1000) / 1000.0, b = double(rng() % 1000) / 1000.0 * (1.0 - a);
                        glm::dvec3 p = from->corners[t] + a * (from->corners[t + 1] - from->corners[t]) +
                                      b * (from->corners[t + 2] - from->corners[t]);
                        glm::dvec2 at, near;
                        if (!project(p, at) || !project(nearest(*to, p), near)) continue;
                        double deviation = glm::length(at - near);
                        // Float world positions are off by about 1e-7 of their size, magnified there.
                        double depth = std::max(glm::dot(p - glm::dvec3(camera.eye), glm::normalize(glm::dvec3(camera.target - camera.eye))),
                                                double(camera.near_plane));
                        double rounding = 0.02 + 1e-6 * glm::length(p) * projection.scaleAt(depth);
                        ASSERT_LE(deviation, 1.5 * reported + rounding) << "object " << f.object << " vNum " << vnum;
                        largest_seen = std::max(largest_seen, deviation);
                        ++measured;
                    }
                }
            }
        }
    }
    EXPECT_GT(measured, 5'000u);
    EXPECT_GT(largest_seen, 0.2);  // the LODs do move the surface: the test can fail
}

// Calls check(object, mesh, step, pixels per mesh unit, world size in pixels, lod, budget) for
// every object with LOD drawn by the selections of the simplified plant over 10 cameras and
// `budgets`.
template <typename Check>
void forEachDrawnLod(std::initializer_list<uint64_t> budgets, Check&& check)
{
    SceneView view = simplifiedPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    for (const Camera& camera : someCameras(view, 10)) {
        const ErrorProjection projection(camera, kWidth, kHeight);
        for (uint64_t budget : budgets) {
            selectLod(view, camera, kWidth, kHeight, budget, pool, lod);
            for (const ObjectFootprint& f : lod.footprints) {
                const Object& object = view.objects[f.object];
                const Mesh& mesh = view.meshes[object.mesh];
                if (!mesh.hasLod()) continue;
                double per_world_unit = projection.scaleAt(projection.nearestDepth(object));
                check(f.object, mesh, lodStepOf(view, mesh, lod.vertices[f.object]), per_world_unit * largestScale(object),
                      double(object.world_bounds.diagonal()) * per_world_unit, lod, budget);
                if (::testing::Test::HasFatalFailure()) return;
            }
        }
    }
}

// What is drawn keeps its shape: no drawn object's LOD lies farther from full detail than a
// share of its own size on screen, however large the threshold. And the rule does bind:
// thresholds above that share of some drawn object's size occur.
TEST(LodSelection, NoDrawnObjectStraysFartherThanAShareOfItsSize)
{
    uint64_t checked = 0, bound = 0;
    forEachDrawnLod({5'000, 20'000, 120'000}, [&](uint32_t object, const Mesh&, const LodStep& step, double per_unit,
                                                  double size, const LodSelection& lod, uint64_t budget) {
        double error = double(step.error) * per_unit;
        ASSERT_LE(error, kShapeErrorShare * size * (1.0 + 1e-5)) << "object " << object << " N " << budget;
        ASSERT_LE(error, lod.threshold_pixels * (1.0 + 1e-9)) << "object " << object << " N " << budget;
        bound += lod.threshold_pixels > kShapeErrorShare * size ? 1 : 0;
        ++checked;
    });
    EXPECT_GT(checked, 3'000u);
    EXPECT_GT(bound, 1'000u);  // most of those drawn (4,626 of 5,709)
}

// A LOD that folds a thin part flat is drawn only where the fold is at most kFoldPixels wide on
// screen. Both sides occur: folded parts drawn, and parts whose meshes fold drawn unfolded.
TEST(LodSelection, DrawsAFoldOnlyWhereItIsATenthOfAPixelWide)
{
    const SceneView view = simplifiedPlant().view();
    uint64_t folded = 0, held_back = 0;
    forEachDrawnLod({20'000, 120'000, 300'000}, [&](uint32_t object, const Mesh& mesh, const LodStep& step, double per_unit,
                                                    double, const LodSelection&, uint64_t budget) {
        double fold = double(step.fold) * per_unit;
        ASSERT_LE(fold, kFoldPixels * (1.0 + 1e-9)) << "object " << object << " N " << budget;
        folded += fold > 0.0;
        held_back += fold == 0.0 && lodStepOf(view, mesh, mesh.min_vertex_count).fold > 0.0f;
    });
    EXPECT_GT(folded, 0u) << held_back;
    EXPECT_GT(held_back, 0u) << folded;
}

TEST(LodSelection, AnErrorLimitStopsBelowTheBudget)
{
    SceneView view = simplifiedPlant().view();
    ThreadPool pool(2);
    LodSelection unlimited, limited;
    for (const Camera& camera : someCameras(view, 6)) {
        selectLod(view, camera, kWidth, kHeight, 300'000, pool, unlimited);
        selectLod(view, camera, kWidth, kHeight, 300'000, pool, limited, 4.0);
        ASSERT_LE(limited.selected_triangles, unlimited.selected_triangles);
        ASSERT_GE(limited.threshold_pixels, 4.0);
        if (limited.dropped_objects == 0) { ASSERT_LE(limited.max_error_pixels, std::max(4.0, unlimited.threshold_pixels)); }
        for (size_t o = 0; o < view.objects.size(); ++o) ASSERT_LE(limited.vertices[o], unlimited.vertices[o]) << o;
    }
}

}  // namespace
}  // namespace tessera
