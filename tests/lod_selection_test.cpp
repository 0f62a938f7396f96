// LOD selection: the budget holds, the answer depends only on camera, screen and N (never on
// threads), shares grow with N, and what is dropped is the least important.
#include <algorithm>
#include <random>

#include <gtest/gtest.h>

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

std::vector<Camera> someCameras(const SceneView& view, uint32_t count)
{
    CameraPath path = walkthroughPath(view, float(kWidth) / float(kHeight));
    std::vector<Camera> cameras;
    for (uint32_t i = 0; i < count; ++i) cameras.push_back(path.at(uint64_t(i) * path.frames.size() / count));
    return cameras;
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
        ASSERT_EQ(lod.dropped_objects, 0u);
        EXPECT_LE(lod.selected_triangles, budget);
        // Water-filling leaves only rounding to whole LOD steps unused.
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

TEST(LodSelection, DropsTheLeastImportantObjectsWhenEvenCoarsestLodsExceedTheBudget)
{
    SceneView view = lodPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    Camera camera = someCameras(view, 4)[0];
    selectLod(view, camera, kWidth, kHeight, 2'000, pool, lod);
    ASSERT_GT(lod.dropped_objects, 0u);
    EXPECT_LE(lod.selected_triangles, 2'000u);
    expectConsistent(view, lod);
    // Every drawn object is at least as important (larger r/d) as every dropped one.
    auto importance = [&](uint32_t o) {
        const Aabb& box = view.objects[o].world_bounds;
        double r = 0.5 * double(glm::length(box.size()));
        double d = std::max(double(glm::length(box.center() - camera.eye)), r);
        return r / d;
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
    Scene scene = generatePlant({500'000, 6});
    prepareLod(scene, 2);
    SceneView view = scene.view();
    ThreadPool pool(2);
    LodSelection lod;
    uint64_t checked = 0;
    for (const Camera& camera : someCameras(view, 6)) {
        for (uint64_t budget : {uint64_t(3'000), uint64_t(30'000), uint64_t(150'000)}) {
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

TEST(LodSelection, BudgetTextIsParsedOrRejected)
{
    EXPECT_EQ(parseTriangleBudget("full", "--budget"), kFullDetail);
    EXPECT_EQ(parseTriangleBudget("2M", "--budget"), 2'000'000u);
    EXPECT_EQ(parseTriangleBudget("750000", "--budget"), 750'000u);
    for (const char* bad : {"", "0", "-5", "lots", "2X", "1e99"}) EXPECT_THROW(parseTriangleBudget(bad, "--budget"), InputError) << bad;
}

}  // namespace
}  // namespace tessera
