// The screen-partitioning load balancer: thread pool, wall layout, GPU tree, footprints,
// the single-step strip split (against the dissertation's fig. 3.2 and a brute force), and
// the balancer's modes (tiling, agreement between workers, balance, the time mode's motion).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <random>
#include <set>
#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>

#include "balance/balancer.h"
#include "scene/footprints.h"
#include "balance/gpu_tree.h"
#include "balance/strip_split.h"
#include "wall/wall_layout.h"
#include "scene/camera.h"
#include "util/error.h"
#include "util/thread_pool.h"

namespace tessera {
namespace {

Balancer balancerFor(const WallLayout& wall, const BalanceSettings& settings, ThreadPool& pool)
{
    return Balancer(wall.shape(), wall.screenWidth(), wall.screenHeight(), settings, pool);
}

// ---------------------------------------------------------------------------------------
// Helpers

float uniform(std::mt19937& rng, float lo, float hi)
{
    return std::uniform_real_distribution<float>(lo, hi)(rng);
}

uint32_t uniformInt(std::mt19937& rng, uint32_t lo, uint32_t hi)  // [lo, hi]
{
    return std::uniform_int_distribution<uint32_t>(lo, hi)(rng);
}

// Every R x C factorisation of K = 1..16.
std::vector<WallLayout> allLayouts(uint32_t tile_width, uint32_t tile_height)
{
    std::vector<WallLayout> layouts;
    for (uint32_t k = 1; k <= 16; ++k)
        for (uint32_t r = 1; r <= k; ++r)
            if (k % r == 0) layouts.push_back({r, k / r, tile_width, tile_height});
    return layouts;
}

std::string name(const WallLayout& wall)
{
    return std::to_string(wall.rows) + "x" + std::to_string(wall.columns);
}

// Independent of coveredSpan: pixel p is covered when it is the one holding x0, or when
// the open intervals (x0, x1) and (p, p + 1) meet.
bool coversPixel(float a0, float a1, uint32_t p)
{
    double x = double(p);
    return x == std::floor(double(a0)) || (x + 1.0 > double(a0) && x < double(a1));
}

// First and last covered pixel of [lo, hi) by scanning; false if none.
bool scanCovered(float a0, float a1, uint32_t lo, uint32_t hi, uint32_t& first, uint32_t& last)
{
    bool any = false;
    for (uint32_t p = lo; p < hi; ++p) {
        if (!coversPixel(a0, a1, p)) continue;
        if (!any) first = p;
        last = p;
        any = true;
    }
    return any;
}

// A scene of boxes around the origin seen from +Z, some of them beside the frustum (Outside)
// and some around or behind the eye (Unbounded).
struct BoxScene {
    std::vector<Mesh> meshes;
    std::vector<Object> objects;
};

BoxScene randomBoxes(std::mt19937& rng, size_t count)
{
    BoxScene s;
    for (uint32_t t : {0u, 1u, 12u, 500u, 20000u}) {
        Mesh m;
        m.index_count = 3 * t;
        s.meshes.push_back(m);
    }
    for (size_t i = 0; i < count; ++i) {
        Object o;
        o.mesh = uniformInt(rng, 0, uint32_t(s.meshes.size()) - 1);
        glm::vec3 c(uniform(rng, -14, 14), uniform(rng, -9, 9), uniform(rng, -12, 12));
        if (i % 17 == 0) c.z = uniform(rng, 8, 16);                  // at or behind the eye (z = 10)
        if (i % 23 == 0) c.x = uniform(rng, 40, 80);                 // beside the frustum
        glm::vec3 half(uniform(rng, 0, 3), uniform(rng, 0, 3), uniform(rng, 0, 3));
        if (i % 11 == 0) half.x = 0;                                 // a flat box
        o.world_bounds = {c - half, c + half};
        s.objects.push_back(o);
    }
    return s;
}

glm::mat4 testViewProjection(uint32_t width, uint32_t height)
{
    Camera camera;
    camera.eye = {0, 0, 10};
    camera.target = {0, 0, 0};
    return viewProjection(camera, float(width) / float(height));
}

// Footprints of every shape the balancer must handle on a W x H screen: inside, crossing
// `region`'s edges, off it, zero-width, on pixel edges, outside the screen by hand, and from
// real boxes (Unbounded ones covering the whole screen).
std::vector<ObjectFootprint> randomFootprints(std::mt19937& rng, uint32_t width, uint32_t height, const PixelRect& region,
                                              ThreadPool& pool)
{
    std::vector<ObjectFootprint> out;
    uint32_t n = uniformInt(rng, 0, 40);
    float w = float(width), h = float(height);
    for (uint32_t i = 0; i < n; ++i) {
        ObjectFootprint f;
        f.triangles = uniformInt(rng, 1, 100);
        f.object = i;
        switch (uniformInt(rng, 0, 5)) {
        case 0:  // anywhere on screen
            f.x0 = uniform(rng, 0, w), f.x1 = uniform(rng, f.x0, w);
            f.y0 = uniform(rng, 0, h), f.y1 = uniform(rng, f.y0, h);
            break;
        case 1: {  // small, inside the region
            float rx = float(region.x), ry = float(region.y);
            f.x0 = uniform(rng, rx, rx + float(region.width)), f.x1 = f.x0 + uniform(rng, 0, 6);
            f.y0 = uniform(rng, ry, ry + float(region.height)), f.y1 = f.y0 + uniform(rng, 0, 6);
            break;
        }
        case 2:  // straddling the region's start or end on both axes
            f.x0 = float(region.x) - uniform(rng, 0, 5), f.x1 = float(region.x + region.width) + uniform(rng, -3, 5);
            f.y0 = float(region.y) + uniform(rng, -5, 3), f.y1 = float(region.y + region.height) + uniform(rng, 0, 5);
            break;
        case 3:  // zero width, often on a pixel edge
            f.x0 = f.x1 = std::floor(uniform(rng, 0, w)) + (i % 2 ? 0.0f : 0.5f);
            f.y0 = uniform(rng, 0, h), f.y1 = f.y0;
            break;
        case 4:  // edges on whole pixels
            f.x0 = float(uniformInt(rng, 0, width)), f.x1 = float(uniformInt(rng, uint32_t(f.x0), width));
            f.y0 = float(uniformInt(rng, 0, height)), f.y1 = float(uniformInt(rng, uint32_t(f.y0), height));
            break;
        case 5:  // by hand, partly off the screen
            f.x0 = uniform(rng, -50, w), f.x1 = f.x0 + uniform(rng, 0, 80);
            f.y0 = uniform(rng, -50, h), f.y1 = f.y0 + uniform(rng, 0, 80);
            break;
        }
        out.push_back(f);
    }
    BoxScene boxes = randomBoxes(rng, uniformInt(rng, 0, 30));
    std::vector<ObjectFootprint> real =
        computeFootprints(boxes.objects, boxes.meshes, testViewProjection(width, height), width, height, pool);
    out.insert(out.end(), real.begin(), real.end());
    std::shuffle(out.begin(), out.end(), rng);
    return out;
}

// Footprints on a W x H screen; lopsided ones all sit in the top-left corner.
std::vector<ObjectFootprint> sceneFootprints(std::mt19937& rng, uint32_t width, uint32_t height, size_t count,
                                             bool lopsided)
{
    std::vector<ObjectFootprint> out;
    float w = float(width) * (lopsided ? 0.2f : 1.0f), h = float(height) * (lopsided ? 0.2f : 1.0f);
    for (size_t i = 0; i < count; ++i) {
        ObjectFootprint f;
        f.x0 = uniform(rng, 0, w), f.y0 = uniform(rng, 0, h);
        f.x1 = std::min(float(width), f.x0 + uniform(rng, 0, w * 0.05f));
        f.y1 = std::min(float(height), f.y0 + uniform(rng, 0, h * 0.05f));
        f.triangles = uniformInt(rng, 1, 1000);
        f.object = uint32_t(i);
        out.push_back(f);
    }
    return out;
}

// Every pixel of the screen in exactly one region, each region non-empty.
void expectTiling(const std::vector<PixelRect>& regions, const WallLayout& wall, const std::string& what)
{
    uint32_t width = wall.screenWidth(), height = wall.screenHeight();
    std::vector<uint8_t> owners(size_t(width) * height, 0);
    for (size_t w = 0; w < regions.size(); ++w) {
        const PixelRect& r = regions[w];
        ASSERT_FALSE(r.empty()) << what << " worker " << w;
        ASSERT_LE(r.x + r.width, width) << what << " worker " << w;
        ASSERT_LE(r.y + r.height, height) << what << " worker " << w;
        for (uint32_t y = r.y; y < r.y + r.height; ++y)
            for (uint32_t x = r.x; x < r.x + r.width; ++x) ++owners[size_t(y) * width + x];
    }
    size_t wrong = size_t(std::count_if(owners.begin(), owners.end(), [](uint8_t n) { return n != 1; }));
    EXPECT_EQ(wrong, 0u) << what << ": pixels not owned by exactly one worker";
}

double imbalance(std::span<const ObjectFootprint> footprints, const std::vector<PixelRect>& regions)
{
    uint64_t most = 0, sum = 0;
    for (const PixelRect& r : regions) {
        uint64_t t = trianglesIn(footprints, r);
        most = std::max(most, t);
        sum += t;
    }
    return sum == 0 ? 1.0 : double(most) / (double(sum) / double(regions.size()));
}

// ---------------------------------------------------------------------------------------
// ThreadPool

TEST(ThreadPool, CoversEveryIndexExactlyOnce)
{
    for (uint32_t threads : {1u, 2u, 4u, 7u}) {
        ThreadPool pool(threads);
        EXPECT_EQ(pool.size(), threads);
        for (size_t count : {size_t(0), size_t(1), size_t(5), size_t(100), size_t(10007)}) {
            for (size_t chunk : {size_t(0), size_t(1), size_t(3), size_t(64), size_t(100000)}) {
                std::vector<std::atomic<int>> hits(count);
                std::vector<std::atomic<int>> running(threads);
                std::atomic<bool> bad_thread{false}, shared_thread{false};
                pool.parallelFor(count, chunk, [&](size_t begin, size_t end, uint32_t thread) {
                    if (thread >= threads) {
                        bad_thread = true;
                        return;
                    }
                    if (running[thread].fetch_add(1) != 0) shared_thread = true;
                    for (size_t i = begin; i < end; ++i) hits[i].fetch_add(1);
                    running[thread].fetch_sub(1);
                });
                EXPECT_FALSE(bad_thread);
                EXPECT_FALSE(shared_thread) << "two bodies ran with one thread index at once";
                size_t wrong = 0;
                for (auto& h : hits) wrong += h.load() != 1;
                EXPECT_EQ(wrong, 0u) << threads << " threads, " << count << " indices, chunk " << chunk;
            }
        }
    }
}

TEST(ThreadPool, UsesSeveralThreadsAndTheCaller)
{
    ThreadPool pool(4);
    std::vector<std::atomic<int>> used(4);
    std::atomic<bool> caller_ran{false};
    auto caller = std::this_thread::get_id();
    pool.parallelFor(64, 1, [&](size_t, size_t, uint32_t thread) {
        used[thread] = 1;
        if (std::this_thread::get_id() == caller) caller_ran = true;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    });
    EXPECT_TRUE(caller_ran);
    int distinct = 0;
    for (auto& u : used) distinct += u.load();
    EXPECT_GE(distinct, 2);
}

TEST(ThreadPool, SizeOneRunsInlineOnTheCaller)
{
    ThreadPool pool(1);
    auto caller = std::this_thread::get_id();
    size_t calls = 0;
    pool.parallelFor(100000, 1, [&](size_t begin, size_t end, uint32_t thread) {
        EXPECT_EQ(std::this_thread::get_id(), caller);
        EXPECT_EQ(thread, 0u);
        EXPECT_EQ(begin, 0u);
        EXPECT_EQ(end, 100000u);
        ++calls;
    });
    EXPECT_EQ(calls, 1u);
}

TEST(ThreadPool, RethrowsOnTheCallerAndStaysUsable)
{
    for (uint32_t threads : {1u, 4u}) {
        ThreadPool pool(threads);
        EXPECT_THROW(pool.parallelFor(1000, 1,
                                      [&](size_t begin, size_t end, uint32_t) {
                                          for (size_t i = begin; i < end; ++i)
                                              if (i == 517) throw std::runtime_error("body failed");
                                      }),
                     std::runtime_error);
        std::atomic<size_t> sum{0};
        pool.parallelFor(1000, 1, [&](size_t begin, size_t end, uint32_t) { sum += end - begin; });
        EXPECT_EQ(sum.load(), 1000u);
    }
}

TEST(ThreadPool, NestedLoopsRunInline)
{
    ThreadPool pool(4);
    std::atomic<size_t> sum{0};
    pool.parallelFor(16, 1, [&](size_t begin, size_t end, uint32_t) {
        for (size_t i = begin; i < end; ++i)
            pool.parallelFor(10, 1, [&](size_t b, size_t e, uint32_t) { sum += e - b; });
    });
    EXPECT_EQ(sum.load(), 160u);
}

TEST(ThreadPool, GatherKeepsIndexOrder)
{
    ThreadPool pool(4);
    std::vector<size_t> out = parallelGather<size_t>(pool, 50000, 100, [](size_t i, std::vector<size_t>& o) {
        if (i % 3 == 0) o.push_back(i);
    });
    ASSERT_EQ(out.size(), 16667u);
    for (size_t k = 0; k < out.size(); ++k) ASSERT_EQ(out[k], 3 * k);
}

// ---------------------------------------------------------------------------------------
// WallLayout

TEST(WallLayout, WorkersAreNumberedColumnMajor)
{
    WallLayout wall{2, 3, 100, 50};
    EXPECT_EQ(wall.workers(), 6u);
    EXPECT_EQ(wall.screenWidth(), 300u);
    EXPECT_EQ(wall.screenHeight(), 100u);
    EXPECT_EQ(wall.tile(0), (PixelRect{0, 0, 100, 50}));
    EXPECT_EQ(wall.tile(1), (PixelRect{0, 50, 100, 50}));
    EXPECT_EQ(wall.tile(2), (PixelRect{100, 0, 100, 50}));
    EXPECT_EQ(wall.tile(5), (PixelRect{200, 50, 100, 50}));
    EXPECT_EQ(wall.tileColumn(3), 1u);
    EXPECT_EQ(wall.tileRow(3), 1u);
}

TEST(WallLayout, DefaultWallIsTheSquarestFactorisation)
{
    struct Case {
        uint32_t k, rows, columns;
    };
    for (Case c : {Case{1, 1, 1}, Case{2, 1, 2}, Case{3, 1, 3}, Case{4, 2, 2}, Case{5, 1, 5}, Case{6, 2, 3},
                   Case{8, 2, 4}, Case{9, 3, 3}, Case{12, 3, 4}, Case{16, 4, 4}, Case{18, 3, 6}, Case{7, 1, 7}}) {
        WallLayout wall = defaultWallFor(c.k);
        EXPECT_EQ(wall.rows, c.rows) << c.k;
        EXPECT_EQ(wall.columns, c.columns) << c.k;
    }
    EXPECT_THROW(defaultWallFor(0), InputError);
}

// ---------------------------------------------------------------------------------------
// GpuTree

uint32_t ceilLog2(uint32_t n)
{
    uint32_t bits = 0;
    while ((1u << bits) < n) ++bits;
    return bits;
}

TEST(GpuTree, ShapesForEveryLayoutUpToSixteen)
{
    for (const WallLayout& wall : allLayouts(10, 10)) {
        GpuTree tree = GpuTree::build(wall.shape());
        uint32_t k = wall.workers();
        ASSERT_EQ(tree.nodes().size(), k - 1) << name(wall);
        // Every worker is a leaf exactly once.
        std::vector<int> seen(k, 0);
        uint32_t leaves = 0;
        for (const GpuNode& node : tree.nodes())
            for (const TreeChild* c : {&node.first, &node.second})
                if (c->leaf) ++seen[c->index], ++leaves;
        if (k == 1) {
            EXPECT_EQ(tree.root(), (TreeChild{0, true}));
            seen[0] = 1, leaves = 1;
        }
        EXPECT_EQ(leaves, k) << name(wall);
        for (uint32_t w = 0; w < k; ++w) EXPECT_EQ(seen[w], 1) << name(wall) << " worker " << w;
        // Counts and ranges: children split the parent's tiles, ncl / ncr count them.
        auto tilesOf = [&](const TreeChild& c) -> uint32_t {
            if (c.leaf) return 1;
            const GpuNode& n = tree.nodes()[c.index];
            return (n.column_end - n.column_begin) * (n.row_end - n.row_begin);
        };
        for (const GpuNode& node : tree.nodes()) {
            uint32_t tiles = (node.column_end - node.column_begin) * (node.row_end - node.row_begin);
            EXPECT_EQ(node.ncl + node.ncr, tiles) << name(wall);
            EXPECT_EQ(node.ncl, tilesOf(node.first)) << name(wall);
            EXPECT_EQ(node.ncr, tilesOf(node.second)) << name(wall);
            EXPECT_GE(node.ncl, 1u);
            EXPECT_GE(node.ncr, 1u);
            // floor(n / 2) to the first child.
            uint32_t n = node.axis == SplitAxis::Columns ? node.column_end - node.column_begin : node.row_end - node.row_begin;
            uint32_t per = node.axis == SplitAxis::Columns ? node.row_end - node.row_begin : 1;
            EXPECT_EQ(node.ncl, n / 2 * per) << name(wall);
            if (node.axis == SplitAxis::Rows) {
                EXPECT_EQ(node.column_end - node.column_begin, 1u) << name(wall);
            }
        }
        // Paths: column splits above row splits, bounded depth, ending at the worker.
        uint32_t bound = ceilLog2(wall.columns) + ceilLog2(wall.rows);
        for (uint32_t w = 0; w < k; ++w) {
            std::vector<PathStep> path = tree.pathTo(w);
            EXPECT_LE(path.size(), bound) << name(wall) << " worker " << w;
            EXPECT_EQ(tree.depth(w), path.size());
            bool rows_started = false;
            TreeChild at = tree.root();
            for (const PathStep& step : path) {
                ASSERT_FALSE(at.leaf);
                ASSERT_EQ(step.node, at.index);
                const GpuNode& node = tree.nodes()[step.node];
                if (node.axis == SplitAxis::Rows) rows_started = true;
                EXPECT_FALSE(rows_started && node.axis == SplitAxis::Columns) << name(wall) << ": column split below a row split";
                at = node.child(step.side);
            }
            EXPECT_EQ(at, (TreeChild{w, true})) << name(wall);
        }
    }
}

// Fig. 3.5's 2 x 3 wall, with the first child taking floor(n / 2):
//   root: columns 0 | 1-2 (ncl 2, ncr 4)
//     first:  rows of column 0 (1 : 1): w0 | w1
//     second: columns 1 | 2 (2 : 2)
//       first:  rows of column 1: w2 | w3
//       second: rows of column 2: w4 | w5
TEST(GpuTree, TwoByThreeSpelledOut)
{
    GpuTree tree = GpuTree::build({2, 3});
    const auto& n = tree.nodes();
    ASSERT_EQ(n.size(), 5u);
    EXPECT_EQ(n[0].axis, SplitAxis::Columns);
    EXPECT_EQ(n[0].ncl, 2u);
    EXPECT_EQ(n[0].ncr, 4u);
    EXPECT_DOUBLE_EQ(n[0].balRatio(), 0.5);
    ASSERT_FALSE(n[0].first.leaf);
    ASSERT_FALSE(n[0].second.leaf);
    const GpuNode& left = n[n[0].first.index];
    const GpuNode& right = n[n[0].second.index];
    EXPECT_EQ(left.axis, SplitAxis::Rows);
    EXPECT_EQ(left.first, (TreeChild{0, true}));
    EXPECT_EQ(left.second, (TreeChild{1, true}));
    EXPECT_EQ(right.axis, SplitAxis::Columns);
    EXPECT_EQ(right.column_begin, 1u);
    EXPECT_EQ(right.column_end, 3u);
    EXPECT_EQ(right.ncl, 2u);
    EXPECT_EQ(right.ncr, 2u);
    const GpuNode& col1 = n[right.first.index];
    const GpuNode& col2 = n[right.second.index];
    EXPECT_EQ(col1.axis, SplitAxis::Rows);
    EXPECT_EQ(col1.first, (TreeChild{2, true}));
    EXPECT_EQ(col1.second, (TreeChild{3, true}));
    EXPECT_EQ(col2.first, (TreeChild{4, true}));
    EXPECT_EQ(col2.second, (TreeChild{5, true}));

    std::vector<PathStep> path4 = tree.pathTo(4);
    ASSERT_EQ(path4.size(), 3u);
    EXPECT_EQ(path4[0], (PathStep{0, TreeSide::Second}));
    EXPECT_EQ(path4[1], (PathStep{n[0].second.index, TreeSide::Second}));
    EXPECT_EQ(path4[2], (PathStep{right.second.index, TreeSide::First}));
    EXPECT_EQ(tree.depth(0), 2u);
    EXPECT_EQ(tree.depth(1), 2u);
    EXPECT_EQ(tree.depth(5), 3u);
}

// ---------------------------------------------------------------------------------------
// Footprints

TEST(Footprints, CoverageConvention)
{
    auto span = [](float a0, float a1, uint32_t lo, uint32_t hi) {
        PixelSpan s = coveredSpan(a0, a1, lo, hi);
        return s.empty() ? std::pair<uint32_t, uint32_t>{0, 0} : std::pair<uint32_t, uint32_t>{s.begin, s.end};
    };
    using P = std::pair<uint32_t, uint32_t>;
    EXPECT_EQ(span(2.5f, 4.5f, 0, 10), (P{2, 5}));
    EXPECT_EQ(span(2.0f, 4.0f, 0, 10), (P{2, 4}));   // ends on an edge: pixel 4 not reached
    EXPECT_EQ(span(3.0f, 3.0f, 0, 10), (P{3, 4}));   // zero width still covers a pixel
    EXPECT_EQ(span(3.7f, 3.7f, 0, 10), (P{3, 4}));
    EXPECT_EQ(span(-5.0f, 3.2f, 2, 10), (P{2, 4}));  // clipped to the region
    EXPECT_EQ(span(10.0f, 12.0f, 0, 10), (P{0, 0})); // beyond the end
    EXPECT_EQ(span(0.0f, 2.0f, 2, 10), (P{0, 0}));   // ends on the region's start
    EXPECT_EQ(span(-0.5f, -0.2f, 0, 10), (P{0, 0})); // in pixel -1: floor, not truncation
    EXPECT_EQ(span(-0.5f, 0.5f, 0, 10), (P{0, 1}));
    EXPECT_EQ(span(9.5f, 30.0f, 0, 10), (P{9, 10}));
    EXPECT_EQ(span(std::nanf(""), 3.0f, 0, 10), (P{0, 0}));
}

TEST(Footprints, DropsClampsAndCoversTheWholeScreen)
{
    ThreadPool pool(1);
    uint32_t width = 800, height = 600;
    glm::mat4 vp = testViewProjection(width, height);
    std::vector<Mesh> meshes(3);
    meshes[0].index_count = 3 * 7;
    meshes[1].index_count = 0;  // no triangles
    meshes[2].index_count = 3 * 100;
    auto object = [](uint32_t mesh, glm::vec3 lo, glm::vec3 hi) {
        Object o;
        o.mesh = mesh;
        o.world_bounds = {lo, hi};
        return o;
    };
    std::vector<Object> objects{
        object(0, {-1, -1, -1}, {1, 1, 1}),       // 0: in the middle
        object(2, {100, -1, -1}, {102, 1, 1}),    // 1: far right, outside
        object(1, {-1, -1, -1}, {1, 1, 1}),       // 2: no triangles
        object(0, {-1, -1, 5}, {1, 1, 20}),       // 3: around the eye: unbounded
        object(2, {3, -1, -1}, {30, 1, 1}),       // 4: crosses the right edge
        object(0, {-1, -1, 12}, {1, 1, 14}),      // 5: wholly behind the eye
    };
    std::vector<ObjectFootprint> fp = computeFootprints(objects, meshes, vp, width, height, pool);
    ASSERT_EQ(fp.size(), 3u);
    EXPECT_EQ(fp[0].object, 0u);
    EXPECT_EQ(fp[0].triangles, 7u);
    ScreenExtent e = projectBox(objects[0].world_bounds, vp, width, height);
    EXPECT_EQ(fp[0].x0, e.min.x);
    EXPECT_EQ(fp[0].y1, e.max.y);
    EXPECT_GT(fp[0].x0, 300.0f);
    EXPECT_LT(fp[0].x1, 500.0f);

    EXPECT_EQ(fp[1].object, 3u);
    EXPECT_EQ(fp[1], (ObjectFootprint{0, 0, 800, 600, 7, 3}));

    EXPECT_EQ(fp[2].object, 4u);
    EXPECT_EQ(fp[2].triangles, 100u);
    EXPECT_GT(fp[2].x0, 400.0f);
    EXPECT_EQ(fp[2].x1, 800.0f);
    EXPECT_GT(fp[2].y0, 0.0f);
    EXPECT_LT(fp[2].y1, 600.0f);
}

TEST(Footprints, TriangleCountOverloadAgreesAndOverrides)
{
    std::mt19937 rng(5);
    BoxScene s = randomBoxes(rng, 3000);
    ThreadPool pool(2);
    glm::mat4 vp = testViewProjection(1920, 1080);
    std::vector<uint32_t> counts;
    for (const Object& o : s.objects) counts.push_back(s.meshes[o.mesh].triangleCount());
    auto a = computeFootprints(s.objects, s.meshes, vp, 1920, 1080, pool);
    auto b = computeFootprints(s.objects, counts, vp, 1920, 1080, pool);
    EXPECT_EQ(a, b);
    EXPECT_GT(a.size(), 1000u);
    std::fill(counts.begin(), counts.end(), 0u);
    counts[5] = 9;
    auto c = computeFootprints(s.objects, counts, vp, 1920, 1080, pool);
    ASSERT_LE(c.size(), 1u);
    if (!c.empty()) {
        EXPECT_EQ(c[0].object, 5u);
    }
}

TEST(Footprints, IdenticalWithOneAndFourThreads)
{
    std::mt19937 rng(6);
    BoxScene s = randomBoxes(rng, 40000);
    ThreadPool one(1), four(4);
    glm::mat4 vp = testViewProjection(3840, 1080);
    auto a = computeFootprints(s.objects, s.meshes, vp, 3840, 1080, one);
    auto b = computeFootprints(s.objects, s.meshes, vp, 3840, 1080, four);
    EXPECT_EQ(a, b);
    for (size_t i = 1; i < a.size(); ++i) ASSERT_LT(a[i - 1].object, a[i].object);
    PixelRect half{1000, 0, 1920, 1080};
    EXPECT_EQ(footprintsIn(a, half, one), footprintsIn(a, half, four));
    for (SplitAxis axis : {SplitAxis::Columns, SplitAxis::Rows}) {
        StripCounts x = computeStripCounts(a, half, axis, 2048, one), y = computeStripCounts(a, half, axis, 2048, four);
        EXPECT_EQ(x.start, y.start);
        EXPECT_EQ(x.end, y.end);
        EXPECT_EQ(x.bounds, y.bounds);
    }
}

// ---------------------------------------------------------------------------------------
// Strip split

// Fig. 3.2: 16 strips, 10 objects given by (T, first strip, last strip), balRatio 1.
void figureThreeTwo(uint32_t strip_pixels)
{
    struct Obj {
        uint32_t t;
        int first, last;  // -1: crosses the left edge, 16: the right edge
    };
    const Obj objs[] = {{20, -1, 3}, {2, 3, 3},   {10, 3, 5},  {23, 4, 7},  {15, 5, 6},
                        {5, 7, 7},   {30, 8, 9},  {12, 10, 12}, {18, 10, 11}, {8, 11, 16}};
    uint32_t q = 16 * strip_pixels, x = 40;  // the region starts at x = 40 of a wider screen
    PixelRect region{x, 10, q, 30};
    float px = float(strip_pixels);
    std::vector<ObjectFootprint> fp;
    for (const Obj& o : objs) {
        ObjectFootprint f;
        f.x0 = o.first < 0 ? float(x) - 7.0f : float(x) + float(o.first) * px + 0.2f * px;
        f.x1 = o.last > 15 ? float(x + q) + 9.0f : float(x) + float(o.last) * px + 0.8f * px;
        f.y0 = 15.0f, f.y1 = 20.0f;
        f.triangles = o.t;
        fp.push_back(f);
    }
    fp.push_back({float(x), 50.0f, float(x + q), 60.0f, 1000, 0});  // below the region: not counted

    ThreadPool pool(1);
    StripCounts c = computeStripCounts(fp, region, SplitAxis::Columns, 16, pool);
    EXPECT_EQ(c.start, (std::vector<uint64_t>{20, 0, 0, 12, 23, 15, 0, 5, 30, 0, 30, 8, 0, 0, 0, 0}));
    EXPECT_EQ(c.end, (std::vector<uint64_t>{0, 0, 0, 22, 0, 10, 15, 28, 0, 30, 0, 18, 12, 0, 0, 8}));
    ASSERT_EQ(c.bounds.size(), 17u);
    for (uint32_t i = 0; i <= 16; ++i) EXPECT_EQ(c.bounds[i], x + i * strip_pixels);

    std::vector<uint64_t> prefix;
    uint64_t l = 0;
    for (uint64_t s : c.start) prefix.push_back(l += s);
    EXPECT_EQ(prefix, (std::vector<uint64_t>{20, 20, 20, 32, 55, 70, 70, 75, 105, 105, 135, 143, 143, 143, 143, 143}));

    std::vector<double> diffs = stripDiffs(c, 1.0);
    const double expected[] = {0.86, 0.86, 0.86, 0.74, 0.55, 0.37, 0.27, 0.10, 0.54, 1.76, 2.55, 6.15, 16.88, 16.88, 16.88};
    ASSERT_EQ(diffs.size(), 16u);
    for (int i = 0; i < 15; ++i) EXPECT_NEAR(diffs[size_t(i)], expected[i], 0.005) << "strip " << i;
    EXPECT_TRUE(std::isinf(diffs[15]));

    uint32_t line = stripSplit(fp, region, SplitAxis::Columns, 1, 1, 16, pool);
    EXPECT_EQ(line, x + 8 * strip_pixels);  // after strip 7
    EXPECT_DOUBLE_EQ(double(line - x) / double(q), 0.5);  // p-pos

    // The same along y.
    std::vector<ObjectFootprint> turned;
    for (const ObjectFootprint& f : fp) turned.push_back({f.y0, f.x0, f.y1, f.x1, f.triangles, 0});
    PixelRect turned_region{10, x, 30, q};
    EXPECT_EQ(stripSplit(turned, turned_region, SplitAxis::Rows, 1, 1, 16, pool), x + 8 * strip_pixels);
}

TEST(StripSplit, FigureThreeTwoOnSixteenPixels) { figureThreeTwo(1); }
TEST(StripSplit, FigureThreeTwoOnSixteenHundredPixels) { figureThreeTwo(100); }

TEST(StripSplit, StripsAreWholePixelsAndClamped)
{
    ThreadPool pool(1);
    std::vector<ObjectFootprint> none;
    StripCounts c = computeStripCounts(none, {5, 0, 10, 4}, SplitAxis::Columns, 3, pool);
    EXPECT_EQ(c.bounds, (std::vector<uint32_t>{5, 8, 11, 15}));
    c = computeStripCounts(none, {5, 0, 10, 4}, SplitAxis::Columns, 2048, pool);  // S > Q: one pixel each
    EXPECT_EQ(c.strips(), 10u);
    c = computeStripCounts(none, {0, 3, 10, 4}, SplitAxis::Rows, 1, pool);  // S < 2
    EXPECT_EQ(c.bounds, (std::vector<uint32_t>{3, 5, 7}));
    // No triangles: the even split, clamped to leave each side its workers.
    EXPECT_EQ(stripSplit(none, {5, 0, 10, 4}, SplitAxis::Columns, 1, 1, 16, pool), 10u);
    EXPECT_EQ(stripSplit(none, {5, 0, 10, 4}, SplitAxis::Columns, 1, 2, 16, pool), 8u);
    EXPECT_EQ(stripSplit(none, {0, 0, 6, 3}, SplitAxis::Rows, 2, 1, 16, pool), 2u);
    // Everything in the first pixel: the line still leaves ncl pixels to the first side.
    std::vector<ObjectFootprint> corner{{0.1f, 0.1f, 0.2f, 0.2f, 50, 0}};
    EXPECT_EQ(stripSplit(corner, {0, 0, 100, 100}, SplitAxis::Columns, 3, 5, 100, pool), 3u);
    // Everything in the last pixel: L = 0 left of it, so every Diff there is balRatio and the
    // first minimum is strip 0, as the decoded algorithm has it; the clamp keeps ncl pixels.
    std::vector<ObjectFootprint> far{{99.5f, 0.1f, 99.9f, 0.2f, 50, 0}};
    EXPECT_EQ(stripSplit(far, {0, 0, 100, 100}, SplitAxis::Columns, 3, 5, 100, pool), 3u);
    // Two objects, the heavier one last: the line after the first, clamped to leave ncr.
    std::vector<ObjectFootprint> two{{10.5f, 0.1f, 10.9f, 0.2f, 30, 0}, {99.5f, 0.1f, 99.9f, 0.2f, 50, 1}};
    EXPECT_EQ(stripSplit(two, {0, 0, 100, 100}, SplitAxis::Columns, 1, 1, 100, pool), 11u);
    EXPECT_EQ(stripSplit(two, {0, 0, 100, 100}, SplitAxis::Columns, 1, 1, 10, pool), 20u);
}

// S and E, the sides' triangle counts and the chosen line against counting every candidate
// line directly, over many random object sets.
TEST(StripSplit, MatchesBruteForceOnRandomSets)
{
    std::mt19937 rng(20240601);
    ThreadPool one(1), four(4);
    int balanced_sets = 0, straddling_sets = 0;
    for (int set = 0; set < 500; ++set) {
        uint32_t width = uniformInt(rng, 16, 420), height = uniformInt(rng, 16, 300);
        SplitAxis axis = set % 2 ? SplitAxis::Rows : SplitAxis::Columns;
        uint32_t ncl = uniformInt(rng, 1, 4), ncr = uniformInt(rng, 1, 4);
        uint32_t axis_size = axis == SplitAxis::Columns ? width : height;
        PixelRect region;
        region.width = uniformInt(rng, axis == SplitAxis::Columns ? std::max(2u, ncl + ncr) : 1, width);
        region.height = uniformInt(rng, axis == SplitAxis::Rows ? std::max(2u, ncl + ncr) : 1, height);
        region.x = uniformInt(rng, 0, width - region.width);
        region.y = uniformInt(rng, 0, height - region.height);
        std::vector<ObjectFootprint> fp = randomFootprints(rng, width, height, region, one);
        uint32_t q = regionExtent(region, axis), start = regionStart(region, axis);
        const uint32_t strip_choices[] = {2, 3, 7, 16, 64, q - 1, q, q + 5, 2048};
        uint32_t strip_count = strip_choices[uniformInt(rng, 0, 8)];
        uint32_t s = std::clamp(strip_count, 2u, q);
        (void)axis_size;
        std::string what = "set " + std::to_string(set);

        std::vector<uint32_t> bounds(s + 1);
        for (uint32_t i = 0; i <= s; ++i) bounds[i] = start + uint32_t(uint64_t(i) * q / s);
        auto strip_of = [&](uint32_t pixel) {
            for (uint32_t i = 0; i < s; ++i)
                if (pixel < bounds[i + 1]) return i;
            return s;  // not reached
        };
        // Brute force: scan each object's pixels on both axes.
        std::vector<uint64_t> start_counts(s, 0), end_counts(s, 0);
        struct Seen {
            uint32_t first, last;
            uint64_t t;
        };
        std::vector<Seen> seen;
        uint64_t total = 0;
        for (const ObjectFootprint& f : fp) {
            bool columns = axis == SplitAxis::Columns;
            uint32_t a_first = 0, a_last = 0, o_first = 0, o_last = 0;
            bool on_axis = columns ? scanCovered(f.x0, f.x1, region.x, region.x + region.width, a_first, a_last)
                                   : scanCovered(f.y0, f.y1, region.y, region.y + region.height, a_first, a_last);
            bool on_other = columns ? scanCovered(f.y0, f.y1, region.y, region.y + region.height, o_first, o_last)
                                    : scanCovered(f.x0, f.x1, region.x, region.x + region.width, o_first, o_last);
            if (!on_axis || !on_other) continue;
            start_counts[strip_of(a_first)] += f.triangles;
            end_counts[strip_of(a_last)] += f.triangles;
            seen.push_back({a_first, a_last, f.triangles});
            total += f.triangles;
        }
        StripCounts c1 = computeStripCounts(fp, region, axis, strip_count, one);
        StripCounts c4 = computeStripCounts(fp, region, axis, strip_count, four);
        ASSERT_EQ(c1.bounds, bounds) << what;
        ASSERT_EQ(c1.start, start_counts) << what;
        ASSERT_EQ(c1.end, end_counts) << what;
        ASSERT_EQ(c4.start, c1.start) << what;
        ASSERT_EQ(c4.end, c1.end) << what;
        for (uint32_t i = 0; i < s; ++i) ASSERT_LT(bounds[i], bounds[i + 1]) << what << ": empty strip";

        // Every candidate line after strip i, counted directly.
        double ratio = double(ncl) / double(ncr);
        std::vector<double> diffs = stripDiffs(c1, ratio);
        uint64_t prefix = 0, suffix = total;
        size_t best = 0;
        double best_diff = std::numeric_limits<double>::infinity();
        for (uint32_t i = 0; i < s; ++i) {
            uint32_t line = bounds[i + 1];
            uint64_t left = 0, right = 0;
            for (const Seen& o : seen) {
                left += o.first < line ? o.t : 0;
                right += o.last >= line ? o.t : 0;
            }
            prefix += c1.start[i];
            suffix -= c1.end[i];
            ASSERT_EQ(left, prefix) << what << " strip " << i;
            ASSERT_EQ(right, suffix) << what << " strip " << i;
            double diff = right == 0 ? std::numeric_limits<double>::infinity() : std::abs(double(left) / double(right) - ratio);
            ASSERT_EQ(diffs[i], diff) << what << " strip " << i;
            if (diff < best_diff) best_diff = diff, best = i;
        }
        uint32_t expected = total == 0 ? start + uint32_t(uint64_t(q) * ncl / (ncl + ncr)) : bounds[best + 1];
        expected = std::clamp(expected, start + ncl, start + q - ncr);
        ASSERT_EQ(stripSplit(fp, region, axis, ncl, ncr, strip_count, one), expected) << what;
        ASSERT_EQ(stripSplit(fp, region, axis, ncl, ncr, strip_count, four), expected) << what;

        // What each side of the chosen line holds, counted by strips; exactly L and R where the
        // line lies on a strip boundary, and never less than the total.
        StripChoice choice = chooseStrip(c1, ncl, ncr);
        ASSERT_EQ(choice.line, expected) << what;
        ASSERT_EQ(choice.total, total) << what;
        uint64_t first = 0, second = 0, left_of = 0, right_of = 0;
        for (const Seen& o : seen) {
            first += bounds[strip_of(o.first)] < expected ? o.t : 0;
            second += bounds[strip_of(o.last) + 1] > expected ? o.t : 0;
            left_of += o.first < expected ? o.t : 0;
            right_of += o.last >= expected ? o.t : 0;
        }
        ASSERT_EQ(choice.first, first) << what;
        ASSERT_EQ(choice.second, second) << what;
        ASSERT_GE(choice.first + choice.second, choice.total) << what;
        if (std::find(bounds.begin(), bounds.end(), expected) != bounds.end()) {
            ASSERT_EQ(choice.first, left_of) << what;
            ASSERT_EQ(choice.second, right_of) << what;
        }
        // Extra triangles on either side move the line to the strip that balances them too.
        uint64_t extra_first = uniformInt(rng, 0, 3) * total / 2, extra_second = uniformInt(rng, 0, 3) * total / 2;
        size_t shifted_best = 0;
        double shifted_diff = std::numeric_limits<double>::infinity();
        for (uint32_t i = 0; i < s; ++i) {
            uint64_t left = 0, right = 0;
            for (const Seen& o : seen) {
                left += o.first < bounds[i + 1] ? o.t : 0;
                right += o.last >= bounds[i + 1] ? o.t : 0;
            }
            double diff = right == 0 ? std::numeric_limits<double>::infinity()
                                     : std::abs(double(left + extra_first) / double(right + extra_second) - ratio);
            if (diff < shifted_diff) shifted_diff = diff, shifted_best = i;
        }
        uint32_t shifted_line = total == 0 ? expected : std::clamp(bounds[shifted_best + 1], start + ncl, start + q - ncr);
        ASSERT_EQ(chooseStrip(c1, ncl, ncr, extra_first, extra_second).line, shifted_line) << what;

        // T' of the next level: exactly the footprints with a pixel in the child region.
        PixelRect child = firstSide(region, axis, expected);
        std::vector<ObjectFootprint> in = footprintsIn(fp, child, one);
        size_t brute = 0;
        for (const ObjectFootprint& f : fp) {
            uint32_t a = 0, b = 0;
            brute += scanCovered(f.x0, f.x1, child.x, child.x + child.width, a, b) &&
                     scanCovered(f.y0, f.y1, child.y, child.y + child.height, a, b);
        }
        ASSERT_EQ(in.size(), brute) << what;
        balanced_sets += total > 0 && expected != start + ncl && expected != start + q - ncr;
        straddling_sets += std::any_of(seen.begin(), seen.end(), [&](const Seen& o) { return o.first < expected && o.last >= expected; });
    }
    // The sets exercised what they should: lines inside the clamp, objects across them.
    EXPECT_GT(balanced_sets, 200);
    EXPECT_GT(straddling_sets, 200);
}

// ---------------------------------------------------------------------------------------
// Balancer

TEST(BalanceMode, ParsesAndNames)
{
    for (BalanceMode mode : kBalanceModes) EXPECT_EQ(parseBalanceMode(balanceModeName(mode)), mode);
    EXPECT_EQ(parseBalanceMode("strips"), BalanceMode::Strips);
    EXPECT_EQ(parseBalanceMode("lookahead"), BalanceMode::Lookahead);
    try {
        parseBalanceMode("Strips");
        ADD_FAILURE() << "no InputError";
    } catch (const InputError& e) {
        EXPECT_STREQ(e.what(), "--balance: expected even, bisect, time, strips or lookahead, got 'Strips'");
    }
    EXPECT_THROW(parseBalanceMode(""), InputError);
}

TEST(Balancer, RejectsBadSettings)
{
    ThreadPool pool(1);
    EXPECT_THROW(balancerFor(WallLayout{2, 2, 0, 10}, {}, pool), InputError);
    EXPECT_THROW(balancerFor(WallLayout{8, 1, 4, 10}, {}, pool), InputError);  // tiles narrower than the rows
    EXPECT_THROW(balancerFor(WallLayout{2, 2, 10, 10}, {BalanceMode::Strips, 1, 0.5}, pool), InputError);
    EXPECT_THROW(balancerFor(WallLayout{2, 2, 10, 10}, {BalanceMode::Time, 16, 0.0}, pool), InputError);
    EXPECT_THROW(balancerFor(WallLayout{2, 2, 10, 10}, {BalanceMode::Time, 16, 1.5}, pool), InputError);
    EXPECT_NO_THROW(balancerFor(WallLayout{2, 2, 10, 10}, {BalanceMode::Time, 2, 1.0}, pool));
}

TEST(Balancer, EvenGivesTheTiles)
{
    ThreadPool pool(1);
    std::mt19937 rng(3);
    for (const WallLayout& wall : allLayouts(37, 23)) {
        auto fp = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), 50, true);
        Balancer balancer = balancerFor(wall, {BalanceMode::Even, 2048, 0.5}, pool);
        std::vector<PixelRect> regions = balancer.allRegions(fp, {});
        for (uint32_t w = 0; w < wall.workers(); ++w) EXPECT_EQ(regions[w], wall.tile(w)) << name(wall) << " worker " << w;
    }
}

// Every mode, every layout up to 16 workers, several scenes and frames: the regions tile the
// screen, and each worker's own walk agrees with the whole tree. Each worker has a balancer
// of its own, as in the wall (time mode keeps state).
TEST(Balancer, RegionsTileTheScreenAndWorkersAgree)
{
    ThreadPool pool(2);
    std::mt19937 rng(11);
    for (BalanceMode mode : kBalanceModes) {
        for (const WallLayout& wall : allLayouts(24, 16)) {
            bool strips = mode == BalanceMode::Strips || mode == BalanceMode::Lookahead;
            BalanceSettings settings{mode, strips ? uint32_t(1u << uniformInt(rng, 1, 11)) : 2048u, 0.5};
            uint32_t k = wall.workers();
            Balancer whole = balancerFor(wall, settings, pool);
            std::vector<Balancer> own;
            for (uint32_t w = 0; w < k; ++w) own.emplace_back(wall.shape(), wall.screenWidth(), wall.screenHeight(), settings, pool);
            std::vector<double> times;
            for (int frame = 0; frame < 4; ++frame) {
                std::string what = std::string(balanceModeName(mode)) + " " + name(wall) + " frame " + std::to_string(frame);
                auto fp = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), uniformInt(rng, 0, 300), frame % 2 == 1);
                std::vector<PixelRect> regions = whole.allRegions(fp, times);
                ASSERT_EQ(regions.size(), k);
                expectTiling(regions, wall, what);
                for (uint32_t w = 0; w < k; ++w) {
                    ASSERT_EQ(own[w].regionOf(w, fp, times), regions[w]) << what << " worker " << w;
                    EXPECT_EQ(own[w].lastStats().triangles, trianglesIn(fp, regions[w])) << what;
                }
                // Next frame's times: what rendering these regions would have cost.
                times.clear();
                for (const PixelRect& r : regions) times.push_back(double(trianglesIn(fp, r)) * 0.01 + double(r.area()) * 1e-4);
            }
        }
    }
}

// Enough objects for the pool to split every loop: the same regions with 1 and 4 threads.
TEST(Balancer, SameRegionsWithOneAndFourThreads)
{
    ThreadPool one(1), four(4);
    std::mt19937 rng(13);
    WallLayout wall{2, 3, 640, 360};
    auto fp = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), 40000, false);
    auto corner = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), 20000, true);
    fp.insert(fp.end(), corner.begin(), corner.end());
    std::vector<double> times{5, 1, 2, 2, 1, 9};
    for (BalanceMode mode : kBalanceModes) {
        Balancer a = balancerFor(wall, {mode, 2048, 0.5}, one), b = balancerFor(wall, {mode, 2048, 0.5}, four),
                 c = balancerFor(wall, {mode, 2048, 0.5}, four);
        for (int frame = 0; frame < 2; ++frame) {
            auto ra = a.allRegions(fp, times);
            auto rb = b.allRegions(fp, times);
            EXPECT_EQ(ra, rb) << balanceModeName(mode);
            EXPECT_EQ(a.lastStats().triangles, b.lastStats().triangles);
            EXPECT_EQ(c.regionOf(4, fp, times), ra[4]) << balanceModeName(mode);
            EXPECT_EQ(c.lastStats().triangles, trianglesIn(fp, ra[4]));
        }
    }
}

TEST(Balancer, StripsAndBisectBalanceALopsidedScene)
{
    ThreadPool pool(2);
    std::mt19937 rng(12);
    for (WallLayout wall : {WallLayout{1, 2, 960, 540}, WallLayout{2, 2, 960, 540}, WallLayout{2, 3, 960, 540},
                            WallLayout{2, 4, 960, 540}, WallLayout{4, 4, 960, 540}, WallLayout{1, 5, 960, 540}}) {
        auto fp = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), 3000, true);
        std::vector<double> result;
        for (BalanceMode mode : {BalanceMode::Even, BalanceMode::Strips, BalanceMode::Bisect, BalanceMode::Lookahead}) {
            Balancer balancer = balancerFor(wall, {mode, 2048, 0.5}, pool);
            auto regions = balancer.allRegions(fp, {});
            result.push_back(imbalance(fp, regions));
            EXPECT_EQ(balancer.lastStats().triangles,
                      [&] {
                          uint64_t most = 0;
                          for (const PixelRect& r : regions) most = std::max(most, trianglesIn(fp, r));
                          return most;
                      }())
                << name(wall);
        }
        double even = result[0], strips = result[1], bisect = result[2], lookahead = result[3];
        // All objects in one tile's corner: even partitioning gives them all to worker 0.
        EXPECT_GT(even, 0.9 * double(wall.workers())) << name(wall);
        EXPECT_LT(strips, 1.2) << name(wall);
        EXPECT_LT(bisect, 1.2) << name(wall);
        EXPECT_LT(lookahead, 1.2) << name(wall);
    }
}

// A tree whose root has two leaves has no level below to look at: lookahead is plain S/E.
TEST(Balancer, LookaheadIsStripsWhereNothingLiesBelow)
{
    ThreadPool pool(2);
    std::mt19937 rng(14);
    for (WallLayout wall : {WallLayout{1, 2, 300, 200}, WallLayout{2, 1, 300, 200}, WallLayout{1, 1, 300, 200}}) {
        for (int scene = 0; scene < 20; ++scene) {
            auto fp = sceneFootprints(rng, wall.screenWidth(), wall.screenHeight(), uniformInt(rng, 0, 2000), scene % 2 == 1);
            Balancer strips = balancerFor(wall, {BalanceMode::Strips, 2048, 0.5}, pool);
            Balancer lookahead = balancerFor(wall, {BalanceMode::Lookahead, 2048, 0.5}, pool);
            EXPECT_EQ(strips.allRegions(fp, {}), lookahead.allRegions(fp, {})) << name(wall) << " scene " << scene;
        }
    }
}

// A 2x2 wall over a uniform field of one-triangle objects, with a row of heavy objects across
// the middle of the right half. Plain S/E balances the two halves as if each object were drawn
// once, but the right half's row line cuts through the row and both of its workers draw it.
// Lookahead gives the right half less screen for that.
TEST(Balancer, LookaheadCountsWhatTheRowsBelowDrawTwice)
{
    ThreadPool pool(2);
    WallLayout wall{2, 2, 200, 100};  // a 400x200 screen
    std::vector<ObjectFootprint> fp;
    uint32_t id = 0;
    for (uint32_t y = 0; y < 200; y += 2)
        for (uint32_t x = 0; x < 400; x += 2) fp.push_back({float(x), float(y), float(x) + 1.0f, float(y) + 1.0f, 4, id++});
    for (uint32_t x = 300; x < 400; x += 10) fp.push_back({float(x), 80.0f, float(x) + 9.0f, 120.0f, 2000, id++});
    Balancer strips = balancerFor(wall, {BalanceMode::Strips, 2048, 0.5}, pool);
    Balancer lookahead = balancerFor(wall, {BalanceMode::Lookahead, 2048, 0.5}, pool);
    auto plain = strips.allRegions(fp, {});
    auto ahead = lookahead.allRegions(fp, {});
    expectTiling(ahead, wall, "lookahead");
    EXPECT_GT(ahead[2].x, plain[2].x);  // the column line moved right: the right half is narrower
    EXPECT_GT(imbalance(fp, plain), 1.08);
    EXPECT_LT(imbalance(fp, ahead), 1.02);
    EXPECT_LT(imbalance(fp, ahead), imbalance(fp, plain));
}

// Time mode, one vertical line: the left 480 columns cost 4 per column, the rest 1. Balance
// is at x = 420 (4 * 420 = 1680 = half of 3360).
TEST(Balancer, TimeModeMovesTowardTheSlowerSideAndConverges)
{
    ThreadPool pool(1);
    WallLayout wall{1, 2, 960, 540};
    auto cost = [](uint32_t x0, uint32_t x1) {
        double sum = 0;
        for (uint32_t x = x0; x < x1; ++x) sum += x < 480 ? 4.0 : 1.0;
        return sum;
    };
    Balancer balancer = balancerFor(wall, {BalanceMode::Time, 2048, 0.5}, pool);
    std::vector<double> times;
    std::vector<uint32_t> lines;
    for (int frame = 0; frame < 40; ++frame) {
        auto regions = balancer.allRegions({}, times);
        lines.push_back(regions[0].width);
        times = {cost(0, regions[0].width), cost(regions[0].width, 1920)};
    }
    EXPECT_EQ(lines[0], 960u);  // first frame: even
    // Toward the slower left side, half way (damping 0.5) to the uniform-density target:
    // 2400 ms left of 960, 960 right; half of 3360 is reached at 960 * 1680 / 2400 = 672.
    EXPECT_EQ(lines[1], 816u);
    for (size_t i = 1; i < lines.size(); ++i) EXPECT_LE(lines[i], lines[i - 1]) << "frame " << i;
    EXPECT_NEAR(double(lines.back()), 420.0, 2.0);
    EXPECT_EQ(lines[lines.size() - 1], lines[lines.size() - 5]);  // settled

    // Constant fake times, left three times slower: the line keeps moving left and settles.
    Balancer constant = balancerFor(wall, {BalanceMode::Time, 2048, 0.5}, pool);
    std::vector<double> fixed{3.0, 1.0};
    uint32_t previous = constant.regionOf(0, {}, fixed).width;
    EXPECT_EQ(previous, 960u);
    uint32_t line = previous;
    for (int frame = 0; frame < 60; ++frame) {
        line = constant.regionOf(0, {}, fixed).width;
        EXPECT_LE(line, previous);
        if (frame == 0) {
            EXPECT_LT(line, previous);
        }
        previous = line;
    }
    EXPECT_EQ(constant.regionOf(0, {}, fixed).width, line);

    // The mirror: the right side slower. Target 960 + 960 * (2 - 1) / 3 = 1280, half way 1120.
    Balancer right = balancerFor(wall, {BalanceMode::Time, 2048, 0.5}, pool);
    std::vector<double> right_slow{1.0, 3.0};
    EXPECT_EQ(right.regionOf(1, {}, right_slow), wall.tile(1));
    EXPECT_EQ(right.regionOf(1, {}, right_slow).x, 1120u);

    // No times (or all zero): even.
    Balancer zero = balancerFor(wall, {BalanceMode::Time, 2048, 0.5}, pool);
    std::vector<double> zeros{0.0, 0.0};
    for (int frame = 0; frame < 3; ++frame) EXPECT_EQ(zero.regionOf(1, {}, zeros), wall.tile(1));
}

// Time mode on a 2 x 2 wall: the row lines below a moving column line keep their place as a
// fraction of their region, and the bottom-right worker being slow moves both its lines.
TEST(Balancer, TimeModeOnTwoByTwo)
{
    ThreadPool pool(1);
    WallLayout wall{2, 2, 100, 100};
    Balancer balancer = balancerFor(wall, {BalanceMode::Time, 2048, 1.0}, pool);
    std::vector<double> times{1, 1, 1, 5};  // worker 3: column 1, row 1
    auto first = balancer.allRegions({}, times);
    for (uint32_t w = 0; w < 4; ++w) EXPECT_EQ(first[w], wall.tile(w));
    auto second = balancer.allRegions({}, times);
    expectTiling(second, wall, "2x2 time");
    EXPECT_GT(second[3].x, 100u);   // the column line moved right
    EXPECT_GT(second[3].y, 100u);   // and worker 3's row line down
    EXPECT_EQ(second[0].height, 100u);  // the left column's times are equal: its row line stays
}

// Two one-pixel objects, 10 triangles at x = 10 and 12 at x = 150: every line between them
// has left : right = 10 : 12, and lines past 150 have nothing on the right. Bisect finds
// the crossing at 151 and takes the closer of 150 and 151; strips take the first strip of
// the equally good ones.
TEST(Balancer, BisectAndStripsOnTwoObjects)
{
    ThreadPool pool(1);
    WallLayout wall{1, 2, 100, 10};
    std::vector<ObjectFootprint> fp{{10.2f, 2, 10.8f, 3, 10, 0}, {150.2f, 2, 150.8f, 3, 12, 1}};
    Balancer bisect = balancerFor(wall, {BalanceMode::Bisect, 2048, 0.5}, pool);
    EXPECT_EQ(bisect.regionOf(0, fp, {}).width, 150u);
    Balancer strips = balancerFor(wall, {BalanceMode::Strips, 2048, 0.5}, pool);
    EXPECT_EQ(strips.regionOf(0, fp, {}).width, 11u);
    // A heavy object straddling every line counts on both sides and changes nothing.
    fp.push_back({0.0f, 0.0f, 200.0f, 10.0f, 1000, 2});
    EXPECT_EQ(bisect.regionOf(1, fp, {}).x, 150u);
    // Uniform load: the middle.
    std::vector<ObjectFootprint> uniform_load;
    for (uint32_t x = 0; x < 200; ++x) uniform_load.push_back({float(x), 0.0f, float(x) + 1.0f, 1.0f, 1, x});
    EXPECT_EQ(bisect.regionOf(0, uniform_load, {}).width, 100u);
    EXPECT_EQ(strips.regionOf(0, uniform_load, {}).width, 100u);
}

TEST(Balancer, StatsReportTheRegionsTriangles)
{
    ThreadPool pool(1);
    WallLayout wall{1, 2, 100, 100};
    std::vector<ObjectFootprint> fp{{10, 10, 20, 20, 5, 0}, {150, 10, 160, 20, 7, 1}, {90, 10, 120, 20, 11, 2}};
    Balancer balancer = balancerFor(wall, {BalanceMode::Even, 2048, 0.5}, pool);
    EXPECT_EQ(balancer.regionOf(0, fp, {}), wall.tile(0));
    EXPECT_EQ(balancer.lastStats().triangles, 16u);
    balancer.regionOf(1, fp, {});
    EXPECT_EQ(balancer.lastStats().triangles, 18u);
}

}  // namespace
}  // namespace tessera
