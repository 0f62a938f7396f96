// The far field: proxies built for the hierarchy's large nodes, and a selection that draws a cut
// through the hierarchy (each subtree once: by its proxy, or by what lies below), fits the
// budget, depends on no thread count, and keeps distant mass that objects alone would drop.
#include <random>

#include <gtest/gtest.h>

#include "lod/far_field.h"
#include "lod/lod_selection.h"
#include "lod/prepare_lod.h"
#include "plant/plant.h"
#include "scene/camera_path.h"
#include "scene/replicate.h"
#include "util/error.h"

namespace tessera {
namespace {

constexpr uint32_t kWidth = 960, kHeight = 540;

const Scene& farFieldPlant()
{
    static const Scene scene = [] {
        Scene s = generatePlant({300'000, 5});
        prepareLod(s, 2);
        s.buildHierarchy();
        addFarField(s, 2);
        return s;
    }();
    return scene;
}

std::vector<Camera> pathCameras(const SceneView& view, uint32_t count)
{
    CameraPath path = walkthroughPath(view, float(kWidth) / float(kHeight));
    std::vector<Camera> cameras;
    for (uint32_t i = 0; i < count; ++i) cameras.push_back(path.at(uint64_t(i) * path.frames.size() / count));
    return cameras;
}

// The drawn proxies and objects form a cut: nothing drawn lies below a drawn proxy. Returns
// the proxies drawn.
uint64_t expectACut(const SceneView& view, const LodSelection& lod)
{
    const HierarchyView& h = view.hierarchy;
    uint64_t drawn_proxies = 0;
    for (uint32_t copy = 0; copy < h.copies(); ++copy) {
        // (node, whether a drawn proxy lies above it)
        std::vector<std::pair<uint32_t, bool>> stack{{0, false}};
        while (!stack.empty()) {
            auto [n, covered] = stack.back();
            stack.pop_back();
            const HierarchyNode& node = h.nodes[n];
            if (node.proxy != 0 && lod.vertices[h.proxyObject(copy, node)] != 0) {
                EXPECT_FALSE(covered) << "proxy of node " << n << " drawn below another";
                covered = true;
                ++drawn_proxies;
            }
            if (node.leaf()) {
                for (uint32_t s = node.first; s < node.first + node.count; ++s)
                    if (covered) EXPECT_EQ(lod.vertices[copy * h.block_objects + h.slots[s]], 0u) << "object under a drawn proxy";
                continue;
            }
            stack.push_back({node.first, covered});
            stack.push_back({node.first + 1, covered});
        }
    }
    EXPECT_EQ(drawn_proxies, lod.drawn_proxies);
    return drawn_proxies;
}

TEST(FarField, EveryLargeNodeHasAProxyWithinItsBoxAndValidLod)
{
    const Scene& scene = farFieldPlant();
    SceneView view = scene.view();
    EXPECT_NO_THROW(validateHierarchy(view.hierarchy, view.objects, "far field"));
    EXPECT_NO_THROW(validateLod(view, "far field"));
    ASSERT_GT(view.hierarchy.block_proxies, 10u);
    EXPECT_EQ(view.placedObjects().size() + view.hierarchy.block_proxies, view.objects.size());
    SceneStats stats = computeStats(view);
    EXPECT_EQ(stats.proxies, view.hierarchy.block_proxies);
    // The root stands for the whole plant in far fewer triangles than the plant's coarsest LODs.
    const HierarchyNode& root = view.hierarchy.nodes[0];
    ASSERT_NE(root.proxy, 0u);
    const Mesh& proxy = view.meshes[view.objects[view.hierarchy.proxyObject(0, root)].mesh];
    uint64_t coarsest = 0;
    for (const Object& o : view.placedObjects()) {
        const Mesh& m = view.meshes[o.mesh];
        coarsest += view.lod_steps[m.first_vertex + m.min_vertex_count - 1].triangles;
    }
    EXPECT_LT(uint64_t(view.lod_steps[proxy.first_vertex + proxy.min_vertex_count - 1].triangles) * 100, coarsest);
}

TEST(FarField, SelectionIsACutThatFitsTheBudgetForManyCamerasAndBudgets)
{
    SceneView view = farFieldPlant().view();
    ThreadPool one(1), three(3);
    std::mt19937 rng(5);
    LodSelection a, b;
    uint64_t proxies = 0;
    for (const Camera& camera : pathCameras(view, 16)) {
        for (int trial = 0; trial < 4; ++trial) {
            uint64_t budget = std::uniform_int_distribution<uint64_t>(500, 400'000)(rng);
            selectLod(view, camera, kWidth, kHeight, budget, one, a);
            selectLod(view, camera, kWidth, kHeight, budget, three, b);
            ASSERT_LE(a.selected_triangles, budget);
            ASSERT_EQ(a.vertices, b.vertices);
            ASSERT_EQ(a.footprints, b.footprints);
            ASSERT_EQ(selectionHash(a), selectionHash(b));
            uint64_t sum = 0;
            for (size_t o = 0; o < view.objects.size(); ++o) sum += a.triangles[o];
            ASSERT_EQ(sum, a.selected_triangles);
            proxies += expectACut(view, a);
            if (::testing::Test::HasFailure()) return;
        }
    }
    EXPECT_GT(proxies, 0u);  // the budgets tried made the cut go through proxies
}

TEST(FarField, FullDetailDrawsNoProxy)
{
    SceneView view = farFieldPlant().view();
    ThreadPool pool(2);
    LodSelection lod;
    for (const Camera& camera : pathCameras(view, 4)) {
        selectLod(view, camera, kWidth, kHeight, kFullDetail, pool, lod);
        EXPECT_EQ(lod.drawn_proxies, 0u);
        for (size_t o = view.placedObjects().size(); o < view.objects.size(); ++o) ASSERT_EQ(lod.vertices[o], 0u);
    }
}

TEST(FarField, ProxiesLowerTheLargestErrorUnderASmallBudget)
{
    // The same plant without proxies drops whole far clusters where this one draws them.
    const Scene& with = farFieldPlant();
    Scene without = with;
    without.buildHierarchy();  // drops the proxies
    ASSERT_EQ(without.view().hierarchy.block_proxies, 0u);
    ThreadPool pool(2);
    LodSelection a, b;
    double with_error = 0.0, without_error = 0.0;
    for (const Camera& camera : pathCameras(with.view(), 8)) {
        selectLod(with.view(), camera, kWidth, kHeight, 20'000, pool, a);
        selectLod(without.view(), camera, kWidth, kHeight, 20'000, pool, b);
        with_error += a.max_error_pixels;
        without_error += b.max_error_pixels;
    }
    EXPECT_LT(with_error, without_error);
}

TEST(FarField, ReplicationCopiesTheProxiesAndTheSelectionStaysACut)
{
    Scene scene = farFieldPlant();
    const uint32_t proxies = scene.hierarchy.block_proxies;
    replicateScene(scene, 2, 2);
    SceneView view = scene.view();
    EXPECT_NO_THROW(validateHierarchy(view.hierarchy, view.objects, "replicated"));
    EXPECT_EQ(view.objects.size(), 4 * (size_t(view.hierarchy.block_objects) + proxies));
    ThreadPool pool(2);
    LodSelection lod;
    uint64_t drawn = 0;
    for (const Camera& camera : pathCameras(view, 6)) {
        selectLod(view, camera, kWidth, kHeight, 50'000, pool, lod);
        ASSERT_LE(lod.selected_triangles, 50'000u);
        drawn += expectACut(view, lod);
    }
    EXPECT_GT(drawn, 0u);
}

}  // namespace
}  // namespace tessera
