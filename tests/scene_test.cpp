// The scene model: statistics, bounds, replication, and the command-line value parsers.
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include "scene/replicate.h"
#include "scene/camera.h"
#include "scene/scene.h"
#include "scene/screen_rect.h"
#include "test_scenes.h"
#include "util/error.h"
#include "util/parse.h"

namespace tessera {
namespace {


TEST(SceneStats, CountsInstancesAndStoredGeometrySeparately)
{
    Scene scene = test::threeQuadInstances();
    SceneStats s = computeStats(scene.view());
    EXPECT_EQ(s.objects, 3u);
    EXPECT_EQ(s.meshes, 1u);
    EXPECT_EQ(s.triangles, 6u);
    EXPECT_EQ(s.vertices, 12u);
    EXPECT_EQ(s.stored_triangles, 2u);
    EXPECT_EQ(s.stored_vertices, 4u);
    EXPECT_EQ(s.memory_bytes, 4 * sizeof(Vertex) + 6 * sizeof(uint32_t) + sizeof(Mesh) + 3 * sizeof(Object));
    EXPECT_EQ(s.flat_memory_bytes, 12 * sizeof(Vertex) + 18 * sizeof(uint32_t) + 3 * (sizeof(Mesh) + sizeof(Object)));
    EXPECT_EQ(s.bounds.min, glm::vec3(0, 0, 0));
    EXPECT_EQ(s.bounds.max, glm::vec3(6, 3, 0));
}

TEST(SceneStats, FlatteningCopiesSharedMeshesButDrawsTheSame)
{
    Scene scene = test::threeQuadInstances();
    Scene flat = flattenInstances(scene.view());
    SceneStats a = computeStats(scene.view()), b = computeStats(flat.view());
    EXPECT_EQ(b.meshes, 3u);
    EXPECT_EQ(b.stored_triangles, a.triangles);
    EXPECT_EQ(b.triangles, a.triangles);
    EXPECT_EQ(b.flat_memory_bytes, b.memory_bytes);
    EXPECT_EQ(b.bounds.min, a.bounds.min);
    EXPECT_EQ(b.bounds.max, a.bounds.max);
}

TEST(Aabb, TransformedBoxContainsEveryTransformedCornerTightly)
{
    Scene scene = test::randomScene(200, 11);
    for (const Object& o : scene.objects) {
        const Mesh& mesh = scene.meshes[o.mesh];
        Aabb brute;
        for (uint32_t v = 0; v < mesh.vertex_count; ++v)
            brute.extend(glm::vec3(o.transform * glm::vec4(scene.vertices[mesh.first_vertex + v].position, 1.0f)));
        for (int a = 0; a < 3; ++a) {
            EXPECT_LE(o.world_bounds.min[a], brute.min[a] + 1e-4f);
            EXPECT_GE(o.world_bounds.max[a], brute.max[a] - 1e-4f);
        }
    }
}

TEST(Replicate, CopiesObjectsNotMeshesAndSpreadsThemOnTheGround)
{
    Scene scene = test::threeQuadInstances();
    Aabb before = scene.bounds();
    replicateScene(scene, 2, 3);
    EXPECT_EQ(scene.objects.size(), 18u);
    EXPECT_EQ(scene.meshes.size(), 1u);
    Aabb after = scene.bounds();
    EXPECT_FLOAT_EQ(after.size().y, before.size().y);  // copies stay on the ground plane
    EXPECT_NEAR(after.size().x, before.size().x * (2 * 1.1f + 1), 1e-4);
    validateScene(scene, "replicated");
}

TEST(Replicate, RejectsZero)
{
    Scene scene = test::threeQuadInstances();
    EXPECT_THROW(replicateScene(scene, 0, 3), InputError);
}

TEST(Validate, RejectsIndexOutOfRangeNanAndEmpty)
{
    Scene bad_index = test::threeQuadInstances();
    bad_index.indices[4] = 4;
    EXPECT_THROW(validateScene(bad_index, "x"), InputError);

    Scene nan = test::threeQuadInstances();
    nan.vertices[2].position.y = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(validateScene(nan, "x"), InputError);

    Scene empty;
    EXPECT_THROW(validateScene(empty, "x"), InputError);

    // first_vertex + vertex_count wraps around to a small number.
    Scene wraps = test::threeQuadInstances();
    wraps.meshes[0].first_vertex = ~uint64_t{0} - 1;
    EXPECT_THROW(validateScene(wraps, "x"), InputError);
}

TEST(ComputeNormals, UnitLengthAndFacingTheWinding)
{
    Scene scene = test::threeQuadInstances();
    std::vector<Vertex> v(scene.vertices.begin(), scene.vertices.end());
    computeNormals(v, scene.indices);
    for (const Vertex& x : v) EXPECT_NEAR(glm::distance(x.normal, glm::vec3(0, 0, 1)), 0.0f, 1e-6f);
}

TEST(Parse, Counts)
{
    EXPECT_EQ(parseCount("500K", "n"), 500'000u);
    EXPECT_EQ(parseCount("2M", "n"), 2'000'000u);
    EXPECT_EQ(parseCount("200m", "n"), 200'000'000u);
    EXPECT_EQ(parseCount("1.5G", "n"), 1'500'000'000u);
    EXPECT_EQ(parseCount("1234", "n"), 1234u);
    for (const char* bad : {"", "M", "-2M", "2X", "1e400", "nan", "2MM", " 2M"}) EXPECT_THROW(parseCount(bad, "n"), InputError) << bad;
}

TEST(Parse, Bytes)
{
    EXPECT_EQ(parseBytes("512M", "b"), 512ull << 20);
    EXPECT_EQ(parseBytes("2G", "b"), 2ull << 30);
    EXPECT_EQ(parseBytes("1.5GiB", "b"), 3ull << 29);
    EXPECT_EQ(parseBytes("64KB", "b"), 64ull << 10);
    EXPECT_EQ(parseBytes("300000000", "b"), 300'000'000u);
    for (const char* bad : {"", "M", "0", "-2M", "2X", "1e400", "2MM", "B"}) EXPECT_THROW(parseBytes(bad, "b"), InputError) << bad;
}

TEST(Parse, Extents)
{
    EXPECT_EQ(parseExtent("1920x1080", "e"), std::make_pair(1920u, 1080u));
    EXPECT_EQ(parseExtent("5X7", "e"), std::make_pair(5u, 7u));
    for (const char* bad : {"", "x", "0x5", "5x", "5x0", "axb", "5x7x9", "-1x2"}) EXPECT_THROW(parseExtent(bad, "e"), InputError) << bad;
}

TEST(Parse, CameraRejectsMalformedText)
{
    Aabb box;
    box.extend(glm::vec3(-1));
    box.extend(glm::vec3(1));
    Camera c = parseCamera("1,2,3,0,0,0,45", box);
    EXPECT_EQ(c.eye, glm::vec3(1, 2, 3));
    EXPECT_EQ(c.fov_y_degrees, 45.0f);
    for (const char* bad : {"", "1,2,3", "1,2,3,1,2,3", "1,2,3,0,0,0,0", "1,2,3,0,0,0,180", "1,2,3,0,0,x", "1,2,3,0,0,0,45,1", "1,,3,0,0,0"})
        EXPECT_THROW(parseCamera(bad, box), InputError) << bad;
}

TEST(ProjectBox, BoxesOffScreenAreOutsideAndBoxesAroundTheEyeAreUnbounded)
{
    Camera camera;
    camera.eye = {0, 0, 0};
    camera.target = {0, 0, -1};
    glm::mat4 vp = viewProjection(camera, 1.0f);
    Aabb ahead{{-1, -1, -11}, {1, 1, -9}};
    Aabb behind{{-1, -1, 9}, {1, 1, 11}};
    Aabb around{{-1, -1, -1}, {1, 1, 1}};
    Aabb left{{-100, -1, -11}, {-90, 1, -9}};
    ScreenExtent e = projectBox(ahead, vp, 100, 100);
    ASSERT_EQ(e.kind, ScreenExtent::Kind::Partial);
    EXPECT_NEAR((e.min.x + e.max.x) * 0.5f, 50.0f, 1e-3f);
    EXPECT_EQ(projectBox(behind, vp, 100, 100).kind, ScreenExtent::Kind::Outside);
    EXPECT_EQ(projectBox(around, vp, 100, 100).kind, ScreenExtent::Kind::Unbounded);
    EXPECT_EQ(projectBox(left, vp, 100, 100).kind, ScreenExtent::Kind::Outside);
    EXPECT_TRUE(mayCover(e, {45, 45, 10, 10}));
    EXPECT_FALSE(mayCover(e, {0, 0, 10, 10}));
}

}  // namespace
}  // namespace tessera
