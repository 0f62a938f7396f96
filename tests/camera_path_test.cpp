// Camera paths: what the walkthrough promises on the plant and on edge scenes, and the file
// format's exact round trip and clean rejection of every class of bad input.

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>

#include "source/scene_source.h"
#include "scene/camera_path.h"
#include "test_scenes.h"
#include "util/error.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

constexpr float kAspect = 16.0f / 9.0f;

bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

glm::vec3 forwardOf(const Camera& camera) { return glm::normalize(camera.target - camera.eye); }

bool sameCamera(const Camera& a, const Camera& b)
{
    // Bits, not values: -0.0 and 0.0 differ here.
    return std::memcmp(&a, &b, sizeof(Camera)) == 0;
}
static_assert(sizeof(Camera) == 11 * sizeof(float), "sameCamera compares bytes: no padding");

float distanceToBox(glm::vec3 p, const Aabb& box)
{
    return glm::length(glm::max(glm::max(box.min - p, p - box.max), glm::vec3(0.0f)));
}

float nearestObject(const SceneView& scene, glm::vec3 eye)
{
    float nearest = std::numeric_limits<float>::max();
    for (const Object& object : scene.objects) nearest = std::min(nearest, distanceToBox(eye, object.world_bounds));
    return nearest;
}

// All eight corners of `box` lie behind the plane through the eye facing the view direction.
bool behindEye(const Camera& camera, const Aabb& box)
{
    glm::vec3 forward = forwardOf(camera);
    for (int c = 0; c < 8; ++c) {
        glm::vec3 p((c & 1) ? box.max.x : box.min.x, (c & 2) ? box.max.y : box.min.y, (c & 4) ? box.max.z : box.min.z);
        if (glm::dot(p - camera.eye, forward) >= 0.0f) return false;
    }
    return true;
}

// Where the on-screen triangles sit across the screen: their mean NDC x, by object centre
// (0: balanced about the middle; +-1: all at one edge).
float crowdSide(const SceneView& scene, const Camera& camera)
{
    glm::mat4 vp = viewProjection(camera, kAspect);
    double sum = 0.0, triangles = 0.0;
    for (const Object& object : scene.objects) {
        glm::vec4 clip = vp * glm::vec4(object.world_bounds.center(), 1.0f);
        if (clip.w <= 0.0f) continue;
        glm::vec2 ndc = glm::vec2(clip) / clip.w;
        if (std::abs(ndc.x) > 1.0f || std::abs(ndc.y) > 1.0f) continue;
        double t = scene.meshes[object.mesh].triangleCount();
        sum += t * ndc.x;
        triangles += t;
    }
    return triangles > 0.0 ? static_cast<float>(sum / triangles) : 0.0f;
}

// The share of the scene's triangles in objects wholly behind the eye.
float shareBehind(const SceneView& scene, const Camera& camera)
{
    double behind = 0.0, all = 0.0;
    for (const Object& object : scene.objects) {
        double t = scene.meshes[object.mesh].triangleCount();
        all += t;
        if (behindEye(camera, object.world_bounds)) behind += t;
    }
    return all > 0.0 ? static_cast<float>(behind / all) : 0.0f;
}

// Every frame a camera the renderer can use, and no frame (the last to the first included) far
// from the one before: over 1200 frames the eye moves at most 2% of the scene's size (or of the
// overview's distance) a frame and the view turns at most 4 degrees; shorter paths move
// proportionally further.
void expectValidSmoothPath(const CameraPath& path, const Aabb& bounds, size_t frames, float aspect = kAspect)
{
    ASSERT_EQ(path.frames.size(), frames);
    float size = std::max(bounds.diagonal(), 2e-3f);
    for (size_t i = 0; i < path.frames.size(); ++i) {
        const Camera& c = path.frames[i];
        ASSERT_TRUE(finite(c.eye) && finite(c.target) && finite(c.up)) << "frame " << i;
        ASSERT_GT(glm::length(c.target - c.eye), 0.0f) << "frame " << i;
        ASSERT_LT(std::abs(glm::dot(forwardOf(c), glm::normalize(c.up))), 0.999f) << "frame " << i;
        ASSERT_TRUE(c.fov_y_degrees > 0.0f && c.fov_y_degrees < 180.0f) << "frame " << i;
        ASSERT_GT(c.near_plane, 0.0f) << "frame " << i;
        ASSERT_LE(c.near_plane, 0.01f * size) << "frame " << i;
        ASSERT_GT(c.eye.y, bounds.min.y) << "frame " << i << ": the eye is below the ground";
        ASSERT_TRUE(std::isfinite(viewProjection(c, aspect)[3][3])) << "frame " << i;
    }
    if (frames < 100) return;  // the smoothness promise is for real path lengths
    float per_frame = std::max(1.0f, static_cast<float>(kWalkthroughFrames) / static_cast<float>(frames));
    float max_step = 0.0f, max_turn = 0.0f;
    for (size_t i = 0; i < path.frames.size(); ++i) {
        const Camera& a = path.frames[i];
        const Camera& b = path.frames[(i + 1) % path.frames.size()];
        max_step = std::max(max_step, glm::length(b.eye - a.eye));
        max_turn = std::max(max_turn, std::acos(std::clamp(glm::dot(forwardOf(a), forwardOf(b)), -1.0f, 1.0f)));
    }
    // Relative to the scene, or to the overview's distance where a narrow screen puts it further.
    float scale = std::max(size, glm::length(path.frames[0].eye - path.frames[0].target));
    EXPECT_LE(max_step, 0.02f * scale * per_frame) << "largest step of the eye between frames";
    EXPECT_LE(max_turn, glm::radians(4.0f) * per_frame) << "largest turn of the view between frames";
}

// What makes the walkthrough a load-balancing benchmark, in frames of the path: close-ups
// (the eye a tenth as far from the nearest object as in the overview); close-ups with the crowd
// off to one side (on-screen triangles centred at least 0.3 from the middle in NDC); frames
// moving through the scene (the eye inside the bounds, a quarter of the triangles behind it).
struct BalancerFrames {
    size_t close_ups = 0;
    size_t off_centre_close_ups = 0;
    size_t inside_with_quarter_behind = 0;
};

BalancerFrames countBalancerFrames(const SceneView& scene, const CameraPath& path)
{
    BalancerFrames count;
    float overview_distance = nearestObject(scene, path.frames[0].eye);
    for (const Camera& camera : path.frames) {
        if (nearestObject(scene, camera.eye) < 0.1f * overview_distance) {
            ++count.close_ups;
            if (std::abs(crowdSide(scene, camera)) >= 0.3f) ++count.off_centre_close_ups;
        }
        bool inside = glm::all(glm::greaterThan(camera.eye, scene.bounds.min)) && glm::all(glm::lessThan(camera.eye, scene.bounds.max));
        if (inside && shareBehind(scene, camera) >= 0.25f) ++count.inside_with_quarter_behind;
    }
    return count;
}

void expectDeterministicStart(const SceneView& scene, const CameraPath& path, const Aabb& bounds)
{
    CameraPath again = walkthroughPath(scene, kAspect);
    ASSERT_EQ(again.frames.size(), path.frames.size());
    for (size_t i = 0; i < path.frames.size(); ++i) ASSERT_TRUE(sameCamera(again.frames[i], path.frames[i])) << "frame " << i;
    Camera overview = defaultCamera(bounds, kAspect);
    EXPECT_LE(path.frames[0].near_plane, overview.near_plane);
    EXPECT_EQ(path.frames[0].eye, overview.eye);
    EXPECT_EQ(path.frames[0].target, overview.target);
    EXPECT_EQ(path.frames[0].fov_y_degrees, overview.fov_y_degrees);
}

// The walkthrough of `view` is valid, smooth, looped and deterministic, and has at least the
// given numbers of close-ups, off-centre close-ups and frames inside with much behind the eye.
void expectBalancerWalkthrough(const SceneView& view, uint32_t close_ups, uint32_t off_centre, uint32_t inside)
{
    CameraPath path = walkthroughPath(view, kAspect);
    expectValidSmoothPath(path, view.bounds, kWalkthroughFrames);
    BalancerFrames count = countBalancerFrames(view, path);
    EXPECT_GE(count.close_ups, close_ups);
    EXPECT_GE(count.off_centre_close_ups, off_centre);
    EXPECT_GE(count.inside_with_quarter_behind, inside);
    expectDeterministicStart(view, path, view.bounds);
}

TEST(Walkthrough, PlantIsSmoothLoopedAndExercisesTheBalancer)
{
    // The thresholds sit well below what the path gives and above what it gives without its
    // off-centre look (334 -> 146 such close-ups) or its way through the scene (163 -> 0).
    Scene plant = loadScene("plant:200K");
    expectBalancerWalkthrough(plant.view(), kWalkthroughFrames / 10, kWalkthroughFrames / 6, kWalkthroughFrames / 10);
}

TEST(Walkthrough, RandomSceneIsSmoothLoopedAndExercisesTheBalancer)
{
    // Objects everywhere, no real cluster: the crowd is seldom off to one side.
    Scene scene = test::randomScene(300, 11);
    expectBalancerWalkthrough(scene.view(), kWalkthroughFrames / 10, kWalkthroughFrames / 40, kWalkthroughFrames / 4);
}

TEST(Walkthrough, AtLoopsThePath)
{
    Scene scene = test::randomScene(20, 3);
    CameraPath path = walkthroughPath(scene.view(), kAspect, 50);
    EXPECT_TRUE(sameCamera(path.at(0), path.frames[0]));
    EXPECT_TRUE(sameCamera(path.at(49), path.frames[49]));
    EXPECT_TRUE(sameCamera(path.at(50), path.frames[0]));
    EXPECT_TRUE(sameCamera(path.at(50ull * 1000000 + 7), path.frames[7]));
}

// A zero-height scene: horizontal unit quads `spacing` apart on a count x count grid, a few left out.
Scene flatScene(float spacing, int count)
{
    Scene scene;
    Vertex v[4] = {{{0, 0, 0}, {0, 1, 0}}, {{0, 0, 1}, {0, 1, 0}}, {{1, 0, 1}, {0, 1, 0}}, {{1, 0, 0}, {0, 1, 0}}};
    uint32_t i[6] = {0, 1, 2, 0, 2, 3};
    uint32_t quad = scene.addMesh(v, i);
    for (int x = 0; x < count; ++x)
        for (int z = 0; z < count; ++z)
            if ((x * 7 + z * 3) % 5 != 0 || x < count / 3)  // uneven, so there is a densest part
                scene.addObject(quad, glm::translate(glm::mat4(1.0f), {float(x) * spacing, 0.0f, float(z) * spacing}), 0xffffffffu);
    return scene;
}

Scene singleObject(float scale)
{
    Scene all = test::randomScene(1, 5);
    Scene scene;
    std::span<const Vertex> vertices(all.vertices.data() + all.meshes[0].first_vertex, all.meshes[0].vertex_count);
    std::span<const uint32_t> indices(all.indices.data() + all.meshes[0].first_index, all.meshes[0].index_count);
    uint32_t mesh = scene.addMesh(vertices, indices);
    scene.addObject(mesh, glm::scale(glm::translate(glm::mat4(1.0f), {3.0f, 1.0f, -2.0f}), glm::vec3(scale)), 0xffffffffu);
    return scene;
}

struct EdgeScene {
    const char* name;
    Scene scene;
};

TEST(Walkthrough, EdgeScenesGetValidSmoothPaths)
{
    std::vector<EdgeScene> scenes;
    scenes.push_back({"single object", singleObject(1.0f)});
    scenes.push_back({"single tiny object", singleObject(1e-3f)});
    scenes.push_back({"flat scene", flatScene(2.0f, 12)});
    scenes.push_back({"flat kilometre site", flatScene(200.0f, 12)});
    scenes.push_back({"huge scene", test::randomScene(200, 9, 5000.0f)});
    scenes.push_back({"three quads", test::threeQuadInstances()});
    for (const EdgeScene& edge : scenes) {
        SCOPED_TRACE(edge.name);
        SceneView view = edge.scene.view();
        CameraPath path = walkthroughPath(view, kAspect);
        expectValidSmoothPath(path, view.bounds, kWalkthroughFrames);
        expectDeterministicStart(view, path, view.bounds);
    }
}

TEST(Walkthrough, ShortPathsAndOtherAspectsAreValid)
{
    Scene scene = test::randomScene(50, 2);
    for (uint32_t frames : {1u, 2u, 7u, 100u, 5000u}) {
        for (float aspect : {0.5f, 1.0f, 48.0f / 9.0f}) {
            SCOPED_TRACE(fmt::format("{} frames, aspect {}", frames, aspect));
            CameraPath path = walkthroughPath(scene.view(), aspect, frames);
            expectValidSmoothPath(path, scene.bounds(), frames, aspect);
            EXPECT_EQ(path.frames[0].eye, defaultCamera(scene.bounds(), aspect).eye);
        }
    }
}

// Documented: a scene without bounds is walked through as the box [-1, 1]^3.
TEST(Walkthrough, EmptySceneGetsThePathOfTheUnitBox)
{
    Scene empty;
    CameraPath path = walkthroughPath(empty.view(), kAspect);
    Aabb unit{glm::vec3(-1.0f), glm::vec3(1.0f)};
    expectValidSmoothPath(path, unit, kWalkthroughFrames);
    EXPECT_EQ(path.frames[0].eye, defaultCamera(unit, kAspect).eye);
}

class CameraPathFileTest : public ::testing::Test {
protected:
    fs::path dir_;
    int files_ = 0;

    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() / fmt::format("tessera-camera-path-{}-{}", getpid(), info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }

    void TearDown() override
    {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    fs::path write(const std::string& text)
    {
        fs::path path = dir_ / fmt::format("path{}.json", files_++);
        std::ofstream(path, std::ios::binary) << text;
        return path;
    }
};

void expectInputError(const fs::path& path, const std::string& fragment, const std::string& what)
{
    try {
        CameraPath path_loaded = loadCameraPath(path);
        ADD_FAILURE() << what << ": loaded " << path_loaded.frames.size() << " frames";
    } catch (const InputError& e) {
        std::string message = e.what();
        EXPECT_EQ(message.rfind(path.string() + ": ", 0), 0u) << what << ": " << message;
        EXPECT_NE(message.find(fragment), std::string::npos) << what << ": " << message;
        EXPECT_EQ(message.find('\n'), std::string::npos) << what << ": " << message;
    }
}

TEST_F(CameraPathFileTest, SaveThenLoadIsBitExact)
{
    Scene scene = test::randomScene(100, 4, 3000.0f);
    CameraPath path = walkthroughPath(scene.view(), kAspect);
    // Floats that a careless writer loses: a denormal, -0, the extremes, ones with long decimals.
    Camera odd;
    odd.eye = {std::numeric_limits<float>::denorm_min(), -0.0f, 1.0e18f};
    odd.target = {0.1f, std::nextafter(1.0f, 2.0f), -1.0e18f};
    odd.up = {1e-30f, 1.0f, 1.0f / 3.0f};
    odd.fov_y_degrees = std::nextafter(180.0f, 0.0f);
    odd.near_plane = std::numeric_limits<float>::min();
    path.frames.push_back(odd);
    fs::path file = dir_ / "walk.json";
    saveCameraPath(path, file);
    CameraPath loaded = loadCameraPath(file);
    ASSERT_EQ(loaded.frames.size(), path.frames.size());
    for (size_t i = 0; i < path.frames.size(); ++i) ASSERT_TRUE(sameCamera(loaded.frames[i], path.frames[i])) << "frame " << i;
    // And saving what was loaded writes the same file.
    fs::path again = dir_ / "again.json";
    saveCameraPath(loaded, again);
    std::ifstream a(file, std::ios::binary), b(again, std::ios::binary);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {}));
}

TEST_F(CameraPathFileTest, NearIsOptional)
{
    fs::path file = write(R"({"format": "tessera-camera-path", "version": 1, "frames": [
        {"position": [0, 2, 10], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 45},
        {"position": [0, 2, 11], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 50, "near": 0.25}]})");
    CameraPath path = loadCameraPath(file);
    ASSERT_EQ(path.frames.size(), 2u);
    EXPECT_EQ(path.frames[0].eye, glm::vec3(0, 2, 10));
    EXPECT_EQ(path.frames[0].fov_y_degrees, 45.0f);
    EXPECT_GT(path.frames[0].near_plane, 0.0f);
    EXPECT_LT(path.frames[0].near_plane, 0.1f);
    EXPECT_EQ(path.frames[1].near_plane, 0.25f);
}

std::string oneFrame(const std::string& frame)
{
    return R"({"format": "tessera-camera-path", "version": 1, "frames": [)"
           R"({"position": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60}, )" +
           frame + "]}";
}

struct BadInput {
    const char* what;
    std::string text;
    const char* fragment;
};

TEST_F(CameraPathFileTest, EveryClassOfBadInputIsAnInputErrorNamingTheFile)
{
    const std::string ok = R"("position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60)";
    std::vector<BadInput> cases = {
        {"empty file", "", "not valid JSON"},
        {"not JSON", "camera path", "not valid JSON"},
        {"truncated", oneFrame("{" + ok + "}").substr(0, 70), "not valid JSON"},
        {"trailing garbage", oneFrame("{" + ok + "}") + " x", "not valid JSON"},
        {"NaN literal", oneFrame(R"({"position": [NaN, 0, 0], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60})"), "not valid JSON"},
        {"not an object", "[1, 2, 3]", "expected a JSON object"},
        {"format missing", R"({"version": 1, "frames": []})", "\"format\" is missing"},
        {"wrong format", R"({"format": "glTF", "version": 1, "frames": []})", "\"format\" is \"glTF\""},
        {"format not a string", R"({"format": 7, "version": 1, "frames": []})", "\"format\" is 7"},
        {"version missing", R"({"format": "tessera-camera-path", "frames": []})", "\"version\" is missing"},
        {"newer version", R"({"format": "tessera-camera-path", "version": 2, "frames": []})", "unsupported version 2"},
        {"version as text", R"({"format": "tessera-camera-path", "version": "1", "frames": []})", "unsupported version"},
        {"unknown top-level field", R"({"format": "tessera-camera-path", "version": 1, "frame": []})", "unknown field \"frame\""},
        {"frames missing", R"({"format": "tessera-camera-path", "version": 1})", "\"frames\" is missing"},
        {"frames not an array", R"({"format": "tessera-camera-path", "version": 1, "frames": {}})", "\"frames\" must be an array"},
        {"zero frames", R"({"format": "tessera-camera-path", "version": 1, "frames": []})", "\"frames\" is empty"},
        {"frame not an object", oneFrame("[1, 2]"), "frame 1: expected an object"},
        {"position missing", oneFrame(R"({"target": [0, 0, 0], "up": [0, 1, 0], "fov": 60})"), "frame 1: \"position\" is missing"},
        {"target missing", oneFrame(R"({"position": [0, 0, 1], "up": [0, 1, 0], "fov": 60})"), "frame 1: \"target\" is missing"},
        {"up missing", oneFrame(R"({"position": [0, 0, 1], "target": [0, 0, 0], "fov": 60})"), "frame 1: \"up\" is missing"},
        {"fov missing", oneFrame(R"({"position": [0, 0, 1], "target": [0, 0, 0], "up": [0, 1, 0]})"), "frame 1: \"fov\" is missing"},
        {"position not an array", oneFrame(R"({"position": 5, "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60})"),
         "frame 1: \"position\" must be an array of 3 numbers"},
        {"position too short", oneFrame(R"({"position": [1, 2], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60})"),
         "\"position\" must be an array of 3 numbers"},
        {"target too long", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0, 1], "up": [0, 1, 0], "fov": 60})"),
         "\"target\" must be an array of 3 numbers"},
        {"up with text", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, "1", 0], "fov": 60})"),
         "\"up\" must be an array of 3 numbers"},
        {"position overflows a float", oneFrame(R"({"position": [1e39, 0, 0], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60})"),
         "number overflow"},
        {"target overflows a double", oneFrame(R"({"position": [1, 0, 0], "target": [0, -1e400, 0], "up": [0, 1, 0], "fov": 60})"),
         "number overflow"},
        {"near overflows", oneFrame("{" + ok + R"(, "near": 1e39})"), "number overflow"},
        {"position == target", oneFrame(R"({"position": [1, 2, 3], "target": [1, 2, 3], "up": [0, 1, 0], "fov": 60})"),
         "frame 1: position and target are the same point"},
        {"too far apart", oneFrame(R"({"position": [3e38, 0, 0], "target": [-3e38, 0, 0], "up": [0, 1, 0], "fov": 60})"),
         "too far apart"},
        {"up zero", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 0, 0], "fov": 60})"), "frame 1: up is zero"},
        {"up parallel", oneFrame(R"({"position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 2, 0], "fov": 60})"),
         "frame 1: up is parallel to the view direction"},
        {"up antiparallel", oneFrame(R"({"position": [0, 0, 5], "target": [0, 0, 0], "up": [0, 0, 1], "fov": 60})"), "parallel"},
        {"fov 190", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 190})"),
         "frame 1: fov 190 is outside (0, 180)"},
        {"fov 180", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 180})"), "fov 180 is outside"},
        {"fov 0", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 0})"), "fov 0 is outside"},
        {"fov negative", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": -5})"), "fov -5 is outside"},
        {"fov as text", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": "60"})"),
         "\"fov\" must be a number"},
        {"fov as bool", oneFrame(R"({"position": [1, 2, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": true})"),
         "\"fov\" must be a number"},
        {"near zero", oneFrame("{" + ok + R"(, "near": 0})"), "frame 1: near 0 is not > 0"},
        {"near negative", oneFrame("{" + ok + R"(, "near": -0.5})"), "near -0.5 is not > 0"},
        {"near null", oneFrame("{" + ok + R"(, "near": null})"), "\"near\" must be a number"},
        {"unknown frame field", oneFrame("{" + ok + R"(, "neer": 0.1})"), "frame 1: unknown field \"neer\""},
        {"newline in a name", R"({"format": "a\nb", "version": 1, "frames": []})", "\"format\" is"},
    };
    for (const BadInput& bad : cases) expectInputError(write(bad.text), bad.fragment, bad.what);
}

TEST_F(CameraPathFileTest, EveryTruncationIsAnInputErrorOrTheWholePath)
{
    Scene scene = test::randomScene(10, 6);
    CameraPath path = walkthroughPath(scene.view(), kAspect, 3);
    fs::path whole = dir_ / "whole.json";
    saveCameraPath(path, whole);
    std::ifstream in(whole, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), {});
    for (size_t size = 0; size < text.size(); ++size) {
        fs::path cut = write(text.substr(0, size));
        try {
            CameraPath loaded = loadCameraPath(cut);
            EXPECT_EQ(text.find_first_not_of(" \n", size), std::string::npos) << "a cut at " << size << " loaded";
            EXPECT_EQ(loaded.frames.size(), path.frames.size());
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()).rfind(cut.string() + ": ", 0), 0u) << e.what();
        }
        fs::remove(cut);
    }
}

TEST_F(CameraPathFileTest, UnreadableFilesAreCleanErrors)
{
    expectInputError(dir_ / "missing.json", "cannot read file", "missing file");
    expectInputError(dir_, "is a directory", "directory");
    fs::path fifo = dir_ / "fifo.json";
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    expectInputError(fifo, "is not a regular file", "FIFO");  // must not block
}

TEST_F(CameraPathFileTest, UnwritableFilesAreCleanErrors)
{
    CameraPath path;
    path.frames.push_back(Camera{});
    fs::path fifo = dir_ / "fifo.json";
    ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
    for (const fs::path& file : {dir_ / "no-such-dir" / "path.json", dir_, fifo}) {
        try {
            saveCameraPath(path, file);
            ADD_FAILURE() << file << " was written";
        } catch (const InputError& e) {
            EXPECT_EQ(std::string(e.what()).rfind(file.string() + ": cannot write", 0), 0u) << e.what();
        }
    }
}

}  // namespace
}  // namespace tessera
