// LOD preprocessing: the prefix invariant at every vNum, manifoldness, error growth, the scene
// pass and its validation.
#include <algorithm>
#include <limits>
#include <bit>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <unordered_map>

#include <gtest/gtest.h>

#include "source/scene_source.h"
#include "lod/cluster_mesh.h"
#include "lod/hausdorff.h"
#include "lod/proxy_mesh.h"
#include "lod/lod_prefix.h"
#include "lod/prepare_lod.h"
#include "lod/simplify_mesh.h"
#include "lod_meshes.h"
#include "plant/part_meshes.h"
#include "util/error.h"

namespace tessera {
namespace {

using test::TestMesh;

const char* kEngine = "/usr/share/assimp/models/glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb";

struct Lod {
    TestMesh mesh;  // reordered
    std::vector<uint32_t> collapse;
    std::vector<LodStep> steps;
    uint32_t min = 0;

    TriangleMesh full() const { return {mesh.vertices, mesh.indices}; }
};

Lod simplify(TestMesh mesh)
{
    Lod lod{std::move(mesh), {}, {}, 0};
    lod.collapse.resize(lod.mesh.vertices.size());
    lod.steps.resize(lod.mesh.vertices.size());
    lod.min = simplifyMesh(lod.mesh.vertices, lod.mesh.indices, lod.collapse, lod.steps);
    return lod;
}

// The LOD with vnum vertices, straight from the definition (lod/lod_prefix.h).
std::vector<uint32_t> lodAt(std::span<const uint32_t> indices, std::span<const uint32_t> collapse,
                            std::span<const LodStep> steps, uint32_t vnum)
{
    std::vector<uint32_t> out(size_t(steps[vnum - 1].triangles) * 3);
    for (size_t i = 0; i < out.size(); ++i) out[i] = collapsedIndex(collapse, indices[i], vnum);
    return out;
}

// Walks vNum from vertex_count down to min, applying one collapse per step: at every vNum the
// drawn triangles have no index >= vNum and none with two equal indices, the ones dropped at
// this step are exactly those the collapse made degenerate, and the steps match the arrays.
void expectValidPrefixes(std::span<const uint32_t> indices, std::span<const uint32_t> collapse,
                         std::span<const LodStep> steps, uint32_t min, const std::string& what)
{
    uint32_t n = uint32_t(collapse.size()), triangles = uint32_t(indices.size() / 3);
    ASSERT_EQ(steps.size(), n) << what;
    if (n == 0) {
        EXPECT_EQ(min, 0u) << what;
        return;
    }
    ASSERT_GE(min, 1u) << what;
    ASSERT_LE(min, n) << what;
    ASSERT_LE(steps[n - 1].triangles, triangles) << what;
    for (uint32_t v = 0; v < min; ++v) ASSERT_EQ(collapse[v], v) << what;

    std::vector<uint32_t> current(indices.begin(), indices.begin() + size_t(steps[n - 1].triangles) * 3);
    std::vector<std::vector<uint32_t>> corners_at(n);
    uint32_t referenced = 0;
    for (uint32_t c = 0; c < current.size(); ++c) {
        ASSERT_LT(current[c], n) << what;
        corners_at[current[c]].push_back(c);
        referenced = std::max(referenced, current[c] + 1);
    }
    auto degenerate = [&](uint32_t t) {
        return current[3 * t] == current[3 * t + 1] || current[3 * t + 1] == current[3 * t + 2] ||
               current[3 * t] == current[3 * t + 2];
    };
    for (uint32_t t = 0; t < current.size() / 3; ++t) ASSERT_FALSE(degenerate(t)) << what << " triangle " << t;
    ASSERT_EQ(steps[n - 1].referenced, referenced) << what;

    for (uint32_t vnum = n - 1; vnum >= min; --vnum) {
        uint32_t gone = vnum, into = collapse[gone];  // the vertex that leaves at this step
        ASSERT_LT(into, gone) << what;
        uint32_t alive = steps[vnum - 1].triangles, before = steps[vnum].triangles;
        ASSERT_LE(alive, before) << what << " vNum " << vnum;
        ASSERT_LE(steps[vnum - 1].referenced, steps[vnum].referenced) << what << " vNum " << vnum;
        for (uint32_t c : corners_at[gone]) {
            current[c] = into;
            corners_at[into].push_back(c);
        }
        for (uint32_t c : corners_at[gone])
            if (c / 3 < alive) {
                ASSERT_FALSE(degenerate(c / 3)) << what << " vNum " << vnum << " triangle " << c / 3;
            }
        corners_at[gone].clear();
        corners_at[gone].shrink_to_fit();
        for (uint32_t t = alive; t < before; ++t)
            ASSERT_TRUE(degenerate(t)) << what << " vNum " << vnum << ": triangle " << t << " dropped while drawable";
        if (vnum == 1) break;
    }
    // The steps' referenced counts, from the stored indices.
    referenced = 0;
    uint32_t t = 0;
    for (uint32_t vnum = min; vnum <= n; ++vnum) {
        for (; t < steps[vnum - 1].triangles; ++t)
            for (int k = 0; k < 3; ++k) referenced = std::max(referenced, indices[3 * t + k] + 1);
        ASSERT_EQ(steps[vnum - 1].referenced, referenced) << what << " vNum " << vnum;
    }
}

void expectValidPrefixes(const Lod& lod, const std::string& what)
{
    expectValidPrefixes(lod.mesh.indices, lod.collapse, lod.steps, lod.min, what);
}

// The position each vertex stands for: vertices at one position are one point of the surface.
std::vector<uint32_t> pointIds(std::span<const Vertex> vertices)
{
    std::map<std::array<float, 3>, uint32_t> ids;
    std::vector<uint32_t> out;
    for (const Vertex& v : vertices) {
        auto [it, fresh] = ids.try_emplace({v.position.x, v.position.y, v.position.z}, uint32_t(ids.size()));
        out.push_back(it->second);
    }
    return out;
}

// Every edge of the surface (by positions) in at most two triangles, in opposite directions.
void expectManifold(std::span<const uint32_t> lod, std::span<const uint32_t> point, const std::string& what)
{
    std::unordered_map<uint64_t, uint32_t> directed;
    for (size_t t = 0; t < lod.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            uint32_t a = point[lod[t + k]], b = point[lod[t + (k + 1) % 3]];
            ASSERT_NE(a, b) << what << ": triangle " << t / 3 << " degenerate in positions";
            ASSERT_EQ(directed[uint64_t(a) << 32 | b]++, 0u) << what << ": edge " << a << "-" << b << " twice";
        }
}

// Whether vNum falls between the two vertices of a seam point, which collapse one after the
// other: there one side of the seam has moved and the other not (simplify_mesh.h).
bool midSeam(const Lod& lod, std::span<const uint32_t> point, uint32_t vnum)
{
    return vnum < lod.mesh.vertices.size() && vnum > lod.min && point[vnum] == point[vnum - 1];
}

std::vector<uint32_t> sampledVnums(const Lod& lod, uint32_t count)
{
    std::vector<uint32_t> out;
    uint32_t n = uint32_t(lod.mesh.vertices.size());
    for (uint32_t i = 0; i <= count; ++i) out.push_back(n - uint32_t(uint64_t(n - lod.min) * i / count));
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

TestMesh meshOf(const Scene& scene, uint32_t m)
{
    const Mesh& mesh = scene.meshes[m];
    TestMesh out;
    out.vertices.assign(scene.vertices.begin() + std::ptrdiff_t(mesh.first_vertex),
                        scene.vertices.begin() + std::ptrdiff_t(mesh.first_vertex + mesh.vertex_count));
    out.indices.assign(scene.indices.begin() + std::ptrdiff_t(mesh.first_index),
                       scene.indices.begin() + std::ptrdiff_t(mesh.first_index + mesh.index_count));
    return out;
}

std::vector<TestMesh> randomMeshes(uint64_t seed)
{
    std::vector<TestMesh> out;
    uint32_t w = 2 + uint32_t(seed * 7 % 17), h = 1 + uint32_t(seed * 5 % 13);
    out.push_back(test::randomGrid(w, h, seed));
    out.push_back(test::randomTorus(3 + w, 3 + h, seed));
    out.push_back(test::seamedCube(1 + uint32_t(seed % 6), seed));
    out.push_back(test::holedGrid(w + 3, h + 3, 0.3f, seed));
    return out;
}

TEST(SimplifyMesh, EveryPrefixOfRandomMeshesIsValid)
{
    for (uint64_t seed = 1; seed <= 60; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        for (size_t i = 0; i < meshes.size(); ++i) {
            TestMesh noisy = meshes[i];
            test::addNoise(noisy, seed);
            expectValidPrefixes(simplify(meshes[i]), fmt::format("seed {} mesh {}", seed, i));
            expectValidPrefixes(simplify(noisy), fmt::format("seed {} noisy mesh {}", seed, i));
        }
        expectValidPrefixes(simplify(test::randomSoup(12 + uint32_t(seed % 20), 40, seed)),
                            fmt::format("seed {} soup", seed));
        if (HasFatalFailure()) return;
    }
}

TEST(SimplifyMesh, KeepsVerticesAndTrianglesAsPermutations)
{
    TestMesh mesh = test::seamedCube(4, 3);
    test::addNoise(mesh, 3);
    Lod lod = simplify(mesh);
    auto key = [](const Vertex& v) {
        return std::array<float, 6>{v.position.x, v.position.y, v.position.z, v.normal.x, v.normal.y, v.normal.z};
    };
    std::multiset<std::array<float, 6>> before, after;
    for (const Vertex& v : mesh.vertices) before.insert(key(v));
    for (const Vertex& v : lod.mesh.vertices) after.insert(key(v));
    EXPECT_EQ(before, after);
    auto triangles = [&](const TestMesh& m) {
        std::multiset<std::array<float, 9>> out;
        for (size_t t = 0; t < m.indices.size(); t += 3) {
            std::array<float, 9> tri;
            for (int k = 0; k < 3; ++k)
                for (int a = 0; a < 3; ++a) tri[3 * k + a] = m.vertices[m.indices[t + k]].position[a];
            out.insert(tri);
        }
        return out;
    };
    EXPECT_EQ(triangles(mesh), triangles(lod.mesh));
}

TEST(SimplifyMesh, UnreferencedCollapseFirstAndDegenerateTrianglesComeLast)
{
    TestMesh mesh = test::randomGrid(6, 5, 9);
    mesh.vertices.push_back({{50, 50, 50}, {0, 1, 0}});   // unreferenced
    mesh.indices.insert(mesh.indices.begin(), {3, 3, 4});  // degenerate, first on input
    Lod lod = simplify(mesh);
    uint32_t n = uint32_t(lod.mesh.vertices.size()), triangles = uint32_t(lod.mesh.indices.size() / 3);
    EXPECT_EQ(lod.mesh.vertices[n - 1].position, glm::vec3(50, 50, 50));
    EXPECT_EQ(lod.steps[n - 1].triangles, triangles - 1);
    EXPECT_EQ(lod.steps[n - 2].triangles, triangles - 1);  // removing it changed nothing
    const uint32_t* last = &lod.mesh.indices[3 * (triangles - 1)];
    EXPECT_TRUE(last[0] == last[1] || last[1] == last[2] || last[0] == last[2]);
}

TEST(SimplifyMesh, ClosedMeshesReachATetrahedronAndGridsAFewTriangles)
{
    Lod torus = simplify(test::randomTorus(12, 8, 4));
    EXPECT_LE(torus.steps[torus.min - 1].triangles, 40u);  // genus one: no tetrahedron
    Lod cube = simplify(test::seamedCube(3, 4));
    // Its corners (three normals) collapse too: at most a box's 12 triangles are left (of 108).
    EXPECT_LE(cube.steps[cube.min - 1].triangles, 12u);
    Lod grid = simplify(test::randomGrid(10, 10, 4));
    EXPECT_LE(grid.steps[grid.min - 1].triangles, 8u);
}

TestMesh testMeshOf(PartMesh part)
{
    return TestMesh{std::move(part.vertices), std::move(part.indices)};
}

// The plant's flat-shaded parts: every point of a box is a corner (three normals), every point
// of a bar open at its ends one on a boundary (two normals), and a beam's ends are corners.
std::vector<TestMesh> flatShadedParts()
{
    return {testMeshOf(makeGrating(1.0f, 3.0f)), testMeshOf(makeIBeam(0.3f, 0.15f, 6.0f)),
            testMeshOf(makeBox({0.0f, 0.0f, 0.0f}, {40.0f, 0.3f, 40.0f}))};
}

// A gently curved grid shaded flat, every quad with its own four vertices and its own normal,
// as exported CAD surfaces often are: each inner point is a corner of four normals a few
// degrees apart.
TestMesh facetedGrid(uint32_t w, uint32_t h, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> lift(-0.02f, 0.02f);
    std::vector<float> height(size_t(w + 1) * (h + 1));
    for (float& y : height) y = lift(rng);
    TestMesh mesh;
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            uint32_t base = uint32_t(mesh.vertices.size());
            glm::vec3 corner[4];
            for (uint32_t k = 0; k < 4; ++k) {
                uint32_t cx = x + (k == 1 || k == 2), cy = y + (k >= 2);
                corner[k] = {float(cx), height[cy * (w + 1) + cx], float(cy)};
            }
            glm::vec3 normal = glm::normalize(glm::cross(corner[3] - corner[0], corner[1] - corner[0]));
            for (const glm::vec3& c : corner) mesh.vertices.push_back({c, normal});
            mesh.indices.insert(mesh.indices.end(), {base, base + 3, base + 2, base, base + 2, base + 1});
        }
    return mesh;
}

// Whether every drawn triangle of the LOD at vnum has three normals that shade alike: within
// 30 degrees, or opposite (a fold, which the step's fold must then record).
bool normalsAlike(const Lod& lod, uint32_t vnum)
{
    std::vector<uint32_t> drawn = lodAt(lod.mesh.indices, lod.collapse, lod.steps, vnum);
    for (size_t t = 0; t < drawn.size(); t += 3)
        for (int k = 0; k < 3; ++k) {
            float d = glm::dot(lod.mesh.vertices[drawn[t + k]].normal, lod.mesh.vertices[drawn[t + (k + 1) % 3]].normal);
            if (d < 0.86f && !(d <= -0.9998f && lod.steps[vnum - 1].fold > 0.0f)) return false;
        }
    return true;
}

TEST(SimplifyMesh, CornersMoveOnlyOntoLikeNormals)
{
    // A pad's top corner that slid down onto its side's normal would shade the whole top as a
    // wall: no LOD of a flat-shaded part mixes its faces' normals but by a recorded fold.
    std::vector<TestMesh> parts = flatShadedParts();
    for (size_t i = 0; i < parts.size(); ++i) {
        Lod lod = simplify(parts[i]);
        expectValidPrefixes(lod, fmt::format("part {}", i));
        for (uint32_t vnum = lod.min; vnum <= lod.mesh.vertices.size(); ++vnum)
            ASSERT_TRUE(normalsAlike(lod, vnum)) << "part " << i << " vNum " << vnum;
    }
    // Corners of four normals a few degrees apart move like the points of a smooth grid.
    for (uint64_t seed = 1; seed <= 4; ++seed) {
        Lod faceted = simplify(facetedGrid(12, 9, seed));
        expectValidPrefixes(faceted, fmt::format("faceted grid {}", seed));
        uint32_t full = uint32_t(faceted.mesh.indices.size() / 3), coarsest = faceted.steps[faceted.min - 1].triangles;
        EXPECT_LE(coarsest, full / 8) << "seed " << seed << ": " << coarsest << " of " << full;
    }
}

// A grating's bars fold flat, back face onto front, 5 mm: each step records the widest fold
// so far, none at full detail, never less at a coarser step; a pad 0.3 m thick folds, if at
// all, by at least its thickness.
TEST(SimplifyMesh, ThinBarsFoldAndEachStepRecordsTheWidestFold)
{
    Lod grating = simplify(testMeshOf(makeGrating(1.0f, 3.0f)));
    expectValidPrefixes(grating, "grating");
    const uint32_t n = uint32_t(grating.mesh.vertices.size());
    EXPECT_EQ(grating.steps[n - 1].fold, 0.0f);
    for (uint32_t vnum = grating.min; vnum < n; ++vnum) ASSERT_GE(grating.steps[vnum - 1].fold, grating.steps[vnum].fold) << vnum;
    const uint32_t full = uint32_t(grating.mesh.indices.size() / 3);
    // The coarsest LOD whose folds are the bars' 5 mm draws at most a third of the grating.
    uint32_t vnum = vertexCountWithin(grating.steps.data(), grating.min, n, 1e30, 0.0051);
    EXPECT_NEAR(grating.steps[vnum - 1].fold, 0.005f, 1e-4f);
    EXPECT_LE(grating.steps[vnum - 1].triangles, full / 3) << grating.steps[vnum - 1].triangles << " of " << full;

    Lod pad = simplify(testMeshOf(makeBox({0.0f, 0.0f, 0.0f}, {40.0f, 0.3f, 40.0f})));
    for (uint32_t v = pad.min; v <= pad.mesh.vertices.size(); ++v) {
        float fold = pad.steps[v - 1].fold;
        ASSERT_TRUE(fold == 0.0f || fold >= 0.3f - 1e-4f) << v << ": " << fold;
    }
}

TEST(SimplifyMesh, ManifoldInputStaysManifoldAtEverySampledLod)
{
    for (uint64_t seed = 1; seed <= 12; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        meshes.pop_back();  // the holed grid has bowties on input
        for (size_t i = 0; i < meshes.size(); ++i) {
            Lod lod = simplify(meshes[i]);
            std::vector<uint32_t> point = pointIds(lod.mesh.vertices);
            for (uint32_t vnum : sampledVnums(lod, 25))
                if (!midSeam(lod, point, vnum))
                    expectManifold(lodAt(lod.mesh.indices, lod.collapse, lod.steps, vnum), point,
                               fmt::format("seed {} mesh {} vNum {}", seed, i, vnum));
            if (HasFatalFailure()) return;
        }
    }
}

TEST(SimplifyMesh, ErrorGrowsAsVerticesFall)
{
    for (uint64_t seed = 1; seed <= 4; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        meshes.push_back(test::randomTorus(40, 24, seed));
        for (size_t i = 0; i < meshes.size(); ++i) {
            Lod lod = simplify(meshes[i]);
            Aabb box;
            for (const Vertex& v : lod.mesh.vertices) box.extend(v.position);
            double previous = 0, tolerance = 0.02 * box.diagonal();
            for (uint32_t vnum : sampledVnums(lod, 8)) {
                std::vector<uint32_t> indices = lodAt(lod.mesh.indices, lod.collapse, lod.steps, vnum);
                double error = hausdorffDistance(lod.full(), {lod.mesh.vertices, indices}, 20000);
                EXPECT_GE(error, previous - tolerance) << "seed " << seed << " mesh " << i << " vNum " << vnum;
                previous = std::max(previous, error);
            }
            EXPECT_LT(hausdorffDistance(lod.full(), lod.full(), 20000), 1e-5 * box.diagonal());
        }
    }
}

// The recorded error is itself measured at sample points (lod/lod_error.h): the Hausdorff
// distance sampled at far more points stays within half as much again (1.2 at worst here,
// about 1.0 at the median).
TEST(SimplifyMesh, RecordedErrorBoundsTheDistanceToFullDetail)
{
    uint64_t checked = 0;
    for (uint64_t seed = 1; seed <= 6; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        meshes.push_back(test::randomTorus(40, 24, seed));
        meshes.push_back(test::randomSoup(30, 60, seed));
        if (seed == 1)
            for (TestMesh& part : flatShadedParts()) meshes.push_back(std::move(part));
        for (size_t i = 0; i < meshes.size(); ++i) {
            Lod lod = simplify(meshes[i]);
            uint32_t n = uint32_t(lod.mesh.vertices.size());
            ASSERT_EQ(lod.steps[n - 1].error, 0.0f);
            for (uint32_t v = 1; v < n; ++v) ASSERT_GE(lod.steps[v - 1].error, lod.steps[v].error) << v;
            std::vector<uint32_t> drawn = lodAt(lod.mesh.indices, lod.collapse, lod.steps, n);
            Aabb box;
            for (const Vertex& v : lod.mesh.vertices) box.extend(v.position);
            const double rounding = 1e-5 * box.diagonal();  // float sampling points
            for (uint32_t vnum : sampledVnums(lod, 10)) {
                std::vector<uint32_t> indices = lodAt(lod.mesh.indices, lod.collapse, lod.steps, vnum);
                if (indices.empty()) continue;
                double distance = hausdorffDistance({lod.mesh.vertices, drawn}, {lod.mesh.vertices, indices}, 5000);
                ASSERT_LE(distance, 1.5 * double(lod.steps[vnum - 1].error) + rounding)
                    << "seed " << seed << " mesh " << i << " vNum " << vnum;
                ++checked;
            }
        }
    }
    EXPECT_GT(checked, 200u);
}

TEST(SimplifyMesh, DeterministicAndIndependentOfInputCopies)
{
    TestMesh mesh = test::randomTorus(20, 10, 5);
    test::addNoise(mesh, 5);
    Lod a = simplify(mesh), b = simplify(mesh);
    EXPECT_EQ(a.mesh.indices, b.mesh.indices);
    EXPECT_EQ(a.collapse, b.collapse);
    EXPECT_EQ(0, std::memcmp(a.steps.data(), b.steps.data(), a.steps.size() * sizeof(LodStep)));
}

TEST(Hausdorff, MeasuresAKnownOffset)
{
    TestMesh flat = test::randomGrid(4, 4, 1), lifted;
    for (Vertex& v : flat.vertices) v.position.y = 0;
    lifted = flat;
    for (Vertex& v : lifted.vertices) v.position.y = 0.25f;
    EXPECT_NEAR(hausdorffDistance({flat.vertices, flat.indices}, {lifted.vertices, lifted.indices}), 0.25, 1e-6);
    // Half the grid: the far corner of the missing half is 4 * sqrt(2) / 2 from the diagonal.
    TestMesh half = flat;
    half.indices.resize(half.indices.size() / 2);
    double one = oneSidedHausdorff({half.vertices, half.indices}, {flat.vertices, flat.indices});
    EXPECT_LT(one, 1e-5);
    EXPECT_GT(oneSidedHausdorff({flat.vertices, flat.indices}, {half.vertices, half.indices}), 1.0);
}

void expectSceneLodValid(const Scene& scene, bool manifold_sample)
{
    SceneView view = scene.view();
    for (uint32_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        expectValidPrefixes(view.indices.subspan(mesh.first_index, mesh.index_count),
                            view.collapse_to.subspan(mesh.first_vertex, mesh.vertex_count),
                            view.lod_steps.subspan(mesh.first_vertex, mesh.vertex_count), mesh.min_vertex_count,
                            fmt::format("{} mesh {}", scene.name, m));
        if (::testing::Test::HasFatalFailure()) return;
        (void)manifold_sample;
    }
}

TEST(PrepareLod, EveryPrefixOfThePlantsMeshesIsValid)
{
    Scene scene = loadScene("plant");
    prepareLod(scene, 0);
    validateLod(scene.view(), scene.name);
    expectSceneLodValid(scene, false);
}

TEST(PrepareLod, EveryPrefixOfTheEngineIsValidAndErrorGrows)
{
    ASSERT_TRUE(std::filesystem::exists(kEngine)) << kEngine << " missing (assimp-testmodels; launch/setup installs it)";
    Scene scene = loadScene(kEngine);
    prepareLod(scene, 0);
    validateLod(scene.view(), scene.name);
    expectSceneLodValid(scene, false);
    uint32_t largest = 0;
    for (uint32_t m = 0; m < scene.meshes.size(); ++m)
        if (scene.meshes[m].index_count > scene.meshes[largest].index_count) largest = m;
    const Mesh& mesh = scene.meshes[largest];
    SceneView view = scene.view();
    TriangleMesh full{view.vertices.subspan(mesh.first_vertex, mesh.vertex_count),
                      view.indices.subspan(mesh.first_index, mesh.index_count)};
    double previous = 0, tolerance = 0.02 * mesh.bounds.diagonal();
    for (uint32_t i = 0; i <= 6; ++i) {
        uint32_t vnum = mesh.vertex_count - uint32_t(uint64_t(mesh.vertex_count - mesh.min_vertex_count) * i / 6);
        std::vector<uint32_t> indices = lodIndices(view, mesh, vnum);
        double error = hausdorffDistance(full, {full.vertices, indices}, 50000);
        EXPECT_GE(error, previous - tolerance) << "vNum " << vnum;
        previous = std::max(previous, error);
    }
}

TEST(PrepareLod, MatchesPerMeshSimplificationWhateverTheThreads)
{
    Scene original = loadScene("plant:500K");
    Scene one = original, two = original, three = original;
    prepareLod(one, 1);
    prepareLod(two, 2);
    prepareLod(three, 3);
    for (const Scene* s : {&two, &three}) {
        ASSERT_EQ(0, std::memcmp(one.vertices.data(), s->vertices.data(), one.vertices.size() * sizeof(Vertex)));
        ASSERT_EQ(one.indices, s->indices);
        ASSERT_EQ(one.collapse_to, s->collapse_to);
        ASSERT_EQ(0, std::memcmp(one.lod_steps.data(), s->lod_steps.data(), one.lod_steps.size() * sizeof(LodStep)));
        for (size_t m = 0; m < one.meshes.size(); ++m)
            ASSERT_EQ(one.meshes[m].min_vertex_count, s->meshes[m].min_vertex_count);
    }
    for (uint32_t m = 0; m < original.meshes.size(); m += 7) {
        Lod lod = simplify(meshOf(original, m));
        TestMesh prepared = meshOf(one, m);
        ASSERT_EQ(lod.min, one.meshes[m].min_vertex_count) << "mesh " << m;
        ASSERT_EQ(lod.mesh.indices, prepared.indices) << "mesh " << m;
        ASSERT_EQ(0, std::memcmp(lod.mesh.vertices.data(), prepared.vertices.data(),
                                 prepared.vertices.size() * sizeof(Vertex)));
        const Mesh& mesh = one.meshes[m];
        ASSERT_TRUE(std::equal(lod.collapse.begin(), lod.collapse.end(),
                               one.collapse_to.begin() + std::ptrdiff_t(mesh.first_vertex)));
    }
}

class ValidateLod : public ::testing::Test {
protected:
    void SetUp() override
    {
        TestMesh grid = test::randomGrid(5, 4, 2), torus = test::randomTorus(8, 6, 2);
        scene.addMesh(grid.vertices, grid.indices);
        scene.addMesh(torus.vertices, torus.indices);
        prepareLod(scene, 1);
        validateLod(scene.view(), "good");
    }
    void expectRejected(const std::string& why)
    {
        EXPECT_THROW(validateLod(scene.view(), "bad"), InputError) << why;
    }
    Scene scene;
    uint64_t torus_first() const { return scene.meshes[1].first_vertex; }
};

TEST_F(ValidateLod, AcceptsASceneWithoutLod)
{
    Scene plain;
    TestMesh grid = test::randomGrid(2, 2, 1);
    plain.addMesh(grid.vertices, grid.indices);
    EXPECT_NO_THROW(validateLod(plain.view(), "plain"));
    plain.meshes[0].min_vertex_count = 1;
    EXPECT_THROW(validateLod(plain.view(), "plain"), InputError);
}

TEST_F(ValidateLod, RejectsArraysOfTheWrongSize)
{
    scene.lod_steps.pop_back();
    expectRejected("short lod_steps");
    scene.lod_steps.push_back({});
    scene.collapse_to.push_back(0);
    expectRejected("long collapse_to");
}

TEST_F(ValidateLod, RejectsAMinimumOutOfRange)
{
    scene.meshes[1].min_vertex_count = 0;
    expectRejected("zero");
    scene.meshes[1].min_vertex_count = scene.meshes[1].vertex_count + 1;
    expectRejected("above the vertex count");
}

TEST_F(ValidateLod, RejectsCollapsesThatDoNotGoDown)
{
    const Mesh& mesh = scene.meshes[1];
    uint32_t v = mesh.vertex_count - 1;
    scene.collapse_to[torus_first() + v] = v;
    expectRejected("collapse into itself");
    scene.collapse_to[torus_first() + v] = v + 5;
    expectRejected("collapse upwards");
}

TEST_F(ValidateLod, RejectsCoarsestVerticesThatMove)
{
    scene.collapse_to[torus_first() + 1] = 0;
    expectRejected("coarsest vertex 1 collapses");
}

TEST_F(ValidateLod, RejectsStepsBeyondTheMesh)
{
    const Mesh& mesh = scene.meshes[1];
    scene.lod_steps[torus_first() + mesh.vertex_count - 1].triangles = mesh.triangleCount() + 1;
    expectRejected("too many triangles");
    scene.lod_steps[torus_first() + mesh.vertex_count - 1] = {mesh.triangleCount(), mesh.vertex_count + 1};
    expectRejected("references past the mesh");
}

TEST_F(ValidateLod, RejectsStepsThatShrinkAsVerticesGrow)
{
    const Mesh& mesh = scene.meshes[1];
    uint32_t vnum = mesh.vertex_count - 1;
    scene.lod_steps[torus_first() + vnum - 1].triangles = scene.lod_steps[torus_first() + vnum].triangles + 1;
    expectRejected("triangles shrink");
    scene = Scene{};
    SetUp();
    scene.lod_steps[torus_first() + vnum - 1].referenced = scene.lod_steps[torus_first() + vnum].referenced + 1;
    expectRejected("referenced shrinks");
}

TEST_F(ValidateLod, RejectsErrorsThatGrowWithVerticesOrAreNotNumbers)
{
    // Counts, not references: SetUp() builds the scene anew.
    const uint32_t n = scene.meshes[1].vertex_count, vnum = n - 1;
    scene.lod_steps[torus_first() + vnum].error = scene.lod_steps[torus_first() + vnum - 1].error + 1.0f;
    expectRejected("error grows");
    scene = Scene{};
    SetUp();
    scene.lod_steps[torus_first() + vnum - 1].error = std::numeric_limits<float>::quiet_NaN();
    expectRejected("NaN error");
    scene = Scene{};
    SetUp();
    scene.lod_steps[torus_first() + n - 1].error = -1.0f;
    expectRejected("negative error");
}

// ---- clustering (lod/cluster_mesh.h) ---------------------------------------------------------

Lod cluster(TestMesh mesh, float cell)
{
    Lod lod{std::move(mesh), {}, {}, 0};
    lod.collapse.resize(lod.mesh.vertices.size());
    lod.steps.resize(lod.mesh.vertices.size());
    lod.min = clusterMesh(lod.mesh.vertices, lod.mesh.indices, lod.collapse, lod.steps, cell);
    return lod;
}

// `count` x `count` separate unit boxes (12 triangles each, flat normals: 24 vertices), a gap
// of `gap` between neighbours: what a far subtree of small parts looks like once merged.
TestMesh boxField(uint32_t count, float gap)
{
    TestMesh out;
    for (uint32_t i = 0; i < count; ++i)
        for (uint32_t j = 0; j < count; ++j) {
            glm::vec3 at(float(i) * (1.0f + gap), 0.0f, float(j) * (1.0f + gap));
            for (int axis = 0; axis < 3; ++axis)
                for (int side = 0; side < 2; ++side) {
                    glm::vec3 normal(0.0f);
                    normal[axis] = side ? 1.0f : -1.0f;
                    int u = (axis + 1) % 3, v = (axis + 2) % 3;
                    uint32_t base = uint32_t(out.vertices.size());
                    for (int corner = 0; corner < 4; ++corner) {
                        glm::vec3 p(0.0f);
                        p[axis] = float(side);
                        p[u] = float(corner & 1);
                        p[v] = float(corner >> 1);
                        out.vertices.push_back({at + p, normal});
                    }
                    uint32_t quad[6] = {0, 1, 3, 0, 3, 2};
                    if (!side) std::swap(quad[1], quad[2]), std::swap(quad[4], quad[5]);
                    for (uint32_t q : quad) out.indices.push_back(base + q);
                }
        }
    return out;
}

TEST(ClusterMesh, EveryLodIsAValidPrefix)
{
    for (uint64_t seed = 1; seed <= 4; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        meshes.push_back(test::randomSoup(30, 60, seed));
        meshes.push_back(boxField(4, 0.5f));
        for (size_t i = 0; i < meshes.size(); ++i)
            for (float cell : {0.01f, 0.2f, 1.0f}) {
                Lod lod = cluster(meshes[i], cell);
                expectValidPrefixes(lod, fmt::format("seed {} mesh {} cell {}", seed, i, cell));
                if (::testing::Test::HasFatalFailure()) return;
            }
    }
}

TEST(ClusterMesh, SeparatePartsFuseBelowWhatCollapsingEachCanReach)
{
    // 64 boxes: half-edge collapse keeps each closed box at 4 triangles at least (256 in all),
    // but where it folds them flat (drawn only a tenth of a pixel wide).
    TestMesh field = boxField(8, 0.25f);
    Lod clustered = cluster(field, 0.5f);
    Lod collapsed = simplify(field);
    uint32_t unfolded = vertexCountWithin(collapsed.steps.data(), collapsed.min, uint32_t(collapsed.mesh.vertices.size()), 1e30, 0.0);
    EXPECT_GE(collapsed.steps[unfolded - 1].triangles, 64u * 4u);
    // Some LOD of the clustered field draws fewer triangles than there are boxes, within an
    // error of a few boxes (the field is 10 wide).
    bool fewer = false;
    for (uint32_t vnum = clustered.min; vnum <= clustered.mesh.vertices.size(); ++vnum)
        if (clustered.steps[vnum - 1].triangles < 64u && clustered.steps[vnum - 1].error < 8.0f) fewer = true;
    EXPECT_TRUE(fewer);
}

TEST(ClusterMesh, RecordedErrorBoundsHowFarEveryVertexMoves)
{
    // The clustering bound: at every vNum each input vertex has become one no farther away
    // than the step's error, so every point of every triangle has too.
    uint64_t checked = 0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        std::vector<TestMesh> meshes = randomMeshes(seed);
        meshes.push_back(boxField(5, 0.5f));
        meshes.push_back(test::randomSoup(40, 80, seed));
        for (size_t i = 0; i < meshes.size(); ++i)
            for (float cell : {0.05f, 0.3f}) {
                Lod lod = cluster(meshes[i], cell);
                const uint32_t n = uint32_t(lod.mesh.vertices.size());
                ASSERT_EQ(lod.steps[n - 1].error, 0.0f);
                for (uint32_t vnum = lod.min; vnum <= n; ++vnum) {
                    const double error = double(lod.steps[vnum - 1].error);
                    for (uint32_t v = 0; v < n; ++v) {
                        const glm::vec3& from = lod.mesh.vertices[v].position;
                        const glm::vec3& to = lod.mesh.vertices[collapsedIndex(lod.collapse, v, vnum)].position;
                        ASSERT_LE(glm::distance(glm::dvec3(from), glm::dvec3(to)), error)
                            << "seed " << seed << " mesh " << i << " cell " << cell << " vNum " << vnum << " vertex " << v;
                    }
                    ++checked;
                }
            }
    }
    EXPECT_GT(checked, 500u);
}

// ---- far-field proxies (lod/proxy_mesh.h) -------------------------------------------------------

TEST(ProxyMesh, IsAValidPrefixAndItsErrorBoundsItsDistanceFromTheSubtree)
{
    Scene scene = loadScene("plant:300K:3");
    prepareLod(scene, 2);
    scene.buildHierarchy();
    SceneView view = scene.view();
    // Nodes a few levels down, each with a few dozen objects and more.
    std::vector<uint32_t> nodes, next{0};
    for (int depth = 0; depth < 6; ++depth) {
        std::vector<uint32_t> level;
        for (uint32_t n : next)
            if (!view.hierarchy.nodes[n].leaf()) level.insert(level.end(), {view.hierarchy.nodes[n].first, view.hierarchy.nodes[n].first + 1});
        next = level;
        if (depth >= 3) nodes.insert(nodes.end(), next.begin(), next.begin() + std::min<size_t>(next.size(), 3));
    }
    ASSERT_GE(nodes.size(), 6u);
    uint64_t checked = 0, fused = 0;
    for (uint32_t node : nodes) {
        const float detail = view.hierarchy.nodes[node].bounds.diagonal() / 32.0f;
        ProxyMesh proxy = buildProxy(view, node, detail);
        const std::string what = fmt::format("node {}", node);
        expectValidPrefixes(proxy.indices, proxy.collapse_to, proxy.lod_steps, proxy.min_vertex_count, what);
        if (::testing::Test::HasFatalFailure()) return;
        ProxyMesh full;
        mergeParts(view, node, 0.0f, {}, full);
        const uint32_t n = uint32_t(proxy.vertices.size());
        const double rounding = 1e-5 * double(view.hierarchy.nodes[node].bounds.diagonal());
        for (uint32_t i = 0; i <= 6; ++i) {
            uint32_t vnum = n - uint32_t(uint64_t(n - proxy.min_vertex_count) * i / 6);
            std::vector<uint32_t> lod = lodAt(proxy.indices, proxy.collapse_to, proxy.lod_steps, vnum);
            if (lod.empty()) continue;
            // Every point drawn lies within the error of the subtree at full detail (the parts'
            // errors are sampled measures: hence the margin).
            double distance = oneSidedHausdorff({proxy.vertices, lod}, {full.vertices, full.indices}, 5000);
            ASSERT_LE(distance, 1.5 * double(proxy.lod_steps[vnum - 1].error) + rounding) << what << " vNum " << vnum;
            ++checked;
        }
        // Coarse proxies come far below the parts' own coarsest LODs.
        fused += proxy.lod_steps[proxy.min_vertex_count - 1].triangles * 4 < full.indices.size() / 3 ? 1 : 0;
    }
    EXPECT_GT(checked, 20u);
    EXPECT_GT(fused, nodes.size() / 2);
}

}  // namespace
}  // namespace tessera
