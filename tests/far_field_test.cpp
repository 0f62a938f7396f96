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
        Scene s = generatePlant({1'000'000, 5});
        prepareLod(s, 2);
        s.buildHierarchy();
        addFarField(s, 2);
        return s;
    }();
    return scene;
}

std::vector<Camera> pathCameras(const SceneView& view, uint32_t count)
{
    return sampledWalkthrough(view, float(kWidth) / float(kHeight), count).frames;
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
                for (uint32_t s = node.first; s < node.first + node.count && covered; ++s) {
                    EXPECT_EQ(lod.vertices[copy * h.block_objects + h.slots[s]], 0u) << "object under a drawn proxy";
                }
                continue;
            }
            stack.push_back({node.first, covered});
            stack.push_back({node.first + 1, covered});
        }
    }
    EXPECT_EQ(drawn_proxies, lod.drawn_proxies);
    return drawn_proxies;
}

// A drawn proxy's node is no larger on screen than 1/kProxySizeShare thresholds, or holds no
// object larger than the threshold (sizes as the selection measures them: a box's diagonal at
// its nearest depth).
void expectProxiesSmallOnScreen(const SceneView& view, const Camera& camera, const LodSelection& lod)
{
    const ErrorProjection projection(camera, kWidth, kHeight);
    auto size = [&](const Aabb& box) { return double(box.diagonal()) * projection.scaleAt(projection.nearestDepth(box)); };
    const HierarchyView& h = view.hierarchy;
    const double tau = lod.threshold_pixels * (1.0 + 1e-4);
    for (uint32_t copy = 0; copy < h.copies(); ++copy)
        for (uint32_t n = 0; n < h.nodes.size(); ++n) {
            const HierarchyNode& node = h.nodes[n];
            if (node.proxy == 0 || lod.vertices[h.proxyObject(copy, node)] == 0) continue;
            const Object& proxy = view.objects[h.proxyObject(copy, node)];
            if (size(proxy.world_bounds) * kProxySizeShare <= tau) continue;
            // Large: then nothing below it would be drawn at this threshold.
            std::vector<uint32_t> stack{n};
            while (!stack.empty()) {
                const HierarchyNode& below = h.nodes[stack.back()];
                stack.pop_back();
                if (!below.leaf()) {
                    stack.insert(stack.end(), {below.first, below.first + 1});
                    continue;
                }
                for (uint32_t s = below.first; s < below.first + below.count; ++s) {
                    const Object& object = view.objects[copy * h.block_objects + h.slots[s]];
                    EXPECT_LE(size(object.world_bounds), tau) << "a large proxy of node " << n << " replaces a drawable object";
                }
            }
        }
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

TEST(FarField, DamagedProxyReferencesAreRejected)
{
    const Scene& scene = farFieldPlant();
    auto rejected = [&](auto damage, const char* what) {
        ObjectHierarchy h = scene.hierarchy;
        std::vector<Object> objects = scene.objects;
        damage(h, objects);
        EXPECT_THROW(validateHierarchy(h.view(), objects, "damaged"), InputError) << what;
    };
    auto proxied = [](ObjectHierarchy& h, int which) -> HierarchyNode& {
        for (HierarchyNode& node : h.nodes)
            if (node.proxy != 0 && which-- == 0) return node;
        throw std::logic_error("too few proxies");
    };
    rejected([&](ObjectHierarchy& h, std::vector<Object>&) { std::swap(proxied(h, 0).proxy, proxied(h, 1).proxy); }, "out of order");
    rejected([&](ObjectHierarchy& h, std::vector<Object>&) { proxied(h, 1).proxy = 0; }, "one missing");
    rejected([&](ObjectHierarchy& h, std::vector<Object>&) {
        for (HierarchyNode& node : h.nodes)
            if (node.leaf()) {
                node.proxy = h.block_proxies + 1;
                break;
            }
    }, "a leaf naming one");
    rejected([&](ObjectHierarchy& h, std::vector<Object>&) { ++h.block_proxies; }, "a count that does not fit the objects");
    rejected([&](ObjectHierarchy& h, std::vector<Object>& objects) {
        objects[h.view().proxyObject(0, proxied(h, 2))].world_bounds.max.y += 1e3f;
    }, "a proxy outside its node");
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
            expectProxiesSmallOnScreen(view, camera, a);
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

// The largest subtree on screen, away from the eye, of which something is in view (drawn at
// full detail) but nothing is drawn, neither an object below it nor a proxy at or above it:
// mass that vanished. `lod` may come from the scene without proxies (its arrays end early).
double largestVanished(const SceneView& view, const Camera& camera, const LodSelection& lod, const LodSelection& full)
{
    const HierarchyView& h = view.hierarchy;
    const ErrorProjection projection(camera, kWidth, kHeight);
    double largest = 0.0;
    for (uint32_t copy = 0; copy < h.copies(); ++copy) {
        const glm::vec3 offset = h.copy_offsets[copy];
        auto object_drawn = [&](const LodSelection& in, uint32_t slot) { return in.vertices[copy * h.block_objects + h.slots[slot]] != 0; };
        auto proxy_drawn = [&](const HierarchyNode& node) {
            uint32_t p = node.proxy != 0 ? h.proxyObject(copy, node) : UINT32_MAX;
            return p < lod.vertices.size() && lod.vertices[p] != 0;
        };
        // Bottom-up: per node, whether anything below is in view and whether anything is drawn.
        std::vector<std::pair<bool, bool>> state(h.nodes.size());
        for (size_t n = h.nodes.size(); n-- > 0;) {
            const HierarchyNode& node = h.nodes[n];
            bool seen = false, drawn = proxy_drawn(node);
            if (node.leaf()) {
                for (uint32_t s = node.first; s < node.first + node.count; ++s) {
                    seen |= object_drawn(full, s);
                    drawn |= object_drawn(lod, s);
                }
            } else {
                for (uint32_t c = node.first; c < node.first + 2; ++c) {
                    seen |= state[c].first;
                    drawn |= state[c].second;
                }
            }
            state[n] = {seen, drawn};
        }
        // Top-down: the first node on each path that vanished whole, unless a proxy above drew it.
        std::vector<uint32_t> stack{0};
        while (!stack.empty()) {
            const uint32_t n = stack.back();
            stack.pop_back();
            const HierarchyNode& node = h.nodes[n];
            if (proxy_drawn(node)) continue;
            const Aabb box{node.bounds.min + offset, node.bounds.max + offset};
            // The far field: a subtree around the eye is large on screen however small its objects.
            const double depth = projection.nearestDepth(box);
            if (state[n].first && !state[n].second && depth > 100.0 * projection.nearPlane()) {
                largest = std::max(largest, double(box.diagonal()) * projection.scaleAt(depth));
                continue;
            }
            if (!node.leaf()) stack.insert(stack.end(), {node.first, node.first + 1});
        }
    }
    return largest;
}

TEST(FarField, OnAReplicatedPlantLessMassVanishesWithProxies)
{
    // Without proxies a far cluster of objects, each too small to draw, vanishes whole; with
    // them it is drawn as its proxy. (They do not lower the largest error: a proxy replaces
    // objects that would be drawn only where its node is small on screen, kProxySizeShare, so
    // it frees little of the budget for the rest.) At a budget that drops most of the far site.
    Scene with = farFieldPlant();
    replicateScene(with, 3, 3);
    Scene without = farFieldPlant();
    without.buildHierarchy();  // drops the proxies
    replicateScene(without, 3, 3);
    ASSERT_EQ(without.view().hierarchy.block_proxies, 0u);
    ThreadPool pool(2);
    LodSelection a, b, full;
    double with_vanished = 0.0, without_vanished = 0.0;
    uint64_t proxies = 0;
    for (const Camera& camera : pathCameras(with.view(), 8)) {
        selectLod(with.view(), camera, kWidth, kHeight, kFullDetail, pool, full);
        selectLod(with.view(), camera, kWidth, kHeight, 30'000, pool, a);
        selectLod(without.view(), camera, kWidth, kHeight, 30'000, pool, b);
        with_vanished += largestVanished(with.view(), camera, a, full);
        without_vanished += largestVanished(with.view(), camera, b, full);  // b's objects index the same
        proxies += a.drawn_proxies;
    }
    EXPECT_GT(proxies, 0u);
    EXPECT_LT(with_vanished, without_vanished);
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
