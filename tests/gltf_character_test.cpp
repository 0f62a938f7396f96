// The glTF character loader: characters written by the tests (good and broken, skinned by the
// functions of crowd/animation.h against hand-computed positions), the committed assimp
// conversion in tests/data/characters, and assimp's simple_skin sample where Debian's
// assimp-testmodels package is installed.
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "crowd/animation.h"
#include "crowd/character.h"
#include "loaders/gltf_character.h"
#include "util/error.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kSamples = "/usr/share/assimp/models";
const fs::path kCharacters = fs::path(TESSERA_TEST_DATA) / "characters";

constexpr int kUnsignedByte = 5121;
constexpr int kShort = 5122;
constexpr int kUnsignedShort = 5123;
constexpr int kFloat = 5126;
constexpr float kHalfSqrt2 = 0.70710678f;

// ---- writing test files ----------------------------------------------------------------------

std::string base64(const std::vector<unsigned char>& data)
{
    static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < data.size(); i += 3) {
        uint32_t chunk = uint32_t{data[i]} << 16;
        if (i + 1 < data.size()) chunk |= uint32_t{data[i + 1]} << 8;
        if (i + 2 < data.size()) chunk |= data[i + 2];
        for (int k = 0; k < 4; ++k) out += size_t(k) <= (data.size() - i) ? kAlphabet[(chunk >> (18 - 6 * k)) & 63] : '=';
    }
    return out;
}

// A glTF file's JSON and its one buffer, each accessor's data in a bufferView of its own.
struct GltfFile {
    Json json = Json::parse(R"({"asset": {"version": "2.0"}, "bufferViews": [], "accessors": [], "buffers": [{}]})");
    std::vector<unsigned char> bin;

    template <typename T>
    int accessor(const std::vector<T>& values, const char* type, int component_type, bool normalized = false)
    {
        size_t components = std::string(type) == "SCALAR" ? 1 : std::string(type) == "MAT4" ? 16 : size_t(type[3] - '0');
        size_t offset = bin.size();
        bin.resize(offset + values.size() * sizeof(T));
        if (!values.empty()) std::memcpy(bin.data() + offset, values.data(), values.size() * sizeof(T));
        while (bin.size() % 4 != 0) bin.push_back(0);
        json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", values.size() * sizeof(T)}});
        Json a = {{"bufferView", json["bufferViews"].size() - 1}, {"componentType", component_type},
                  {"count", values.size() / components}, {"type", type}};
        if (normalized) a["normalized"] = true;
        json["accessors"].push_back(a);
        return int(json["accessors"].size() - 1);
    }
};

template <typename T, size_t N>
std::vector<T> flat(const std::vector<std::array<T, N>>& items)
{
    std::vector<T> out;
    for (const auto& item : items) out.insert(out.end(), item.begin(), item.end());
    return out;
}

std::vector<float> flat(const std::vector<glm::vec3>& items)
{
    std::vector<float> out;
    for (const glm::vec3& v : items) out.insert(out.end(), {v.x, v.y, v.z});
    return out;
}

std::vector<float> flat(const std::vector<glm::vec2>& items)
{
    std::vector<float> out;
    for (const glm::vec2& v : items) out.insert(out.end(), {v.x, v.y});
    return out;
}

// A primitive of the test character. Joints are numbered as the loader should number them
// (0 hip, 1 knee, 2... the extra joints); the writer turns them into positions in the skin's
// joints array.
struct TestMesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;    // empty: none
    std::vector<glm::vec2> texcoords;  // empty: none
    std::vector<std::array<uint16_t, 4>> joints0;
    std::vector<std::array<float, 4>> weights0;
    std::vector<std::array<uint16_t, 4>> joints1;  // empty: one weight set
    std::vector<std::array<float, 4>> weights1;
    std::vector<uint16_t> indices;  // empty: not indexed
};

// A unit-wide quad two high standing at x = 10: v0 (10,0,0) on the hip, v1 (11,0,0) half hip
// half knee, v2 (11,2,0) and v3 (10,2,0) on the knee.
TestMesh quad()
{
    TestMesh m;
    m.positions = {{10, 0, 0}, {11, 0, 0}, {11, 2, 0}, {10, 2, 0}};
    m.normals.assign(4, glm::vec3(0, 0, 1));
    m.texcoords = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    m.joints0 = {{0, 0, 0, 0}, {0, 1, 0, 0}, {1, 0, 0, 0}, {1, 0, 0, 0}};
    m.weights0 = {{1, 0, 0, 0}, {0.5f, 0.5f, 0, 0}, {1, 0, 0, 0}, {1, 0, 0, 0}};
    m.indices = {0, 1, 2, 0, 2, 3};
    return m;
}

struct Options {
    std::vector<TestMesh> primitives = {quad()};
    bool children_first = false;  // the skin lists its joints children first
    bool inverse_binds = true;
    bool animations = true;
    bool quantized_skin = false;  // unsigned byte joints and normalized weights
    size_t extra_joints = 0;      // joints 2, 3, ...: children of the hip, 0.5 above it, "extra 0", ...
};

// The test character. Nodes: 0 "armature" at (10, 0, 0) above the skeleton, 1 "hip" (joint
// 0) at its origin, 2 "knee" (joint 1) 1 above the hip, 3 "body" with the mesh and the skin
// (and a transform the loader ignores), 4... the extra joints. Animations (when asked for):
//   0 "linear": the knee's translation, LINEAR, (0,1,0) at 0 s to (0,3,0) at 2 s;
//   1 "step": the hip's rotation, STEP, identity at 0 s, 90 degrees about +z at 1 s, identity at 2 s;
//   2 "cubic": the knee's scale, CUBICSPLINE, 1 at 0 s (out-tangent 1) to 3 at 2 s (tangents 0);
//   3 (no name): the hip's rotation, LINEAR, as normalized shorts, identity to 90 degrees about +z over 2 s.
GltfFile characterFile(const Options& o)
{
    GltfFile f;
    Json& j = f.json;
    size_t joints = 2 + o.extra_joints;
    std::vector<size_t> joint_of_slot(joints);
    std::iota(joint_of_slot.begin(), joint_of_slot.end(), size_t{0});
    if (o.children_first) std::reverse(joint_of_slot.begin(), joint_of_slot.end());
    std::vector<uint16_t> slot_of_joint(joints);
    for (size_t s = 0; s < joints; ++s) slot_of_joint[joint_of_slot[s]] = uint16_t(s);
    auto nodeOf = [](size_t joint) { return joint < 2 ? int(joint) + 1 : int(joint) + 2; };
    auto bindPosition = [](size_t joint) { return glm::vec3(10, joint == 0 ? 0.0f : joint == 1 ? 1.0f : 0.5f, 0); };

    j["scene"] = 0;
    j["scenes"] = Json::array({{{"nodes", {0, 3}}}});
    j["nodes"] = Json::array({{{"name", "armature"}, {"translation", {10, 0, 0}}, {"children", {1}}},
                              {{"name", "hip"}, {"children", {2}}},
                              {{"name", "knee"}, {"translation", {0, 1, 0}}},
                              {{"name", "body"}, {"mesh", 0}, {"skin", 0}, {"translation", {100, 0, 0}}}});
    for (size_t e = 0; e < o.extra_joints; ++e) {
        j["nodes"][1]["children"].push_back(4 + e);
        j["nodes"].push_back({{"name", fmt::format("extra {}", e)}, {"translation", {0, 0.5, 0}}});
    }
    j["materials"] = Json::array({{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 0.5, 0, 1}}}}}});

    Json primitives = Json::array();
    for (const TestMesh& m : o.primitives) {
        auto slots = [&](std::vector<std::array<uint16_t, 4>> by_joint) {
            for (auto& v : by_joint)
                for (uint16_t& joint : v) joint = joint < joints ? slot_of_joint[joint] : joint;
            return by_joint;
        };
        auto skinAccessors = [&](const auto& joint_sets, const auto& weight_sets, Json& attributes, int set) {
            std::vector<uint16_t> joint_values = flat(slots(joint_sets));
            std::vector<float> weight_values = flat(weight_sets);
            if (o.quantized_skin) {
                std::vector<uint8_t> j8;
                std::vector<uint8_t> w8;
                for (uint16_t joint : joint_values) j8.push_back(uint8_t(joint));
                for (float w : weight_values) w8.push_back(uint8_t(std::lround(w * 255.0f)));
                attributes[fmt::format("JOINTS_{}", set)] = f.accessor(j8, "VEC4", kUnsignedByte);
                attributes[fmt::format("WEIGHTS_{}", set)] = f.accessor(w8, "VEC4", kUnsignedByte, true);
            } else {
                attributes[fmt::format("JOINTS_{}", set)] = f.accessor(joint_values, "VEC4", kUnsignedShort);
                attributes[fmt::format("WEIGHTS_{}", set)] = f.accessor(weight_values, "VEC4", kFloat);
            }
        };
        Json attributes = {{"POSITION", f.accessor(flat(m.positions), "VEC3", kFloat)}};
        if (!m.normals.empty()) attributes["NORMAL"] = f.accessor(flat(m.normals), "VEC3", kFloat);
        if (!m.texcoords.empty()) attributes["TEXCOORD_0"] = f.accessor(flat(m.texcoords), "VEC2", kFloat);
        skinAccessors(m.joints0, m.weights0, attributes, 0);
        if (!m.joints1.empty()) skinAccessors(m.joints1, m.weights1, attributes, 1);
        Json primitive = {{"attributes", attributes}, {"material", 0}};
        if (!m.indices.empty()) primitive["indices"] = f.accessor(m.indices, "SCALAR", kUnsignedShort);
        primitives.push_back(primitive);
    }
    j["meshes"] = Json::array({{{"primitives", primitives}}});

    Json skin = {{"joints", Json::array()}};
    std::vector<float> inverse_binds;
    for (size_t s = 0; s < joints; ++s) {
        skin["joints"].push_back(nodeOf(joint_of_slot[s]));
        glm::mat4 m = glm::translate(glm::mat4(1.0f), -bindPosition(joint_of_slot[s]));
        for (int c = 0; c < 4; ++c)
            for (int r = 0; r < 4; ++r) inverse_binds.push_back(m[c][r]);
    }
    if (o.inverse_binds) skin["inverseBindMatrices"] = f.accessor(inverse_binds, "MAT4", kFloat);
    j["skins"] = Json::array({skin});

    if (!o.animations) return f;
    auto animation = [&](const char* name, int node, const char* path, const char* interpolation, int input, int output) {
        Json a = {{"channels", {{{"sampler", 0}, {"target", {{"node", node}, {"path", path}}}}}},
                  {"samplers", {{{"input", input}, {"output", output}, {"interpolation", interpolation}}}}};
        if (name) a["name"] = name;
        j["animations"].push_back(a);
    };
    int two_keys = f.accessor(std::vector<float>{0, 2}, "SCALAR", kFloat);
    int three_keys = f.accessor(std::vector<float>{0, 1, 2}, "SCALAR", kFloat);
    animation("linear", 2, "translation", "LINEAR", two_keys, f.accessor(std::vector<float>{0, 1, 0, 0, 3, 0}, "VEC3", kFloat));
    animation("step", 1, "rotation", "STEP", three_keys,
              f.accessor(std::vector<float>{0, 0, 0, 1, 0, 0, kHalfSqrt2, kHalfSqrt2, 0, 0, 0, 1}, "VEC4", kFloat));
    animation("cubic", 2, "scale", "CUBICSPLINE", two_keys,
              f.accessor(std::vector<float>{0, 0, 0, 1, 1, 1, 1, 1, 1, 0, 0, 0, 3, 3, 3, 0, 0, 0}, "VEC3", kFloat));
    animation(nullptr, 1, "rotation", "LINEAR", two_keys,
              f.accessor(std::vector<int16_t>{0, 0, 0, 32767, 0, 0, 23170, 23170}, "VEC4", kShort, true));
    return f;
}

std::vector<unsigned char> glbBytes(const Json& json, const std::vector<unsigned char>& bin)
{
    std::string text = json.dump();
    while (text.size() % 4 != 0) text += ' ';
    std::vector<unsigned char> out;
    auto u32 = [&](size_t v) {
        for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
    };
    u32(0x46546C67);
    u32(2);
    u32(12 + 8 + text.size() + 8 + bin.size());
    u32(text.size());
    u32(0x4E4F534A);
    out.insert(out.end(), text.begin(), text.end());
    u32(bin.size());
    u32(0x004E4942);
    out.insert(out.end(), bin.begin(), bin.end());
    return out;
}

void writeBytes(const fs::path& path, const void* data, size_t size)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    ASSERT_TRUE(out.good()) << path;
}

// Collects the formatted messages logged while it lives.
class LogCapture {
public:
    LogCapture() : sink_(std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(64)), previous_(spdlog::default_logger())
    {
        spdlog::set_default_logger(std::make_shared<spdlog::logger>("capture", sink_));
    }
    ~LogCapture() { spdlog::set_default_logger(previous_); }
    LogCapture(const LogCapture&) = delete;
    LogCapture& operator=(const LogCapture&) = delete;

    std::vector<std::string> warnings() const
    {
        std::vector<std::string> out;
        for (const std::string& line : sink_->last_formatted()) {
            if (line.find("[warning]") != std::string::npos) out.push_back(line);
        }
        return out;
    }

private:
    std::shared_ptr<spdlog::sinks::ringbuffer_sink_mt> sink_;
    std::shared_ptr<spdlog::logger> previous_;
};

class GltfCharacterTest : public ::testing::Test {
protected:
    fs::path dir_;
    int files_ = 0;

    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() / fmt::format("tessera-gltf-character-{}-{}", getpid(), info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
    }

    void TearDown() override
    {
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    fs::path nextPath(const char* extension) { return dir_ / fmt::format("character{}{}", files_++, extension); }

    // .gltf with the buffer as a base64 data: URI.
    fs::path writeEmbedded(const GltfFile& f)
    {
        Json json = f.json;
        json["buffers"][0] = {{"uri", "data:application/octet-stream;base64," + base64(f.bin)}, {"byteLength", f.bin.size()}};
        return writeText(json.dump());
    }

    fs::path writeText(const std::string& text)
    {
        fs::path path = nextPath(".gltf");
        writeBytes(path, text.data(), text.size());
        return path;
    }

    // .gltf with the buffer in a .bin beside it.
    fs::path writeExternal(const GltfFile& f)
    {
        fs::path path = nextPath(".gltf");
        fs::path bin = fs::path(path).replace_extension(".bin");
        Json json = f.json;
        json["buffers"][0] = {{"uri", bin.filename().string()}, {"byteLength", f.bin.size()}};
        std::string text = json.dump(2);
        writeBytes(path, text.data(), text.size());
        writeBytes(bin, f.bin.data(), f.bin.size());
        return path;
    }

    fs::path writeGlb(const GltfFile& f)
    {
        Json json = f.json;
        json["buffers"][0] = {{"byteLength", f.bin.size()}};
        return writeBinary(glbBytes(json, f.bin));
    }

    fs::path writeBinary(const std::vector<unsigned char>& bytes)
    {
        fs::path path = nextPath(".glb");
        writeBytes(path, bytes.data(), bytes.size());
        return path;
    }

    Character load(const Options& o = {}) { return loadGltfCharacter(writeEmbedded(characterFile(o))); }
};

// ---- checks ------------------------------------------------------------------------------------

// The error is an InputError on one line that names the file and contains `fragment`.
void expectInputError(const fs::path& path, const std::string& fragment)
{
    try {
        Character c = loadGltfCharacter(path);
        ADD_FAILURE() << path << " loaded: " << c.vertices.size() << " vertices, " << c.joints.size() << " joints";
    } catch (const InputError& e) {
        std::string message = e.what();
        EXPECT_NE(message.find(path.string()), std::string::npos) << message;
        EXPECT_EQ(message.find('\n'), std::string::npos) << message;
        EXPECT_EQ(message.find('\r'), std::string::npos) << message;
        EXPECT_NE(message.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in: " << message;
    }
}

// Loading either succeeds or throws a one-line InputError naming the file.
void expectLoadsOrInputError(const fs::path& path)
{
    try {
        loadGltfCharacter(path);
    } catch (const InputError& e) {
        std::string message = e.what();
        ASSERT_NE(message.find(path.string()), std::string::npos) << message;
        ASSERT_EQ(message.find('\n'), std::string::npos) << message;
    }
}

// Every vertex of `c` skinned by animation `animation` at `time`.
std::vector<glm::vec3> skinned(const Character& c, uint32_t animation, float time)
{
    std::vector<JointPose> pose;
    std::vector<glm::mat4> matrices;
    evaluatePose(c, animation, time, pose);
    skinningMatrices(c, pose, matrices);
    std::vector<glm::vec3> out;
    for (size_t v = 0; v < c.vertices.size(); ++v) out.push_back(skinVertex(c.vertices[v], c.skin[v], matrices).position);
    return out;
}

void expectNear(glm::vec3 got, glm::vec3 expected, float tolerance, const std::string& what)
{
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[a], expected[a], tolerance) << what << " axis " << a;
}

// The quad's skinned vertices (in file order: the quad has no duplicates).
void expectQuad(const Character& c, uint32_t animation, float time, const std::array<glm::vec3, 4>& expected,
                float tolerance = 1e-5f)
{
    std::vector<glm::vec3> got = skinned(c, animation, time);
    ASSERT_EQ(got.size(), 4u);
    for (size_t v = 0; v < 4; ++v) expectNear(got[v], expected[v], tolerance, fmt::format("animation {} t={} vertex {}", animation, time, v));
}

uint32_t chartCount(const Character& c)
{
    uint32_t count = 0;
    for (uint32_t chart : c.chart) count = std::max(count, chart + 1);
    return count;
}

// ---- skeleton, mesh and animations --------------------------------------------------------------

TEST_F(GltfCharacterTest, LoadsSkeletonMeshAndMaterial)
{
    fs::path path = writeEmbedded(characterFile({}));
    Character c = loadGltfCharacter(path);
    EXPECT_EQ(c.name, path.stem().string());
    EXPECT_EQ(c.walk_speed, 0.0f);
    EXPECT_EQ(c.color, packColor(1.0f, 0.5f, 0.0f, 1.0f));
    ASSERT_EQ(c.joints.size(), 2u);
    EXPECT_EQ(c.joints[0].name, "hip");
    EXPECT_EQ(c.joints[1].name, "knee");
    EXPECT_EQ(c.joints[0].parent, -1);
    EXPECT_EQ(c.joints[1].parent, 0);
    // The armature above the skeleton is the root's root_parent; the knee's rest is its TRS.
    EXPECT_EQ(c.joints[0].root_parent, glm::translate(glm::mat4(1.0f), glm::vec3(10, 0, 0)));
    EXPECT_EQ(c.joints[1].rest.translation, glm::vec3(0, 1, 0));
    EXPECT_EQ(c.joints[1].inverse_bind, glm::translate(glm::mat4(1.0f), glm::vec3(-10, -1, 0)));
    // Vertices in mesh space: the body node's own translation is ignored.
    ASSERT_EQ(c.vertices.size(), 4u);
    EXPECT_EQ(c.vertices[2].position, glm::vec3(11, 2, 0));
    EXPECT_EQ(c.vertices[2].normal, glm::vec3(0, 0, 1));
    EXPECT_EQ(c.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
    EXPECT_EQ(c.chart, (std::vector<uint32_t>{0, 0, 0, 0}));
    EXPECT_EQ(c.skin[1].joints[0], 0);
    EXPECT_EQ(c.skin[1].joints[1], 1);
    EXPECT_FLOAT_EQ(c.skin[1].weights[0], 0.5f);
    EXPECT_FLOAT_EQ(c.skin[1].weights[1], 0.5f);
    EXPECT_EQ(c.skin[2].joints[0], 1);
    EXPECT_EQ(c.skin[2].weights[0], 1.0f);
    EXPECT_EQ(c.skin[2].weights[1], 0.0f);
    // The bind pose skins to the mesh as it is.
    std::vector<JointPose> rest;
    for (const Joint& joint : c.joints) rest.push_back(joint.rest);
    std::vector<glm::mat4> matrices;
    skinningMatrices(c, rest, matrices);
    for (size_t v = 0; v < 4; ++v) expectNear(skinVertex(c.vertices[v], c.skin[v], matrices).position, c.vertices[v].position, 1e-6f, "bind");
}

TEST_F(GltfCharacterTest, SeveralAnimationsKeepTheirNamesAndDurations)
{
    Character c = load();
    ASSERT_EQ(c.animations.size(), 4u);
    EXPECT_EQ(c.animations[0].name, "linear");
    EXPECT_EQ(c.animations[1].name, "step");
    EXPECT_EQ(c.animations[2].name, "cubic");
    EXPECT_EQ(c.animations[3].name, "animation 3");
    for (const Animation& a : c.animations) {
        EXPECT_EQ(a.duration, 2.0f) << a.name;
        EXPECT_EQ(a.channels.size(), 1u) << a.name;
    }
}

TEST_F(GltfCharacterTest, LinearTranslation)
{
    Character c = load();
    const AnimationChannel& ch = c.animations[0].channels.at(0);
    EXPECT_EQ(ch.joint, 1u);
    EXPECT_EQ(ch.path, ChannelPath::Translation);
    EXPECT_EQ(ch.interpolation, Interpolation::Linear);
    EXPECT_EQ(ch.times, (std::vector<float>{0, 2}));
    ASSERT_EQ(ch.values.size(), 2u);
    EXPECT_EQ(glm::vec3(ch.values[1]), glm::vec3(0, 3, 0));
    // At 1 s the knee is 2 above the hip, 1 above its bind: v1 follows it half.
    expectQuad(c, 0, 1.0f, {glm::vec3(10, 0, 0), glm::vec3(11, 0.5f, 0), glm::vec3(11, 3, 0), glm::vec3(10, 3, 0)});
}

TEST_F(GltfCharacterTest, StepRotation)
{
    Character c = load();
    const AnimationChannel& ch = c.animations[1].channels.at(0);
    EXPECT_EQ(ch.joint, 0u);
    EXPECT_EQ(ch.path, ChannelPath::Rotation);
    EXPECT_EQ(ch.interpolation, Interpolation::Step);
    EXPECT_EQ(ch.times, (std::vector<float>{0, 1, 2}));
    ASSERT_EQ(ch.values.size(), 3u);
    EXPECT_NEAR(ch.values[1].z, kHalfSqrt2, 1e-6f);
    EXPECT_NEAR(ch.values[1].w, kHalfSqrt2, 1e-6f);
    // 0.5 s holds the first key (identity); 1.5 s the second: 90 degrees about +z at the hip (10, 0, 0).
    expectQuad(c, 1, 0.5f, {glm::vec3(10, 0, 0), glm::vec3(11, 0, 0), glm::vec3(11, 2, 0), glm::vec3(10, 2, 0)});
    expectQuad(c, 1, 1.5f, {glm::vec3(10, 0, 0), glm::vec3(10, 1, 0), glm::vec3(8, 1, 0), glm::vec3(8, 0, 0)});
}

TEST_F(GltfCharacterTest, CubicSplineScale)
{
    Character c = load();
    const AnimationChannel& ch = c.animations[2].channels.at(0);
    EXPECT_EQ(ch.joint, 1u);
    EXPECT_EQ(ch.path, ChannelPath::Scale);
    EXPECT_EQ(ch.interpolation, Interpolation::CubicSpline);
    ASSERT_EQ(ch.values.size(), 6u);  // in-tangent, value, out-tangent per key
    EXPECT_EQ(glm::vec3(ch.values[1]), glm::vec3(1));
    EXPECT_EQ(glm::vec3(ch.values[2]), glm::vec3(1));
    EXPECT_EQ(glm::vec3(ch.values[4]), glm::vec3(3));
    // Hermite over dt = 2 with p0 = 1, m0 = 1 * 2, p1 = 3, m1 = 0: at u = 1/4 it is
    // 0.84375 + 0.140625 * 2 + 0.15625 * 3 = 1.59375; at u = 1/2, 0.5 + 0.125 * 2 + 0.5 * 3 = 2.25.
    EXPECT_NEAR(sampleChannel(ch, 0.5f).x, 1.59375f, 1e-5f);
    EXPECT_NEAR(sampleChannel(ch, 1.0f).y, 2.25f, 1e-5f);
    // Scaled by 2.25 about the knee (10, 1, 0); v1 half of it.
    expectQuad(c, 2, 1.0f, {glm::vec3(10, 0, 0), glm::vec3(11.625f, -0.625f, 0), glm::vec3(12.25f, 3.25f, 0), glm::vec3(10, 3.25f, 0)});
}

TEST_F(GltfCharacterTest, NormalizedShortRotations)
{
    Character c = load();
    const AnimationChannel& ch = c.animations[3].channels.at(0);
    EXPECT_EQ(ch.interpolation, Interpolation::Linear);
    ASSERT_EQ(ch.values.size(), 2u);
    EXPECT_EQ(ch.values[0], glm::vec4(0, 0, 0, 1));
    EXPECT_NEAR(ch.values[1].z, kHalfSqrt2, 1e-6f);  // 23170 / 32767, made unit length
    // Halfway: 45 degrees about the hip.
    float h = kHalfSqrt2;
    expectQuad(c, 3, 1.0f, {glm::vec3(10, 0, 0), glm::vec3(10 + h, h, 0), glm::vec3(10 + h - 2 * h, h + 2 * h, 0), glm::vec3(10 - 2 * h, 2 * h, 0)},
               1e-4f);
}

TEST_F(GltfCharacterTest, GltfWithBinAndGlbLoadTheSame)
{
    GltfFile f = characterFile({});
    Character embedded = loadGltfCharacter(writeEmbedded(f));
    for (const fs::path& path : {writeExternal(f), writeGlb(f)}) {
        Character c = loadGltfCharacter(path);
        EXPECT_EQ(c.indices, embedded.indices) << path;
        ASSERT_EQ(c.vertices.size(), embedded.vertices.size()) << path;
        ASSERT_EQ(c.animations.size(), embedded.animations.size()) << path;
        for (uint32_t a = 0; a < c.animations.size(); ++a) {
            std::vector<glm::vec3> got = skinned(c, a, 1.3f), expected = skinned(embedded, a, 1.3f);
            for (size_t v = 0; v < got.size(); ++v) EXPECT_EQ(got[v], expected[v]) << path << " animation " << a << " vertex " << v;
        }
    }
}

TEST_F(GltfCharacterTest, AbsentInverseBindMatricesAreIdentity)
{
    Options o;
    o.inverse_binds = false;
    Character c = load(o);
    for (const Joint& joint : c.joints) EXPECT_EQ(joint.inverse_bind, glm::mat4(1.0f)) << joint.name;
    // Without them the bind pose moves the mesh by the joints' globals: v0 (hip at x 10) to x 20.
    std::vector<glm::vec3> got = skinned(c, 1, 0.0f);
    expectNear(got[0], glm::vec3(20, 0, 0), 1e-5f, "v0");
    expectNear(got[2], glm::vec3(21, 3, 0), 1e-5f, "v2");
}

TEST_F(GltfCharacterTest, ChildrenFirstJointsAreReorderedParentsFirst)
{
    Options o;
    o.children_first = true;
    o.extra_joints = 2;
    Character reordered = load(o);
    o.children_first = false;
    Character plain = load(o);
    ASSERT_EQ(reordered.joints.size(), 4u);
    for (size_t j = 0; j < reordered.joints.size(); ++j) EXPECT_LT(reordered.joints[j].parent, int32_t(j)) << j;
    EXPECT_EQ(reordered.joints[0].name, "hip");
    EXPECT_EQ(reordered.joints[0].root_parent, glm::translate(glm::mat4(1.0f), glm::vec3(10, 0, 0)));
    // Vertices' joints follow their joints.
    for (size_t v = 0; v < reordered.vertices.size(); ++v) {
        for (uint32_t k = 0; k < kMaxJointInfluences; ++k) {
            if (reordered.skin[v].weights[k] == 0.0f) continue;
            EXPECT_EQ(reordered.joints[reordered.skin[v].joints[k]].name, plain.joints[plain.skin[v].joints[k]].name) << v;
        }
    }
    ASSERT_EQ(reordered.animations.size(), plain.animations.size());
    for (uint32_t a = 0; a < plain.animations.size(); ++a) {
        for (float t : {0.25f, 1.0f, 1.5f}) {
            std::vector<glm::vec3> got = skinned(reordered, a, t), expected = skinned(plain, a, t);
            for (size_t v = 0; v < got.size(); ++v) expectNear(got[v], expected[v], 1e-5f, fmt::format("animation {} t={} vertex {}", a, t, v));
        }
    }
}

TEST_F(GltfCharacterTest, TwoWeightSetsKeepTheFourLargest)
{
    Options o;
    o.extra_joints = 3;
    TestMesh& m = o.primitives[0];
    m.joints0[0] = {0, 1, 2, 3};
    m.weights0[0] = {0.1f, 0.3f, 0.05f, 0.15f};
    m.joints1.assign(4, {0, 0, 0, 0});
    m.weights1.assign(4, {0, 0, 0, 0});
    m.joints1[0] = {4, 0, 0, 0};
    m.weights1[0] = {0.4f, 0, 0, 0};
    for (bool children_first : {false, true}) {
        o.children_first = children_first;
        LogCapture log;
        Character c = load(o);
        // extra 2 0.4, knee 0.3, extra 1 0.15, hip 0.1 of the 0.95 kept; extra 0's 0.05 dropped.
        const SkinWeights& s = c.skin[0];
        const char* names[] = {"extra 2", "knee", "extra 1", "hip"};
        float weights[] = {0.4f, 0.3f, 0.15f, 0.1f};
        for (size_t k = 0; k < 4; ++k) {
            EXPECT_EQ(c.joints[s.joints[k]].name, names[k]) << k;
            EXPECT_NEAR(s.weights[k], weights[k] / 0.95f, 1e-6f) << k;
        }
        EXPECT_TRUE(log.warnings().empty()) << log.warnings().front();  // the weights did sum to one
    }
}

TEST_F(GltfCharacterTest, WeightsNotSummingToOneAreNormalisedWithOneWarning)
{
    Options o;
    o.primitives[0].weights0[0] = {0.5f, 0.2f, 0, 0};
    o.primitives[0].joints0[0] = {0, 1, 0, 0};
    o.primitives[0].weights0[2] = {0.9f, 0, 0, 0};
    LogCapture log;
    Character c = load(o);
    EXPECT_NEAR(c.skin[0].weights[0], 0.5f / 0.7f, 1e-6f);
    EXPECT_NEAR(c.skin[0].weights[1], 0.2f / 0.7f, 1e-6f);
    EXPECT_EQ(c.skin[2].weights[0], 1.0f);
    std::vector<std::string> warnings = log.warnings();
    ASSERT_EQ(warnings.size(), 1u);
    EXPECT_NE(warnings[0].find("2 vertices"), std::string::npos) << warnings[0];
}

TEST_F(GltfCharacterTest, QuantizedJointsAndWeights)
{
    Options o;
    o.quantized_skin = true;
    LogCapture log;
    Character c = load(o);
    // 0.5 rounds to 128 / 255 twice: within the rounding of bytes, so normalised without a word.
    EXPECT_FLOAT_EQ(c.skin[1].weights[0], 0.5f);
    EXPECT_FLOAT_EQ(c.skin[1].weights[1], 0.5f);
    EXPECT_EQ(c.skin[1].joints[1], 1);
    EXPECT_TRUE(log.warnings().empty());
}

TEST_F(GltfCharacterTest, UvSeamVerticesStayTwoAndExactDuplicatesMerge)
{
    TestMesh m;
    // Left quad v0-v3 and right quad v4 v6 v7 v5: v4, v5 have v1's and v2's positions and
    // normals but other texture coordinates. v8 is v0 exactly; v9 is used by nothing.
    m.positions = {{10, 0, 0}, {11, 0, 0}, {11, 2, 0}, {10, 2, 0}, {11, 0, 0}, {11, 2, 0}, {12, 0, 0}, {12, 2, 0}, {10, 0, 0}, {50, 50, 50}};
    m.normals.assign(10, glm::vec3(0, 0, 1));
    m.texcoords = {{0, 0}, {0.5f, 0}, {0.5f, 1}, {0, 1}, {0.6f, 0}, {0.6f, 1}, {1, 0}, {1, 1}, {0, 0}, {0, 0}};
    m.joints0.assign(10, {0, 0, 0, 0});
    m.weights0.assign(10, {1, 0, 0, 0});
    m.indices = {0, 1, 2, 8, 2, 3, 4, 6, 7, 4, 7, 5};
    Options o;
    o.primitives = {m};
    Character c = load(o);
    ASSERT_EQ(c.vertices.size(), 8u);
    ASSERT_EQ(c.indices.size(), 12u);
    EXPECT_EQ(c.indices[3], c.indices[0]);  // v8 merged into v0
    uint32_t v1 = c.indices[1], v4 = c.indices[6];
    EXPECT_NE(v1, v4);
    EXPECT_EQ(c.vertices[v1].position, c.vertices[v4].position);
    EXPECT_EQ(c.vertices[v1].normal, c.vertices[v4].normal);
    // The seam splits the charts: each quad is one.
    EXPECT_EQ(chartCount(c), 2u);
    EXPECT_EQ(c.chart[c.indices[0]], 0u);
    EXPECT_EQ(c.chart[v4], 1u);
}

TEST_F(GltfCharacterTest, PrimitivesAreChartBoundaries)
{
    Options o;
    o.primitives = {quad(), quad()};
    Character c = load(o);
    EXPECT_EQ(c.vertices.size(), 8u);  // the same tuples, but never merged across primitives
    EXPECT_EQ(c.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7}));
    EXPECT_EQ(c.chart, (std::vector<uint32_t>{0, 0, 0, 0, 1, 1, 1, 1}));
}

TEST_F(GltfCharacterTest, MissingNormalsAreSmoothAcrossSeams)
{
    TestMesh m;
    // Two quads meeting at x = 11, the right one tilted, the seam split by texture coordinates.
    m.positions = {{10, 0, 0}, {11, 0, 0}, {11, 2, 0}, {10, 2, 0}, {11, 0, 0}, {11, 2, 0}, {12, 0, -1}, {12, 2, -1}};
    m.texcoords = {{0, 0}, {0.5f, 0}, {0.5f, 1}, {0, 1}, {0.6f, 0}, {0.6f, 1}, {1, 0}, {1, 1}};
    m.joints0.assign(8, {0, 0, 0, 0});
    m.weights0.assign(8, {1, 0, 0, 0});
    m.indices = {0, 1, 2, 0, 2, 3, 4, 6, 7, 4, 7, 5};
    Options o;
    o.primitives = {m};
    Character c = load(o);
    ASSERT_EQ(c.vertices.size(), 8u);
    for (const Vertex& v : c.vertices) EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5f);
    expectNear(c.vertices[0].normal, glm::vec3(0, 0, 1), 1e-6f, "flat side");
    expectNear(c.vertices[6].normal, glm::normalize(glm::vec3(1, 0, 1)), 1e-5f, "tilted side");
    // The seam's two sides share one normal, between the faces'.
    expectNear(c.vertices[1].normal, c.vertices[4].normal, 1e-6f, "seam");
    EXPECT_GT(c.vertices[1].normal.x, 0.1f);
    EXPECT_GT(c.vertices[1].normal.z, 0.5f);
}

TEST_F(GltfCharacterTest, NonIndexedTrianglesAndNoTexcoords)
{
    TestMesh m = quad();
    m.texcoords.clear();
    m.indices.clear();
    m.positions = {{10, 0, 0}, {11, 0, 0}, {11, 2, 0}, {10, 0, 0}, {11, 2, 0}, {10, 2, 0}};
    m.normals.assign(6, glm::vec3(0, 0, 1));
    m.joints0 = {{0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {1, 0, 0, 0}};
    m.weights0.assign(6, {1, 0, 0, 0});
    Options o;
    o.primitives = {m};
    Character c = load(o);
    EXPECT_EQ(c.vertices.size(), 4u);  // the shared corners are exact duplicates
    EXPECT_EQ(c.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
    EXPECT_EQ(chartCount(c), 1u);
}

TEST_F(GltfCharacterTest, StripsBecomeTrianglesPointsAreSkipped)
{
    GltfFile f = characterFile({});
    Json strip = f.json["meshes"][0]["primitives"][0];
    strip["mode"] = 5;  // TRIANGLE_STRIP 0 1 3 2: triangles (0 1 3) and (3 1 2)
    strip["indices"] = f.accessor(std::vector<uint16_t>{0, 1, 3, 2}, "SCALAR", kUnsignedShort);
    Json points = strip;
    points["mode"] = 0;
    f.json["meshes"][0]["primitives"] = {points, strip};
    LogCapture log;
    Character c = loadGltfCharacter(writeEmbedded(f));
    EXPECT_EQ(c.indices, (std::vector<uint32_t>{0, 1, 3, 3, 1, 2}));
    EXPECT_EQ(chartCount(c), 1u);
    ASSERT_EQ(log.warnings().size(), 1u);
    EXPECT_NE(log.warnings()[0].find("skipped 1 primitives"), std::string::npos) << log.warnings()[0];
}

TEST_F(GltfCharacterTest, SparseAccessorsAreApplied)
{
    GltfFile f = characterFile({});
    size_t position = f.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<size_t>();
    int indices = f.accessor(std::vector<uint8_t>{2}, "SCALAR", kUnsignedByte);
    int values = f.accessor(std::vector<float>{11, 2.5f, 0}, "VEC3", kFloat);
    f.json["accessors"][position]["sparse"] = {
        {"count", 1},
        {"indices", {{"bufferView", f.json["accessors"][size_t(indices)]["bufferView"]}, {"componentType", kUnsignedByte}}},
        {"values", {{"bufferView", f.json["accessors"][size_t(values)]["bufferView"]}}}};
    Character c = loadGltfCharacter(writeEmbedded(f));
    EXPECT_EQ(c.vertices[1].position, glm::vec3(11, 0, 0));
    EXPECT_EQ(c.vertices[2].position, glm::vec3(11, 2.5f, 0));
}

TEST_F(GltfCharacterTest, JointMatrixIsDecomposedIntoItsRestPose)
{
    Options o;
    o.animations = false;
    GltfFile f = characterFile(o);
    glm::mat4 m = glm::translate(glm::mat4(1.0f), glm::vec3(0, 1, 0)) * glm::mat4_cast(glm::quat(kHalfSqrt2, 0, 0, kHalfSqrt2)) *
                  glm::scale(glm::mat4(1.0f), glm::vec3(2, 3, 4));
    Json& knee = f.json["nodes"][2];
    knee.erase("translation");
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) knee["matrix"].push_back(m[c][r]);
    Character ch = loadGltfCharacter(writeEmbedded(f));
    const JointPose& rest = ch.joints[1].rest;
    expectNear(rest.translation, glm::vec3(0, 1, 0), 1e-6f, "translation");
    expectNear(rest.scale, glm::vec3(2, 3, 4), 1e-5f, "scale");
    EXPECT_NEAR(std::abs(rest.rotation.z), kHalfSqrt2, 1e-5f);
    EXPECT_NEAR(std::abs(rest.rotation.w), kHalfSqrt2, 1e-5f);
    // Without animations: one "rest" clip, which validateCharacter accepted.
    ASSERT_EQ(ch.animations.size(), 1u);
    EXPECT_EQ(ch.animations[0].name, "rest");
    EXPECT_EQ(ch.animations[0].duration, 0.0f);
    EXPECT_TRUE(ch.animations[0].channels.empty());
    // A sheared matrix is not a pose.
    knee["matrix"][5] = 1.0;  // column 1 gains a y: no longer at right angles to column 0
    expectInputError(writeEmbedded(f), "not a translation, rotation and scale");
}

TEST_F(GltfCharacterTest, IgnoresMorphChannelsNonJointChannelsAndOtherMeshes)
{
    GltfFile f = characterFile({});
    Json& channels = f.json["animations"][0]["channels"];
    channels.push_back({{"sampler", 0}, {"target", {{"node", 0}, {"path", "translation"}}}});  // the armature
    channels.push_back({{"sampler", 0}, {"target", {{"node", 3}, {"path", "weights"}}}});
    f.json["nodes"].push_back({{"mesh", 0}});
    f.json["scenes"][0]["nodes"].push_back(4);
    LogCapture log;
    Character c = loadGltfCharacter(writeEmbedded(f));
    EXPECT_EQ(c.animations[0].channels.size(), 1u);
    EXPECT_EQ(c.vertices.size(), 4u);
    EXPECT_EQ(log.warnings().size(), 3u);  // one each: the other mesh, morph weights, a node that is no joint
}

// ---- bad files ---------------------------------------------------------------------------------

TEST_F(GltfCharacterTest, BadSkinWeights)
{
    struct Case {
        const char* fragment;
        std::array<uint16_t, 4> joints;
        std::array<float, 4> weights;
    };
    const Case kCases[] = {
        {"joint out of range", {5, 0, 0, 0}, {1, 0, 0, 0}},
        {"NaN", {0, 1, 0, 0}, {std::numeric_limits<float>::quiet_NaN(), 1, 0, 0}},
        {"infinite", {0, 0, 0, 0}, {std::numeric_limits<float>::infinity(), 0, 0, 0}},
        {"negative weight", {0, 1, 0, 0}, {-0.5f, 1.5f, 0, 0}},
        {"all-zero weights", {0, 1, 0, 0}, {0, 0, 0, 0}},
    };
    for (const Case& bad : kCases) {
        Options o;
        o.primitives[0].joints0[2] = bad.joints;
        o.primitives[0].weights0[2] = bad.weights;
        expectInputError(writeEmbedded(characterFile(o)), bad.fragment);
    }
}

TEST_F(GltfCharacterTest, BadSkeletons)
{
    GltfFile f = characterFile({});
    {
        GltfFile g = f;  // a node between hip and knee that is not a joint
        g.json["nodes"][1]["children"] = {4};
        g.json["nodes"].push_back({{"name", "twist"}, {"children", {2}}});
        expectInputError(writeEmbedded(g), "joint outside the skeleton");
    }
    {
        GltfFile g = f;
        g.json["skins"][0]["joints"][1] = 99;
        expectInputError(writeEmbedded(g), "node 99 does not exist");
    }
    {
        GltfFile g = f;
        g.json["skins"][0]["joints"][1] = 1;
        expectInputError(writeEmbedded(g), "twice");
    }
    {
        GltfFile g = f;  // a cycle beside the character
        g.json["nodes"].push_back({{"children", {5}}});
        g.json["nodes"].push_back({{"children", {4}}});
        expectInputError(writeEmbedded(g), "cycle");
    }
    {
        GltfFile g = f;
        g.json["nodes"][2]["children"] = {1};  // the hip under both the armature and the knee
        expectInputError(writeEmbedded(g), "two parents");
    }
    {
        GltfFile g = f;  // the armature 2000 nodes down
        for (int n = 0; n < 2000; ++n) g.json["nodes"].push_back({{"children", {n == 0 ? 0 : 3 + n}}});
        expectInputError(writeEmbedded(g), "deeper than 1000");
    }
    {
        GltfFile g = f;
        g.json["nodes"][3].erase("skin");
        expectInputError(writeEmbedded(g), "no skinned mesh");
    }
    {
        GltfFile g = f;  // the knee as a matrix, which an animation moves
        g.json["nodes"][2].erase("translation");
        g.json["nodes"][2]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 1};
        expectInputError(writeEmbedded(g), "matrix");
    }
    {
        GltfFile g = f;  // more joints than a character may have
        g.json["skins"][0].erase("inverseBindMatrices");
        for (int n = 0; n < 300; ++n) {
            g.json["nodes"].push_back(Json::object());
            g.json["skins"][0]["joints"].push_back(4 + n);
        }
        expectInputError(writeEmbedded(g), "more than the 256");
    }
}

TEST_F(GltfCharacterTest, BadAnimations)
{
    GltfFile f = characterFile({});
    auto withTimes = [&](std::vector<float> times) {
        GltfFile g = f;
        g.json["animations"][1]["samplers"][0]["input"] = g.accessor(times, "SCALAR", kFloat);
        return writeEmbedded(g);
    };
    expectInputError(withTimes({0, 2, 1}), "not increasing");
    expectInputError(withTimes({0, 1, 1}), "not increasing");
    expectInputError(withTimes({-1, 1, 2}), "negative");
    expectInputError(withTimes({0, 1, std::numeric_limits<float>::infinity()}), "not finite");
    expectInputError(withTimes({0, 1}), "3 output values for 2 keys");
    {
        GltfFile g = f;
        g.json["animations"][0]["samplers"][0]["output"] = g.accessor(std::vector<float>{0, 1, 0, 0, NAN, 0}, "VEC3", kFloat);
        expectInputError(writeEmbedded(g), "not finite");
    }
    {
        GltfFile g = f;
        g.json["animations"][0]["samplers"][0]["interpolation"] = "BOUNCY";
        expectInputError(writeEmbedded(g), "BOUNCY");
    }
    {
        GltfFile g = f;  // one target twice
        g.json["animations"][0]["channels"].push_back(g.json["animations"][0]["channels"][0]);
        expectInputError(writeEmbedded(g), "second time");
    }
}

TEST_F(GltfCharacterTest, BadAccessorsAndBuffers)
{
    GltfFile f = characterFile({});
    const Json& attributes = f.json["meshes"][0]["primitives"][0]["attributes"];
    {
        GltfFile g = f;
        g.json["accessors"][attributes["WEIGHTS_0"].get<size_t>()]["type"] = "VEC3";
        expectInputError(writeEmbedded(g), "is VEC3, not VEC4");
    }
    {
        GltfFile g = f;
        g.json["accessors"][attributes["JOINTS_0"].get<size_t>()]["componentType"] = kFloat;
        expectInputError(writeEmbedded(g), "component type FLOAT");
    }
    {
        GltfFile g = f;
        g.json["accessors"][attributes["NORMAL"].get<size_t>()]["count"] = 3;
        expectInputError(writeEmbedded(g), "3 NORMAL values for 4 positions");
    }
    {
        GltfFile g = f;
        g.json["accessors"][attributes["POSITION"].get<size_t>()]["count"] = 1000;
        expectInputError(writeEmbedded(g), "past the end");
    }
    {
        GltfFile g = f;  // a bufferView past the end of its buffer
        g.json["bufferViews"][0]["byteLength"] = 100000;
        expectInputError(writeEmbedded(g), "");
    }
    {
        // The buffer's data is shorter than it says: a truncated data: URI, .bin and GLB.
        GltfFile g = f;
        g.bin.resize(g.bin.size() / 2);
        Json json = g.json;
        json["buffers"][0] = {{"uri", "data:application/octet-stream;base64," + base64(g.bin)}, {"byteLength", f.bin.size()}};
        expectInputError(writeText(json.dump()), "");
        fs::path external = writeExternal(f);
        fs::resize_file(fs::path(external).replace_extension(".bin"), f.bin.size() / 2);
        expectInputError(external, "");
        std::vector<unsigned char> glb = glbBytes(f.json, f.bin);
        glb.resize(glb.size() - 40);
        expectInputError(writeBinary(glb), "truncated");
    }
    {
        GltfFile g = f;
        g.json["meshes"][0]["primitives"][0]["indices"] = g.accessor(std::vector<uint16_t>{0, 1, 7}, "SCALAR", kUnsignedShort);
        expectInputError(writeEmbedded(g), "past its 4 vertices");
    }
    expectInputError(writeText(""), "");
    expectInputError(writeText("{\"asset\": {\"version\": \"2.0\"}, \"extras\": " + std::string(200, '[') + std::string(200, ']') + "}"), "nested");
    expectInputError(writeText("{\"asset\": {\"version\": \"2.0\"}}"), "no skinned mesh");
    expectInputError(dir_ / "missing.gltf", "cannot read");
}

// Corrupted bytes anywhere: a load or an InputError, never a crash, hang or other exception.
TEST_F(GltfCharacterTest, CorruptedFilesLoadOrFailCleanly)
{
    GltfFile f = characterFile({});
    Json json = f.json;
    json["buffers"][0] = {{"byteLength", f.bin.size()}};
    std::vector<unsigned char> glb = glbBytes(json, f.bin);
    LogCapture log;  // what loads may well be warned of
    std::mt19937 rng(1234);
    for (int trial = 0; trial < 300; ++trial) {
        std::vector<unsigned char> bytes = glb;
        int changes = 1 + int(rng() % 8);
        for (int k = 0; k < changes; ++k) bytes[rng() % bytes.size()] = static_cast<unsigned char>(rng());
        if (trial % 10 == 0) bytes.resize(rng() % bytes.size());
        expectLoadsOrInputError(writeBinary(bytes));
    }
    std::string text = [&] {
        Json embedded = f.json;
        embedded["buffers"][0] = {{"uri", "data:application/octet-stream;base64," + base64(f.bin)}, {"byteLength", f.bin.size()}};
        return embedded.dump();
    }();
    for (int trial = 0; trial < 200; ++trial) {
        std::string corrupted = text;
        int changes = 1 + int(rng() % 4);
        for (int k = 0; k < changes; ++k) corrupted[rng() % corrupted.size()] = "0123456789-.,:[]{}\"e "[rng() % 21];
        expectLoadsOrInputError(writeText(corrupted));
    }
}

// ---- real characters ---------------------------------------------------------------------------

// The character skins to finite positions at several times of every clip, within a box a
// few times its bind pose's size.
void expectSaneAnimation(const Character& c)
{
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (const Vertex& v : c.vertices) {
        lo = glm::min(lo, v.position);
        hi = glm::max(hi, v.position);
    }
    glm::vec3 center = 0.5f * (lo + hi);
    float size = glm::length(hi - lo);
    for (uint32_t a = 0; a < c.animations.size(); ++a) {
        for (float fraction : {0.0f, 0.3f, 0.6f, 0.95f}) {
            float t = fraction * c.animations[a].duration;
            for (const glm::vec3& p : skinned(c, a, t)) {
                ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) << c.animations[a].name << " t=" << t;
                ASSERT_LT(glm::length(p - center), 2.0f * size) << c.animations[a].name << " t=" << t;
            }
        }
    }
}

TEST(GltfCharacterRealTest, AssimpConvertedWusonLoadsAndAnimates)
{
    fs::path path = kCharacters / "wuson.glb";
    LogCapture log;  // it animates nodes that are not joints, which the loader says
    Character c = loadGltfCharacter(path);
    EXPECT_EQ(c.name, "wuson");
    EXPECT_EQ(c.joints.size(), 37u);
    EXPECT_EQ(c.indices.size() / 3, 3732u);
    EXPECT_GT(chartCount(c), 1u);
    ASSERT_EQ(c.animations.size(), 3u);
    EXPECT_EQ(c.animations[0].name, "Wuson_Run");
    EXPECT_EQ(c.animations[1].name, "Wuson_Walk");
    EXPECT_GT(c.animations[1].duration, 1.0f);
    EXPECT_FALSE(c.animations[1].channels.empty());
    expectSaneAnimation(c);
    // The walk moves the mesh: not every vertex stays where the bind pose has it.
    std::vector<glm::vec3> walking = skinned(c, 1, 0.5f * c.animations[1].duration);
    float moved = 0.0f;
    for (size_t v = 0; v < walking.size(); ++v) moved = std::max(moved, glm::length(walking[v] - c.vertices[v].position));
    EXPECT_GT(moved, 0.05f);
}

TEST(GltfCharacterRealTest, AssimpSimpleSkinSample)
{
    fs::path path = kSamples / "glTF2/simple_skin/simple_skin.gltf";
    ASSERT_TRUE(fs::is_directory(kSamples / "glTF2")) << "assimp-testmodels is not installed (launch/setup installs it)";
    Character c = loadGltfCharacter(path);
    EXPECT_EQ(c.joints.size(), 2u);
    EXPECT_EQ(c.indices.size() / 3, 8u);
    ASSERT_EQ(c.animations.size(), 1u);
    EXPECT_EQ(c.animations[0].name, "animation 0");
    EXPECT_EQ(c.animations[0].duration, 5.5f);
    expectSaneAnimation(c);
}

}  // namespace
}  // namespace tessera
