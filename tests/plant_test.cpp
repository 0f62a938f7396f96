// The built-in procedural plant: budget, determinism, geometry validity, instancing and layout.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <set>
#include <span>
#include <vector>

#include "plant/part_meshes.h"
#include "plant/plant.h"
#include "scene/scene.h"

namespace tessera {
namespace {

// FNV-1a over the bytes of every array: equal hashes mean bit-identical scenes.
uint64_t hashScene(const Scene& s)
{
    uint64_t h = 0xcbf29ce484222325ull;
    auto bytes = [&h](const void* data, size_t size) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < size; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
    };
    bytes(s.vertices.data(), s.vertices.size() * sizeof(Vertex));
    bytes(s.indices.data(), s.indices.size() * sizeof(uint32_t));
    bytes(s.meshes.data(), s.meshes.size() * sizeof(Mesh));
    bytes(s.objects.data(), s.objects.size() * sizeof(Object));
    return h;
}

bool sameBytes(const auto& a, const auto& b)
{
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Checks one mesh: finite positions, unit normals, no degenerate triangles, and every triangle
// wound so that its face normal agrees with its vertex normals (counter-clockwise from outside).
void expectWellFormed(std::span<const Vertex> vertices, std::span<const uint32_t> indices, const std::string& what)
{
    ASSERT_FALSE(indices.empty()) << what;
    ASSERT_EQ(indices.size() % 3, 0u) << what;
    int bad_normals = 0, degenerate = 0, inverted = 0;
    for (const Vertex& v : vertices) {
        ASSERT_TRUE(finite(v.position)) << what;
        ASSERT_TRUE(finite(v.normal)) << what;
        if (std::abs(glm::length(v.normal) - 1.0f) > 1e-4f) ++bad_normals;
    }
    for (size_t t = 0; t < indices.size(); t += 3) {
        ASSERT_LT(std::max({indices[t], indices[t + 1], indices[t + 2]}), vertices.size()) << what;
        const Vertex& a = vertices[indices[t]];
        const Vertex& b = vertices[indices[t + 1]];
        const Vertex& c = vertices[indices[t + 2]];
        glm::vec3 face = glm::cross(b.position - a.position, c.position - a.position);
        float edge = std::max({glm::length(b.position - a.position), glm::length(c.position - a.position),
                               glm::length(c.position - b.position)});
        if (glm::length(face) <= 1e-7f * edge * edge) {
            ++degenerate;
            continue;
        }
        if (glm::dot(face, a.normal + b.normal + c.normal) <= 0.0f) ++inverted;
    }
    EXPECT_EQ(bad_normals, 0) << what;
    EXPECT_EQ(degenerate, 0) << what;
    EXPECT_EQ(inverted, 0) << what;
}

// Volume by the divergence theorem; positive for a closed mesh wound outwards.
double signedVolume(const PartMesh& m)
{
    double volume = 0.0;
    for (size_t t = 0; t < m.indices.size(); t += 3) {
        glm::dvec3 a(m.vertices[m.indices[t]].position), b(m.vertices[m.indices[t + 1]].position),
            c(m.vertices[m.indices[t + 2]].position);
        volume += glm::dot(a, glm::cross(b, c)) / 6.0;
    }
    return volume;
}

// One 2M-triangle plant shared by the tests that only read it.
class PlantTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() { scene_ = new Scene(generatePlant({2'000'000, 1})); }
    static void TearDownTestSuite()
    {
        delete scene_;
        scene_ = nullptr;
    }
    static const Scene& scene() { return *scene_; }

private:
    static Scene* scene_;
};
Scene* PlantTest::scene_ = nullptr;

TEST(PlantBudget, TriangleCountWithinTenPercentOfTarget)
{
    for (uint64_t target : {200'000ull, 1'000'000ull, 1'234'567ull, 2'000'000ull, 5'000'000ull}) {
        Scene s = generatePlant({target, 7});
        uint64_t triangles = computeStats(s.view()).triangles;
        EXPECT_GE(triangles, target) << target;
        EXPECT_LE(triangles, target + target / 10) << target;
    }
}

TEST(PlantBudget, SmallTargetsStillGiveAValidScene)
{
    for (uint64_t target : {0ull, 1ull, 5'000ull, 50'000ull}) {
        Scene s = generatePlant({target, 3});
        EXPECT_NO_THROW(validateScene(s, "plant"));
        uint64_t triangles = computeStats(s.view()).triangles;
        EXPECT_GE(triangles, target);
        if (target >= 5'000) {
            EXPECT_LE(triangles, target + target / 10) << target;
        }
    }
}

TEST(PlantDeterminism, SameParametersGiveBitIdenticalScenes)
{
    Scene a = generatePlant({1'000'000, 42});
    Scene b = generatePlant({1'000'000, 42});
    EXPECT_TRUE(sameBytes(a.vertices, b.vertices));
    EXPECT_TRUE(sameBytes(a.indices, b.indices));
    EXPECT_TRUE(sameBytes(a.meshes, b.meshes));
    EXPECT_TRUE(sameBytes(a.objects, b.objects));
}

TEST(PlantDeterminism, DifferentSeedsGiveDifferentScenes)
{
    Scene a = generatePlant({1'000'000, 1});
    Scene b = generatePlant({1'000'000, 2});
    EXPECT_NE(hashScene(a), hashScene(b));
    EXPECT_FALSE(sameBytes(a.objects, b.objects));
}

// Pins the exact output so a platform, compiler or library that computes differently is caught.
// If the generator (or the Mesh layout) is changed on purpose, update the constant (the failure
// message prints it).
TEST(PlantDeterminism, MatchesGoldenHash)
{
    Scene s = generatePlant({300'000, 5});
    EXPECT_EQ(hashScene(s), 0x04a096aae94f58b7ull) << std::hex << "hash 0x" << hashScene(s);
}

TEST_F(PlantTest, PassesValidation) { EXPECT_NO_THROW(validateScene(scene(), "plant")); }

TEST_F(PlantTest, MeshesAreWellFormed)
{
    const Scene& s = scene();
    for (size_t m = 0; m < s.meshes.size(); ++m) {
        const Mesh& mesh = s.meshes[m];
        std::span<const Vertex> vertices(s.vertices.data() + mesh.first_vertex, mesh.vertex_count);
        std::span<const uint32_t> indices(s.indices.data() + mesh.first_index, mesh.index_count);
        expectWellFormed(vertices, indices, "mesh " + std::to_string(m));
    }
}

TEST_F(PlantTest, TransformsAreRigidAndFinite)
{
    for (const Object& o : scene().objects) {
        glm::mat3 r(o.transform);
        glm::mat3 should_be_identity = glm::transpose(r) * r;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) ASSERT_NEAR(should_be_identity[i][j], i == j ? 1.0f : 0.0f, 1e-5f);
        ASSERT_NEAR(glm::determinant(r), 1.0f, 1e-5f);  // no mirroring: winding stays outward
        ASSERT_EQ(glm::vec4(o.transform[0][3], o.transform[1][3], o.transform[2][3], o.transform[3][3]), glm::vec4(0, 0, 0, 1));
        ASSERT_TRUE(finite(glm::vec3(o.transform[3])));
    }
}

TEST_F(PlantTest, WorldBoundsContainTransformedVertices)
{
    const Scene& s = scene();
    for (const Object& o : s.objects) {
        const Mesh& m = s.meshes[o.mesh];
        glm::vec3 slack(1e-4f * (1.0f + o.world_bounds.diagonal()) + 1e-3f);
        for (uint32_t v = 0; v < m.vertex_count; ++v) {
            glm::vec3 p(o.transform * glm::vec4(s.vertices[m.first_vertex + v].position, 1.0f));
            ASSERT_TRUE(glm::all(glm::greaterThanEqual(p, o.world_bounds.min - slack)));
            ASSERT_TRUE(glm::all(glm::lessThanEqual(p, o.world_bounds.max + slack)));
        }
    }
}

// The dissertation's plants mix many parts of a few hundred triangles with a few of tens of
// thousands: LOD selection and the balancer are only exercised when both ends are there.
TEST_F(PlantTest, PartSizesSpanHundredsToTensOfThousandsOfTriangles)
{
    uint32_t smallest = UINT32_MAX, largest = 0;
    int hundreds = 0;
    for (const Mesh& m : scene().meshes) {
        smallest = std::min(smallest, m.triangleCount());
        largest = std::max(largest, m.triangleCount());
        if (m.triangleCount() >= 100 && m.triangleCount() < 1000) ++hundreds;
    }
    EXPECT_LE(smallest, 300u);
    EXPECT_GE(largest, 10'000u);
    EXPECT_GE(hundreds, 20);  // most parts are of the few-hundred kind
}

// Instancing: selection, culling and balancing work per object, so it is the object count
// (thousands, each of a shared mesh) that they scale with, and no mesh is stored unused.
TEST_F(PlantTest, HasThousandsOfObjectsSharingFewMeshes)
{
    const Scene& s = scene();
    EXPECT_GE(s.objects.size(), 2'000u);
    EXPECT_LE(s.objects.size(), 100'000u);
    EXPECT_LT(s.meshes.size() * 5, s.objects.size());
    std::vector<int> uses(s.meshes.size());
    for (const Object& o : s.objects) ++uses[o.mesh];
    EXPECT_TRUE(std::all_of(uses.begin(), uses.end(), [](int n) { return n > 0; }));  // no orphan meshes
}

// The default camera, the walkthrough and a crowd's ground are placed from the bounds: the
// site stands on y = 0 and its structures rise tens of metres, not hundreds.
TEST_F(PlantTest, StandsOnTheGround)
{
    Aabb b = scene().bounds();
    EXPECT_GE(b.min.y, -0.3f);   // pads and roads just below y=0
    EXPECT_LE(b.min.y, 0.0f);
    EXPECT_GT(b.max.y, 10.0f);   // structures and towers
    EXPECT_LT(b.max.y, 80.0f);
}

// Pictures are read by their colours (which object is which, where a region's border runs):
// every object is opaque and neighbours differ.
TEST_F(PlantTest, ColoursVaryByKindAndObject)
{
    std::set<uint32_t> colours;
    for (const Object& o : scene().objects) {
        EXPECT_EQ(o.color >> 24, 255u);
        colours.insert(o.color);
    }
    EXPECT_GT(colours.size(), 100u);
}

// Mesh sharing is what lets a 100M-triangle plant fit in memory, in the cache and in the
// scene segment: stored triangles and bytes stay a fraction of what the scene shows.
TEST(PlantScale, MeshSharingKeepsLargeScenesSmall)
{
    Scene s = generatePlant({5'000'000, 11});
    SceneStats stats = computeStats(s.view());
    EXPECT_LT(stats.meshes * 20, stats.objects);
    EXPECT_LT(stats.stored_triangles * 4, stats.triangles);
    EXPECT_LT(stats.memory_bytes * 5, stats.flat_memory_bytes);
}

// The default camera and the walkthrough frame a square site around the origin.
TEST(PlantLayout, SiteIsRoughlySquareAndCentred)
{
    Scene s = generatePlant({5'000'000, 4});
    Aabb b = s.bounds();
    glm::vec3 size = b.size();
    EXPECT_LT(std::max(size.x / size.z, size.z / size.x), 1.5f);
    EXPECT_LT(std::abs(b.center().x), 0.1f * size.x);
    EXPECT_LT(std::abs(b.center().z), 0.1f * size.z);
}

// The load balancer needs crowded and sparse regions: count triangles per 10 m cell.
TEST(PlantLayout, DensityVariesAcrossTheSite)
{
    Scene s = generatePlant({5'000'000, 9});
    Aabb b = s.bounds();
    constexpr float kCell = 10.0f;
    std::map<std::pair<int, int>, uint64_t> cells;
    for (const Object& o : s.objects) {
        glm::vec3 c = o.world_bounds.center();
        cells[{static_cast<int>((c.x - b.min.x) / kCell), static_cast<int>((c.z - b.min.z) / kCell)}] += s.meshes[o.mesh].triangleCount();
    }
    std::vector<uint64_t> counts;
    for (const auto& [cell, n] : cells) counts.push_back(n);
    std::sort(counts.begin(), counts.end());
    size_t grid_cells = static_cast<size_t>(std::ceil(b.size().x / kCell) * std::ceil(b.size().z / kCell));
    uint64_t median = counts[counts.size() / 2];
    EXPECT_LT(counts.size(), grid_cells * 8 / 10);   // roads and open ground hold nothing
    EXPECT_GT(counts.back(), 5 * median);            // hot spots well above the median
    EXPECT_LT(5 * counts[counts.size() / 10], median);  // and thin areas well below it
}

// Each builder directly, over a range of sizes, including the extremes the generator uses.
TEST(PartMeshes, BuildersGiveClosedOutwardFacingMeshes)
{
    struct Case {
        std::string name;
        std::function<PartMesh()> build;
        bool closed = true;
    };
    std::vector<Case> cases{
        {"spool", [] { return makePipeSpool(0.05f, 0.25f, true, true); }},
        {"spool plain", [] { return makePipeSpool(0.4f, 6.0f, false, false); }},
        {"spool one flange", [] { return makePipeSpool(0.15f, 3.75f, false, true); }},
        {"elbow", [] { return makeElbow(0.1f, 0.25f, 90.0f); }},
        {"elbow 45", [] { return makeElbow(0.4f, 1.25f, 45.0f); }},
        {"gate valve", [] { return makeValve(0.05f, 0.5f, ValveStyle::Gate); }},
        {"control valve", [] { return makeValve(0.25f, 1.75f, ValveStyle::Control); }},
        {"pump", [] { return makePump(0.15f); }},
        {"dome vessel", [] { return makeVerticalVessel(1.5f, 30.0f, Roof::Dome); }},
        {"cone tank", [] { return makeVerticalVessel(14.0f, 18.0f, Roof::Cone); }},
        {"flat plinth", [] { return makeVerticalVessel(6.5f, 0.25f, Roof::Flat); }},
        {"drum", [] { return makeHorizontalVessel(0.75f, 3.0f, false); }},
        {"exchanger", [] { return makeHorizontalVessel(1.0f, 5.0f, true); }},
        {"sphere", [] { return makeSphereTank(8.0f); }},
        {"beam", [] { return makeIBeam(0.45f, 0.2f, 6.0f); }},
        {"tube", [] { return makeTube(0.08f, 7.81f); }},
        {"box", [] { return makeBox({-1, 0, -2}, {1, 0.3f, 2}); }},
        {"grating", [] { return makeGrating(1.0f, 3.0f); }, false},
        {"railing", [] { return makeRailing(3.0f); }},
        {"stair", [] { return makeStairFlight(2.5f, 3.5f, 1.0f); }},
        {"ladder", [] { return makeLadder(6.0f); }},
        {"short ladder", [] { return makeLadder(2.0f); }},
        {"platform", [] { return makeRingPlatform(3.0f, 1.0f); }},
    };
    for (const Case& c : cases) {
        PartMesh m = c.build();
        expectWellFormed(m.vertices, m.indices, c.name);
        if (c.closed) {
            EXPECT_GT(signedVolume(m), 0.0) << c.name;
        }
    }
}

TEST(PartMeshes, SizesMatchTheirRoles)
{
    EXPECT_GE(makePipeSpool(0.1f, 6.0f, true, true).triangleCount(), 200u);  // a few hundred
    EXPECT_LE(makePipeSpool(0.1f, 6.0f, true, true).triangleCount(), 1'000u);
    EXPECT_GE(makeVerticalVessel(12.0f, 16.0f, Roof::Cone).triangleCount(), 10'000u);  // tens of thousands
    EXPECT_GE(makeSphereTank(8.0f).triangleCount(), 10'000u);
    EXPECT_LE(makeSphereTank(9.0f).triangleCount(), 100'000u);
}

TEST(PartMeshes, ElbowEndsWhereTheContractSays)
{
    PartMesh m = makeElbow(0.1f, 0.5f, 90.0f);
    Aabb box;
    for (const Vertex& v : m.vertices) box.extend(v.position);
    // Enters at the origin heading +Z, leaves at (0.5, 0, 0.5) heading +X.
    EXPECT_NEAR(box.min.x, -0.1f, 1e-4f);
    EXPECT_NEAR(box.max.x, 0.5f, 1e-4f);
    EXPECT_NEAR(box.min.z, 0.0f, 1e-4f);
    EXPECT_NEAR(box.max.z, 0.6f, 1e-4f);
}

}  // namespace
}  // namespace tessera
