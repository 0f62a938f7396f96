// The object hierarchy: bounds that contain their subtrees, culling through it that finds
// exactly what testing every object finds, and a replicated scene's shared hierarchy that
// answers as one built over all its objects.
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "scene/footprints.h"
#include "lod/lod_selection.h"
#include "plant/plant.h"
#include "scene/camera.h"
#include "scene/object_hierarchy.h"
#include "scene/replicate.h"
#include "scene/screen_rect.h"
#include "synthetic_lod.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr uint32_t kWidth = 640, kHeight = 360;

// Cameras anywhere around and inside the scene, looking anywhere, with any field of view.
std::vector<Camera> randomCameras(const Aabb& bounds, uint32_t count, uint64_t seed)
{
    std::mt19937 rng{uint32_t(seed)};
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    glm::vec3 lo = bounds.min - bounds.size() * 0.3f, span = bounds.size() * 1.6f;
    std::vector<Camera> cameras;
    while (cameras.size() < count) {
        Camera c;
        c.eye = lo + span * glm::vec3(unit(rng), unit(rng), unit(rng));
        c.target = bounds.min + bounds.size() * glm::vec3(unit(rng), unit(rng), unit(rng));
        if (glm::length(c.target - c.eye) < 1e-3f) continue;
        c.fov_y_degrees = 20.0f + 100.0f * unit(rng);
        c.near_plane = 0.05f;
        cameras.push_back(c);
    }
    return cameras;
}

std::vector<uint8_t> bruteForce(std::span<const Object> objects, const glm::mat4& vp)
{
    std::vector<uint8_t> out(objects.size());
    for (size_t i = 0; i < objects.size(); ++i)
        out[i] = projectBox(objects[i].world_bounds, vp, kWidth, kHeight).kind != ScreenExtent::Kind::Outside;
    return out;
}

std::vector<uint8_t> throughHierarchy(const SceneView& view, const glm::mat4& vp, ThreadPool& pool)
{
    std::vector<uint8_t> out(view.objects.size());
    markVisibleObjects(view.hierarchy, view.objects, vp, pool,
                       [&](uint32_t i) { return projectBox(view.objects[i].world_bounds, vp, kWidth, kHeight).kind != ScreenExtent::Kind::Outside; },
                       out);
    return out;
}

// The largest size on screen (the selection's measure: box diagonal at its nearest depth) of
// the objects in view that `lod` does not draw.
double largestLeftOut(const SceneView& view, const Camera& camera, const LodSelection& lod)
{
    const ErrorProjection projection(camera, kWidth, kHeight);
    glm::mat4 vp = viewProjection(camera, float(kWidth) / kHeight);
    double largest = 0.0;
    for (uint32_t o = 0; o < view.objects.size(); ++o) {
        if (lod.vertices[o] != 0 || projectBox(view.objects[o].world_bounds, vp, kWidth, kHeight).kind == ScreenExtent::Kind::Outside)
            continue;
        largest = std::max(largest, double(view.objects[o].world_bounds.diagonal()) * projection.scaleAt(projection.nearestDepth(view.objects[o])));
    }
    return largest;
}

TEST(ObjectHierarchy, BoundsContainTheirSubtreesAndEveryObjectIsInOneLeaf)
{
    Scene scene = generatePlant({2'000'000, 4});
    scene.buildHierarchy();
    SceneView view = scene.view();
    ASSERT_GT(view.hierarchy.nodes.size(), 1000u);
    EXPECT_NO_THROW(validateHierarchy(view.hierarchy, view.objects, "plant"));
    for (const HierarchyNode& node : view.hierarchy.nodes) {
        ASSERT_LE(node.count, kHierarchyLeafObjects);
        if (node.leaf()) {
            float largest = 0.0f;
            for (uint32_t s = node.first; s < node.first + node.count; ++s)
                largest = std::max(largest, view.objects[view.hierarchy.slots[s]].world_bounds.diagonal());
            ASSERT_EQ(node.largest_diagonal, largest);  // the tightest bound, not just a bound
        } else {
            ASSERT_EQ(node.largest_diagonal, std::max(view.hierarchy.nodes[node.first].largest_diagonal,
                                                      view.hierarchy.nodes[node.first + 1].largest_diagonal));
        }
    }
    // The same input, the same hierarchy.
    ObjectHierarchy again = buildObjectHierarchy(scene.objects);
    ASSERT_EQ(again.slots, scene.hierarchy.slots);
    ASSERT_EQ(0, std::memcmp(again.nodes.data(), scene.hierarchy.nodes.data(), again.nodes.size() * sizeof(HierarchyNode)));
}

TEST(ObjectHierarchy, DamagedHierarchiesAreRejected)
{
    Scene scene = generatePlant({300'000, 2});
    scene.buildHierarchy();
    auto rejected = [&](auto damage, const char* what) {
        ObjectHierarchy h = scene.hierarchy;
        damage(h);
        EXPECT_THROW(validateHierarchy(h.view(), scene.objects, "damaged"), InputError) << what;
    };
    rejected([](ObjectHierarchy& h) { h.nodes[1].bounds.max.x -= 1.0f; }, "a child's box shrunk");
    rejected([](ObjectHierarchy& h) { h.nodes[0].first = 0; }, "a cycle");
    rejected([](ObjectHierarchy& h) { h.nodes[0].largest_diagonal *= 0.5f; }, "a largest object understated");
    rejected([](ObjectHierarchy& h) { h.slots[0] = h.slots[1]; }, "an object twice");
    rejected([](ObjectHierarchy& h) { h.copy_offsets.push_back(glm::vec3(1.0f)); }, "copies that do not fit the objects");
    for (HierarchyNode& node : scene.hierarchy.nodes)
        if (node.leaf()) {
            node.first = uint32_t(scene.hierarchy.slots.size());
            break;
        }
    EXPECT_THROW(validateHierarchy(scene.hierarchy.view(), scene.objects, "damaged"), InputError) << "a leaf past the slots";
}

TEST(ObjectHierarchy, CullingThroughItFindsExactlyWhatTestingEveryObjectFinds)
{
    Scene scene = generatePlant({2'000'000, 5});
    scene.buildHierarchy();
    SceneView view = scene.view();
    ThreadPool pool(3);
    uint64_t seen = 0, culled = 0;
    for (const Camera& camera : randomCameras(view.bounds, 150, 7)) {
        glm::mat4 vp = viewProjection(camera, float(kWidth) / kHeight);
        std::vector<uint8_t> expected = bruteForce(view.objects, vp);
        ASSERT_EQ(throughHierarchy(view, vp, pool), expected);
        for (uint8_t v : expected) (v ? seen : culled) += 1;
    }
    EXPECT_GT(seen, 0u);
    EXPECT_GT(culled, seen / 10);  // the cameras do cull: the test can fail
}

TEST(ObjectHierarchy, AReplicatedSceneSharesItsBlocksHierarchyAndAnswersAsOneBuiltOverEverything)
{
    Scene replicated = generatePlant({500'000, 3});
    replicated.buildHierarchy();
    const size_t block_nodes = replicated.hierarchy.nodes.size();
    replicateScene(replicated, 3, 4);
    ASSERT_EQ(replicated.hierarchy.nodes.size(), block_nodes);  // no rebuild, no memory per copy
    ASSERT_EQ(replicated.hierarchy.copy_offsets.size(), 12u);
    Scene built_out = replicated;
    built_out.buildHierarchy();
    ASSERT_EQ(built_out.hierarchy.copy_offsets.size(), 1u);
    SceneView a = replicated.view(), b = built_out.view();
    EXPECT_NO_THROW(validateHierarchy(a.hierarchy, a.objects, "replicated"));
    ThreadPool pool(2);
    for (const Camera& camera : randomCameras(a.bounds, 60, 9)) {
        glm::mat4 vp = viewProjection(camera, float(kWidth) / kHeight);
        std::vector<uint8_t> shared = throughHierarchy(a, vp, pool);
        ASSERT_EQ(shared, throughHierarchy(b, vp, pool));
        ASSERT_EQ(shared, bruteForce(a.objects, vp));
    }
}

TEST(ObjectHierarchy, SelectionWithItEqualsSelectionWithout)
{
    Scene with = generatePlant({1'000'000, 8});
    test::prepareSyntheticLod(with, 3);
    replicateScene(with, 2, 2);
    Scene without = with;
    without.hierarchy = ObjectHierarchy{};
    without.hierarchy.nodes.clear();
    SceneView a = with.view(), b = without.view();
    ASSERT_FALSE(a.hierarchy.empty());
    ASSERT_TRUE(b.hierarchy.empty());
    ThreadPool pool(2);
    // la and lb are reused from frame to frame, as a worker does; `fresh` is not.
    LodSelection la, lb;
    uint64_t dropped = 0;
    for (const Camera& camera : randomCameras(a.bounds, 20, 4)) {
        for (uint64_t budget : {uint64_t(2'000), uint64_t(20'000), uint64_t(100'000), uint64_t(400'000)}) {
            selectLod(a, camera, kWidth, kHeight, budget, pool, la);
            selectLod(b, camera, kWidth, kHeight, budget, pool, lb);
            ASSERT_EQ(la.vertices, lb.vertices);
            ASSERT_EQ(la.footprints, lb.footprints);
            ASSERT_EQ(selectionHash(la), selectionHash(lb));
            LodSelection fresh;
            selectLod(a, camera, kWidth, kHeight, budget, pool, fresh);
            ASSERT_EQ(fresh.vertices, la.vertices);
            ASSERT_EQ(fresh.triangles, la.triangles);
            ASSERT_EQ(selectionHash(fresh), selectionHash(la));
            dropped += la.dropped_objects;
            // The largest error it reports covers every object in view it did not draw.
            ASSERT_LE(largestLeftOut(a, camera, la), la.max_error_pixels * (1.0 + 1e-5)) << "budget " << budget;
        }
    }
    EXPECT_GT(dropped, 0u);  // thresholds large enough to leave subtrees out were tried
}

TEST(ObjectHierarchy, TheLargestReportedErrorCoversWhatTheWalkLeftOut)
{
    // No LOD: whatever is drawn has error 0, so only what was left out can make up the largest
    // error, and under an error limit the walk leaves subtrees out without looking at them.
    Scene scene = generatePlant({1'000'000, 6});
    scene.buildHierarchy();
    SceneView view = scene.view();
    ThreadPool pool(2);
    LodSelection lod;
    uint64_t checked = 0;
    for (const Camera& camera : randomCameras(view.bounds, 20, 11)) {
        selectLod(view, camera, kWidth, kHeight, 50'000'000, pool, lod, 6.0);
        double largest_left_out = largestLeftOut(view, camera, lod);
        ASSERT_LE(largest_left_out, lod.max_error_pixels * (1.0 + 1e-5));
        ASSERT_LE(lod.max_error_pixels, 6.0 * (1.0 + 1e-3));  // and it is still a bound within the limit
        checked += largest_left_out > 0.0 ? 1 : 0;
    }
    EXPECT_GT(checked, 5u);
}

}  // namespace
}  // namespace tessera
