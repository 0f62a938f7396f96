// The glTF loader: scenes written by the tests (good and broken), and Khronos / assimp sample
// models where Debian's assimp-testmodels package is installed.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "loader_expectations.h"
#include "test_scenes.h"
#include "loaders/gltf_loader.h"
#include "loaders/gltf_writer.h"
#include "util/error.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kSamples = "/usr/share/assimp/models";

// ---- building test files ---------------------------------------------------------------------

// Little-endian binary buffer with 4-byte aligned sections.
struct Bin {
    std::vector<unsigned char> bytes;

    template <typename T>
    size_t add(std::initializer_list<T> values)
    {
        size_t offset = bytes.size();
        for (T v : values) {
            unsigned char raw[sizeof(T)];
            std::memcpy(raw, &v, sizeof(T));
            bytes.insert(bytes.end(), raw, raw + sizeof(T));
        }
        while (bytes.size() % 4 != 0) bytes.push_back(0);
        return offset;
    }

    template <typename T>
    void put(size_t offset, T value)
    {
        std::memcpy(bytes.data() + offset, &value, sizeof(T));
    }
};

std::string base64(const std::vector<unsigned char>& data)
{
    static const char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < data.size(); i += 3) {
        uint32_t chunk = uint32_t{data[i]} << 16;
        if (i + 1 < data.size()) chunk |= uint32_t{data[i + 1]} << 8;
        if (i + 2 < data.size()) chunk |= data[i + 2];
        out += kAlphabet[(chunk >> 18) & 63];
        out += kAlphabet[(chunk >> 12) & 63];
        out += i + 1 < data.size() ? kAlphabet[(chunk >> 6) & 63] : '=';
        out += i + 2 < data.size() ? kAlphabet[chunk & 63] : '=';
    }
    return out;
}

// Byte offsets of the sections of the test buffer.
constexpr size_t kQuadPositions = 0;
constexpr size_t kQuadNormals = 48;
constexpr size_t kQuadIndices = 96;

// A unit quad (indexed, with normals, red material) and a lone triangle in the X-Z plane
// (non-indexed, no normals), plus a LINES primitive that reuses the quad's positions.
struct TestModel {
    Json json;
    Bin bin;
};

TestModel testModel()
{
    TestModel m;
    m.bin.add<float>({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
    m.bin.add<float>({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1});
    m.bin.add<uint16_t>({0, 1, 2, 0, 2, 3});
    m.bin.add<float>({0, 0, 0, 2, 0, 0, 0, 0, -2});
    m.json = Json::parse(R"({
      "asset": {"version": "2.0", "generator": "tessera test"},
      "scene": 0,
      "scenes": [{"nodes": [0]}],
      "nodes": [
        {"name": "parent", "translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1, 2]},
        {"name": "child", "mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,5,0,1]},
        {"name": "sibling", "mesh": 0},
        {"name": "triangle", "mesh": 1, "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476]}
      ],
      "meshes": [
        {"primitives": [
          {"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 0},
          {"attributes": {"POSITION": 0}, "mode": 1}
        ]},
        {"primitives": [{"attributes": {"POSITION": 3}}]}
      ],
      "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [1, 0, 0, 1]}}],
      "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC3"}
      ],
      "bufferViews": [
        {"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 48},
        {"buffer": 0, "byteOffset": 96, "byteLength": 12},
        {"buffer": 0, "byteOffset": 108, "byteLength": 36}
      ],
      "buffers": [{"byteLength": 144}]
    })");
    return m;
}

std::vector<unsigned char> glbBytes(const Json& json, const std::vector<unsigned char>& bin)
{
    std::string text = json.dump();
    while (text.size() % 4 != 0) text += ' ';
    std::vector<unsigned char> padded_bin = bin;
    while (padded_bin.size() % 4 != 0) padded_bin.push_back(0);
    std::vector<unsigned char> out;
    auto u32 = [&](uint32_t v) {
        for (int i = 0; i < 4; ++i) out.push_back(static_cast<unsigned char>(v >> (8 * i)));
    };
    size_t length = 12 + 8 + text.size() + (padded_bin.empty() ? 0 : 8 + padded_bin.size());
    u32(0x46546C67);  // "glTF"
    u32(2);
    u32(static_cast<uint32_t>(length));
    u32(static_cast<uint32_t>(text.size()));
    u32(0x4E4F534A);  // "JSON"
    out.insert(out.end(), text.begin(), text.end());
    if (!padded_bin.empty()) {
        u32(static_cast<uint32_t>(padded_bin.size()));
        u32(0x004E4942);  // "BIN\0"
        out.insert(out.end(), padded_bin.begin(), padded_bin.end());
    }
    return out;
}

void writeBytes(const fs::path& path, const void* data, size_t size)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    ASSERT_TRUE(out.good()) << path;
}

// Replaces the bytes of an existing file of the same size without truncating it.
void overwrite(const fs::path& path, const std::vector<unsigned char>& bytes)
{
    std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    ASSERT_TRUE(out.good()) << path;
}

void writeText(const fs::path& path, const std::string& text)
{
    writeBytes(path, text.data(), text.size());
}

class GltfLoaderTest : public ::testing::Test {
protected:
    fs::path dir_;
    int files_ = 0;

    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        dir_ = fs::temp_directory_path() / fmt::format("tessera-gltf-{}-{}", getpid(), info->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        spdlog::set_level(spdlog::level::err);  // skipped primitives are expected here
    }

    void TearDown() override
    {
        spdlog::set_level(spdlog::level::info);
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    fs::path nextPath(const char* extension) { return dir_ / fmt::format("case{}{}", files_++, extension); }

    // .gltf with the buffer in a separate .bin file.
    fs::path writeGltf(Json json, const Bin& bin)
    {
        fs::path path = nextPath(".gltf");
        fs::path bin_path = fs::path(path).replace_extension(".bin");
        json["buffers"][0]["uri"] = bin_path.filename().string();
        json["buffers"][0]["byteLength"] = bin.bytes.size();
        writeText(path, json.dump(2));
        writeBytes(bin_path, bin.bytes.data(), bin.bytes.size());
        return path;
    }

    fs::path writeGltf(const TestModel& m) { return writeGltf(m.json, m.bin); }

    // .gltf with the buffer as a base64 data URI.
    fs::path writeEmbedded(Json json, const Bin& bin)
    {
        fs::path path = nextPath(".gltf");
        json["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin.bytes);
        json["buffers"][0]["byteLength"] = bin.bytes.size();
        writeText(path, json.dump());
        return path;
    }

    fs::path writeGlb(Json json, const Bin& bin)
    {
        fs::path path = nextPath(".glb");
        json["buffers"][0]["byteLength"] = bin.bytes.size();
        std::vector<unsigned char> bytes = glbBytes(json, bin.bytes);
        writeBytes(path, bytes.data(), bytes.size());
        return path;
    }
};

// The error is an InputError, names the file, fits on one line and mentions `fragment`.
void expectInputError(const fs::path& path, const std::string& fragment = "")
{
    test::expectInputErrorFrom(loadGltf, path, fragment);
}

void expectLoadsOrInputError(const fs::path& path)
{
    test::expectLoadsOrInputErrorFrom(loadGltf, path);
}

void expectBounds(const Aabb& box, glm::vec3 min, glm::vec3 max, float tolerance = 0.0f)
{
    for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(box.min[a], min[a], tolerance) << "axis " << a;
        EXPECT_NEAR(box.max[a], max[a], tolerance) << "axis " << a;
    }
}

void expectUnitNormals(const Scene& scene)
{
    for (const Vertex& v : scene.vertices) EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5f);
}

uint64_t drawnTriangles(const Scene& scene)
{
    return computeStats(scene.view()).triangles;
}

// ---- good files ------------------------------------------------------------------------------

void expectHierarchyScene(const Scene& scene, const fs::path& path)
{
    EXPECT_EQ(scene.name, path.string());
    // The LINES primitive is skipped; the quad is stored once and placed by both nodes.
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.objects.size(), 2u);
    EXPECT_EQ(scene.meshes[0].triangleCount(), 2u);
    EXPECT_EQ(scene.meshes[0].vertex_count, 4u);
    EXPECT_EQ(scene.objects[0].mesh, 0u);
    EXPECT_EQ(scene.objects[1].mesh, 0u);
    // child: T(10,0,0) S(2) T(0,5,0); sibling: T(10,0,0) S(2).
    expectBounds(scene.objects[0].world_bounds, {10, 10, 0}, {12, 12, 0});
    expectBounds(scene.objects[1].world_bounds, {10, 0, 0}, {12, 2, 0});
    EXPECT_EQ(scene.objects[0].color, packColor(1, 0, 0, 1));
    for (const Vertex& v : scene.vertices) EXPECT_EQ(v.normal, glm::vec3(0, 0, 1));
    EXPECT_EQ(drawnTriangles(scene), 4u);
}

TEST_F(GltfLoaderTest, SharedMeshIsPlacedByTheNodeHierarchy)
{
    fs::path path = writeGltf(testModel());
    expectHierarchyScene(loadGltf(path), path);
}

TEST_F(GltfLoaderTest, EmbeddedBase64BufferLoadsTheSame)
{
    TestModel m = testModel();
    fs::path path = writeEmbedded(m.json, m.bin);
    expectHierarchyScene(loadGltf(path), path);
}

TEST_F(GltfLoaderTest, HandBuiltGlbLoadsTheSame)
{
    TestModel m = testModel();
    fs::path path = writeGlb(m.json, m.bin);
    expectHierarchyScene(loadGltf(path), path);
}

TEST_F(GltfLoaderTest, NonIndexedPrimitiveWithoutNormalsGetsComputedNormals)
{
    TestModel m = testModel();
    m.json["scenes"][0]["nodes"] = {3};
    Scene scene = loadGltf(writeGltf(m));
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.objects.size(), 1u);
    EXPECT_EQ(scene.meshes[0].triangleCount(), 1u);
    EXPECT_EQ(scene.indices, (std::vector<uint32_t>{0, 1, 2}));
    // (0,0,0) (2,0,0) (0,0,-2) winds counter-clockwise seen from +Y.
    for (const Vertex& v : scene.vertices) {
        EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-6f);
        EXPECT_NEAR(v.normal.y, 1.0f, 1e-6f);
    }
    EXPECT_EQ(scene.objects[0].color, packColor(0.8f, 0.8f, 0.8f));  // no material
    // Rotated 90 degrees about Z: x -> y.
    expectBounds(scene.objects[0].world_bounds, {0, 0, -2}, {0, 2, 0}, 1e-6f);
}

TEST_F(GltfLoaderTest, ZeroNormalsAreRecomputed)
{
    TestModel m = testModel();
    m.bin.put<float>(kQuadNormals + 8, 0.0f);  // vertex 0's normal becomes (0, 0, 0)
    Scene scene = loadGltf(writeGltf(m));
    for (const Vertex& v : scene.vertices) EXPECT_NEAR(v.normal.z, 1.0f, 1e-6f);
}

TEST_F(GltfLoaderTest, EveryRootNodeIsDrawnWhenTheFileNamesNoScene)
{
    TestModel m = testModel();
    m.json.erase("scene");
    m.json.erase("scenes");
    Scene scene = loadGltf(writeGltf(m));
    EXPECT_EQ(scene.objects.size(), 3u);  // node 0's two children and node 3
    EXPECT_EQ(scene.meshes.size(), 2u);
}

TEST_F(GltfLoaderTest, OnlyLinesIsNothingToDraw)
{
    TestModel m = testModel();
    m.json["meshes"][0]["primitives"].erase(0);
    expectInputError(writeGltf(m), "no triangles");
}

TEST_F(GltfLoaderTest, StripsAndFansAreTriangulated)
{
    TestModel m = testModel();
    m.json["nodes"][0]["children"] = {2};  // just the sibling: world T(10,0,0) S(2)
    auto& primitive = m.json["meshes"][0]["primitives"][0];
    primitive.erase("indices");
    primitive["mode"] = 5;  // strip 0 1 2 3 -> (0 1 2) (2 1 3)
    Scene strip = loadGltf(writeGltf(m));
    EXPECT_EQ(strip.indices, (std::vector<uint32_t>{0, 1, 2, 2, 1, 3}));
    primitive["mode"] = 6;  // fan 0 1 2 3 -> (1 2 0) (2 3 0)
    Scene fan = loadGltf(writeGltf(m));
    EXPECT_EQ(fan.indices, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0}));
}

TEST_F(GltfLoaderTest, PrimitivesSharingAccessorsShareOneMesh)
{
    // Writers split a mesh per material; the geometry must still be stored once.
    TestModel m = testModel();
    m.json["meshes"].push_back(Json::parse(R"({"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2, "material": 1}]})"));
    m.json["materials"].push_back(Json::parse(R"({"pbrMetallicRoughness": {"baseColorFactor": [0, 0, 1, 0.5]}})"));
    m.json["nodes"][2]["mesh"] = 2;
    Scene scene = loadGltf(writeGltf(m));
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.objects.size(), 2u);
    EXPECT_EQ(scene.objects[1].mesh, 0u);
    EXPECT_EQ(scene.objects[0].color, packColor(1, 0, 0, 1));
    EXPECT_EQ(scene.objects[1].color, packColor(0, 0, 1, 0.5f));
}

TEST_F(GltfLoaderTest, WriterOutputRoundTripsWithInstancing)
{
    Scene scene = test::threeQuadInstances();
    scene.objects[2].color = packColor(1, 0, 0);  // two objects share a material
    for (const char* extension : {".glb", ".gltf"}) {
        SCOPED_TRACE(extension);
        fs::path path = nextPath(extension);
        tessera::writeGltf(scene.view(), path);
        Scene loaded = loadGltf(path);
        ASSERT_EQ(loaded.meshes.size(), 1u);
        ASSERT_EQ(loaded.objects.size(), 3u);
        EXPECT_EQ(loaded.indices, scene.indices);
        for (size_t k = 0; k < 4; ++k) {
            EXPECT_EQ(loaded.vertices[k].position, scene.vertices[k].position);
            EXPECT_EQ(loaded.vertices[k].normal, scene.vertices[k].normal);
        }
        for (size_t o = 0; o < 3; ++o) {
            EXPECT_EQ(loaded.objects[o].transform, scene.objects[o].transform);
            EXPECT_EQ(loaded.objects[o].color, scene.objects[o].color);
        }
    }
}

TEST_F(GltfLoaderTest, PrimitiveKeepsOnlyTheVerticesItUses)
{
    TestModel m = testModel();
    m.json["nodes"][0]["children"] = {2};  // just the sibling: world T(10,0,0) S(2)
    size_t offset = m.bin.add<uint16_t>({3, 1, 2});
    m.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", 6}});
    m.json["accessors"].push_back({{"bufferView", 4}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}});
    m.json["meshes"][0]["primitives"][0]["indices"] = 4;
    Scene scene = loadGltf(writeGltf(m));
    ASSERT_EQ(scene.meshes.size(), 1u);
    EXPECT_EQ(scene.meshes[0].vertex_count, 3u);  // vertex 0 of the shared accessor is unused
    EXPECT_EQ(scene.indices, (std::vector<uint32_t>{2, 0, 1}));
    EXPECT_EQ(scene.vertices[0].position, glm::vec3(1, 0, 0));
    EXPECT_EQ(scene.vertices[1].position, glm::vec3(1, 1, 0));
    EXPECT_EQ(scene.vertices[2].position, glm::vec3(0, 1, 0));
    expectBounds(scene.objects[0].world_bounds, {10, 0, 0}, {12, 2, 0});
}

TEST_F(GltfLoaderTest, SparseAccessorPatchesPositions)
{
    TestModel m = testModel();
    m.json["nodes"][0]["children"] = {2};  // just the sibling: world T(10,0,0) S(2)
    size_t indices = m.bin.add<uint8_t>({2});
    size_t values = m.bin.add<float>({3, 4, 0});
    m.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", indices}, {"byteLength", 1}});
    m.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", values}, {"byteLength", 12}});
    m.json["accessors"][0]["sparse"] = {{"count", 1},
                                        {"indices", {{"bufferView", 4}, {"componentType", 5121}}},
                                        {"values", {{"bufferView", 5}}}};
    Scene scene = loadGltf(writeGltf(m));
    EXPECT_EQ(scene.vertices[2].position, glm::vec3(3, 4, 0));
    expectBounds(scene.objects[0].world_bounds, {10, 0, 0}, {16, 8, 0});

    m.bin.put<uint8_t>(indices, 4);  // the accessor has 4 elements
    expectInputError(writeGltf(m), "sparse");
}

TEST_F(GltfLoaderTest, NormalizedIntegerPositionsAreDecoded)
{
    TestModel m = testModel();
    m.json["nodes"][0]["children"] = {2};  // just the sibling: world T(10,0,0) S(2)
    size_t offset = m.bin.add<int16_t>({0, 0, 0, 0, 32767, 0, 0, 0, 0, -32767, 0, 0, -32767, 0, 0, 0});
    m.json["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", 32}, {"byteStride", 8}});
    m.json["accessors"][0] = {{"bufferView", 4}, {"componentType", 5122}, {"normalized", true}, {"count", 4}, {"type", "VEC3"}};
    Scene scene = loadGltf(writeGltf(m));
    EXPECT_EQ(scene.vertices[1].position, glm::vec3(32767.0f / 32767.0f, 0, 0));
    EXPECT_EQ(scene.vertices[2].position, glm::vec3(0, -1, 0));
    EXPECT_EQ(scene.vertices[3].position, glm::vec3(-1, 0, 0));
}

TEST_F(GltfLoaderTest, DeepButFiniteHierarchyAccumulatesTransforms)
{
    TestModel m = testModel();
    constexpr int kDepth = 500;
    Json nodes = Json::array();
    for (int i = 0; i < kDepth; ++i) {
        Json node = {{"translation", {1, 0, 0}}};
        if (i + 1 < kDepth) node["children"] = {i + 1};
        else node["mesh"] = 0;
        nodes.push_back(node);
    }
    m.json["nodes"] = nodes;
    Scene scene = loadGltf(writeGltf(m));
    ASSERT_EQ(scene.objects.size(), 1u);
    expectBounds(scene.objects[0].world_bounds, {kDepth, 0, 0}, {kDepth + 1, 1, 0});
}

TEST_F(GltfLoaderTest, MissingImageFilesDoNotMatter)
{
    TestModel m = testModel();
    m.json["images"] = Json::parse(R"([{"uri": "does-not-exist.png"}])");
    m.json["textures"] = Json::parse(R"([{"source": 0}])");
    m.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
    Scene scene = loadGltf(writeGltf(m));
    EXPECT_EQ(scene.objects.size(), 2u);
}

// ---- broken files ----------------------------------------------------------------------------

TEST_F(GltfLoaderTest, MissingOrUnreadableFileIsAnInputError)
{
    expectInputError(dir_ / "nope.gltf", "No such file");
    fs::create_directories(dir_ / "folder.gltf");
    expectInputError(dir_ / "folder.gltf", "directory");
    fs::path empty = nextPath(".gltf");
    writeText(empty, "");
    expectInputError(empty);
    fs::path garbage = nextPath(".glb");
    writeText(garbage, "this is not glTF at all");
    expectInputError(garbage, "JSON");
}

TEST_F(GltfLoaderTest, IndexOutOfRangeIsAnInputError)
{
    TestModel m = testModel();
    m.bin.put<uint16_t>(kQuadIndices + 4, 4);  // the quad has 4 vertices
    expectInputError(writeGltf(m), "index 2 is 4");
}

TEST_F(GltfLoaderTest, NanOrInfinitePositionIsAnInputError)
{
    TestModel m = testModel();
    m.bin.put<float>(kQuadPositions + 4, std::numeric_limits<float>::quiet_NaN());
    expectInputError(writeGltf(m), "NaN");
    m = testModel();
    m.bin.put<float>(kQuadPositions + 8, std::numeric_limits<float>::infinity());
    expectInputError(writeGlb(m.json, m.bin), "infinite");
}

TEST_F(GltfLoaderTest, MissingOrShortBinIsAnInputError)
{
    TestModel m = testModel();
    fs::path path = writeGltf(m);
    fs::path bin = fs::path(path).replace_extension(".bin");
    fs::resize_file(bin, 100);
    expectInputError(path, "size");
    fs::remove(bin);
    expectInputError(path, bin.filename().string());
}

TEST_F(GltfLoaderTest, AccessorsAndBufferViewsOutOfRangeAreInputErrors)
{
    TestModel m = testModel();
    m.json["accessors"][0]["count"] = 5;  // 60 bytes in a 48-byte view
    expectInputError(writeGltf(m), "run past the end");
    m = testModel();
    m.json["accessors"][2]["byteOffset"] = uint64_t{1} << 50;
    expectInputError(writeGltf(m), "run past the end");
    m = testModel();
    m.json["bufferViews"][1]["byteLength"] = 1000;
    expectInputError(writeGltf(m), "runs past the end of buffer");
    m = testModel();
    m.json["bufferViews"][0]["byteStride"] = 8;  // smaller than a VEC3 of floats
    expectInputError(writeGltf(m), "stride");
    m = testModel();
    m.json["meshes"][0]["primitives"][0]["indices"] = 17;
    expectInputError(writeGltf(m), "accessor");
    m = testModel();
    m.json["accessors"][1]["bufferView"] = 9;
    expectInputError(writeGltf(m));
    m = testModel();
    m.json["accessors"][0].erase("bufferView");
    expectInputError(writeGltf(m), "no bufferView");
    m = testModel();
    m.json["accessors"][2]["componentType"] = 5126;  // float indices
    expectInputError(writeGltf(m), "componentType");
    m = testModel();
    m.json["accessors"][0]["type"] = "VEC2";
    expectInputError(writeGltf(m), "not VEC3");
}

TEST_F(GltfLoaderTest, BadPrimitivesAreInputErrors)
{
    TestModel m = testModel();
    m.json["accessors"][2]["count"] = 5;
    expectInputError(writeGltf(m), "not a multiple of 3");
    m = testModel();
    m.json["meshes"][0]["primitives"][0]["mode"] = 7;
    expectInputError(writeGltf(m), "mode 7");
    m = testModel();
    m.json["meshes"][0]["primitives"][0]["attributes"].erase("POSITION");
    expectInputError(writeGltf(m), "POSITION");
    m = testModel();
    m.json["nodes"][1]["mesh"] = 5;
    expectInputError(writeGltf(m), "mesh 5");
    m = testModel();
    m.json["meshes"][0]["primitives"][0]["material"] = 3;
    expectInputError(writeGltf(m), "material 3");
    m = testModel();
    m.json["extensionsUsed"] = {"KHR_draco_mesh_compression"};
    m.json["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    expectInputError(writeGltf(m), "KHR_draco_mesh_compression");
}

TEST_F(GltfLoaderTest, WrongJsonTypesAreInputErrors)
{
    auto expectWrongType = [&](const char* pointer, Json value, const std::string& fragment) {
        TestModel m = testModel();
        m.json[Json::json_pointer(pointer)] = value;
        SCOPED_TRACE(pointer);
        expectInputError(writeGltf(m), fragment);
    };
    expectWrongType("/scene", "hello", "scene");
    expectWrongType("/nodes/1/mesh", "0", "nodes[1].mesh");
    expectWrongType("/nodes/0/children", 1, "nodes[0].children");
    expectWrongType("/nodes/0/translation", Json::array({1, 2}), "translation");
    expectWrongType("/nodes/1/matrix/3", "x", "matrix");
    expectWrongType("/meshes/0/primitives", Json::object(), "primitives");
    expectWrongType("/meshes/0/primitives/0/attributes/POSITION", -1, "POSITION");
    expectWrongType("/accessors/0/count", 4.5, "count");
    expectWrongType("/accessors/0/normalized", 1, "normalized");
    expectWrongType("/materials/0/pbrMetallicRoughness", Json::array(), "pbrMetallicRoughness");
    expectWrongType("/materials/0/pbrMetallicRoughness/baseColorFactor", Json::array({1, 0, 0}), "baseColorFactor");
    expectWrongType("/scenes/0/name", 42, "name");
    expectWrongType("/asset", "2.0", "asset");
    expectWrongType("/nodes", Json::object(), "glTF 1.0");  // 1.0 kept collections in objects
}

TEST_F(GltfLoaderTest, UnsupportedVersionsAreInputErrors)
{
    TestModel m = testModel();
    m.json["asset"]["version"] = "1.0";
    expectInputError(writeGltf(m), "glTF 1.0 is not supported");
    m.json["asset"]["version"] = "3.0";
    expectInputError(writeGltf(m), "3.0");
    m.json["asset"].erase("version");
    expectInputError(writeGltf(m), "version");
    std::vector<unsigned char> glb1 = glbBytes(m.json, m.bin.bytes);
    glb1[4] = 1;
    fs::path path = nextPath(".glb");
    writeBytes(path, glb1.data(), glb1.size());
    expectInputError(path, "glTF 1.0");
}

TEST_F(GltfLoaderTest, RecursiveNodeGraphsAreInputErrors)
{
    TestModel m = testModel();
    m.json["nodes"][2]["children"] = {0};  // 0 -> 2 -> 0
    expectInputError(writeGltf(m), "recursive");
    m = testModel();
    m.json["nodes"][1]["children"] = {1};
    expectInputError(writeGltf(m), "own child");
    m = testModel();
    m.json["nodes"][3]["children"] = {1};  // 1 has parents 0 and 3
    expectInputError(writeGltf(m), "more than one parent");
    m = testModel();
    m.json["nodes"][1]["children"] = {2};
    m.json["nodes"][2]["children"] = {1};  // a cycle below the root
    expectInputError(writeGltf(m), "more than one parent");
    m = testModel();
    m.json.erase("scenes");
    m.json.erase("scene");
    m.json["nodes"] = Json::parse(R"([{"children": [1], "mesh": 0}, {"children": [0]}])");
    expectInputError(writeGltf(m), "recursive");
    m = testModel();
    m.json["scenes"][0]["nodes"] = {0, 0};
    expectInputError(writeGltf(m), "twice");
}

TEST_F(GltfLoaderTest, AbsurdlyDeepHierarchyIsAnInputError)
{
    TestModel m = testModel();
    Json nodes = Json::array();
    for (int i = 0; i < 5000; ++i) nodes.push_back({{"children", {i + 1}}});
    nodes.push_back({{"mesh", 0}});
    m.json["nodes"] = nodes;
    expectInputError(writeGltf(m), "deeper");
}

TEST_F(GltfLoaderTest, DeeplyNestedJsonIsAnInputError)
{
    TestModel m = testModel();
    std::string text = m.json.dump();
    std::string nested = std::string(100000, '[') + std::string(100000, ']');
    text.insert(text.size() - 1, ",\"extras\":" + nested);
    fs::path path = nextPath(".gltf");
    writeText(path, text);
    expectInputError(path, "nested");
}

TEST_F(GltfLoaderTest, EmptyScenesAreInputErrors)
{
    TestModel m = testModel();
    m.json["scenes"][0]["nodes"] = Json::array();
    expectInputError(writeGltf(m), "no nodes");
    m.json["scene"] = 4;
    expectInputError(writeGltf(m), "scene 4 does not exist");
    expectInputError(writeGltf(Json::parse(R"({"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4}]})"), Bin{{0, 0, 0, 0}}),
                     "no scenes and no nodes");
    m = testModel();
    m.json["nodes"] = Json::parse(R"([{"name": "empty"}])");
    expectInputError(writeGltf(m), "no triangles");
}

TEST_F(GltfLoaderTest, EveryTruncationOfAGlbFailsCleanly)
{
    TestModel m = testModel();
    std::vector<unsigned char> glb = glbBytes(m.json, m.bin.bytes);
    fs::path path = nextPath(".glb");
    writeBytes(path, glb.data(), glb.size());
    // Shrinking in place is far cheaper than rewriting the file (ext4 flushes rewrites).
    for (size_t length = glb.size(); length-- > 0;) {
        fs::resize_file(path, length);
        SCOPED_TRACE(length);
        expectLoadsOrInputError(path);
        if (HasFatalFailure()) return;
    }
}

TEST_F(GltfLoaderTest, TruncatedGltfTextFailsCleanly)
{
    TestModel m = testModel();
    fs::path path = writeGltf(m);
    for (size_t length = fs::file_size(path); length-- > 0;) {
        fs::resize_file(path, length);
        SCOPED_TRACE(length);
        expectLoadsOrInputError(path);
        if (HasFatalFailure()) return;
    }
}

TEST_F(GltfLoaderTest, CorruptedGlbBytesFailCleanly)
{
    TestModel m = testModel();
    std::vector<unsigned char> glb = glbBytes(m.json, m.bin.bytes);
    fs::path path = nextPath(".glb");
    writeBytes(path, glb.data(), glb.size());
    std::mt19937 random(1234);
    for (int trial = 0; trial < 600; ++trial) {
        std::vector<unsigned char> bytes = glb;
        for (int flip = 0; flip < 1 + trial % 4; ++flip) {
            size_t at = random() % bytes.size();
            bytes[at] = static_cast<unsigned char>(random());
        }
        overwrite(path, bytes);
        SCOPED_TRACE(trial);
        expectLoadsOrInputError(path);
        if (HasFatalFailure()) return;
    }
}

// ---- the BIN chunk of a GLB -----------------------------------------------------------------

TEST_F(GltfLoaderTest, GlbBuffersWithoutUriAllReadTheBinChunk)
{
    // tinygltf takes every buffer without a uri to be the BIN chunk; the chunk may be padded.
    TestModel m = testModel();
    m.json["buffers"] = Json::parse(R"([{"byteLength": 144}, {"byteLength": 108}])");
    m.json["bufferViews"][1]["buffer"] = 1;
    m.json["bufferViews"][2]["buffer"] = 1;
    std::vector<unsigned char> bin = m.bin.bytes;
    bin.resize(bin.size() + 8, 0);
    std::vector<unsigned char> bytes = glbBytes(m.json, bin);
    fs::path path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectHierarchyScene(loadGltf(path), path);
}

TEST_F(GltfLoaderTest, GlbJsonIsReadAsWritten)
{
    // The JSON keeps the last of duplicate keys, escapes spell names too, and other objects
    // may have members called "buffers".
    TestModel m = testModel();
    Json json = m.json;
    json.erase("buffers");
    json["extras"] = Json::parse(R"({"buffers": [{"byteLength": 5, "uri": "nope.bin"}]})");
    std::string text = json.dump();
    text.insert(1, R"("buffers": [{"byteLength": 1, "uri": "decoy.bin"}], )");
    text.insert(text.size() - 1, ",\n \"buff\\u0065rs\" : [ { \"uri\" : \"\" ,\"byteLength\" : 144 }\t]\n");
    for (const std::string& prefix : {std::string(), std::string("\xEF\xBB\xBF")}) {
        std::string chunk = prefix + text;
        while (chunk.size() % 4 != 0) chunk += ' ';
        std::vector<unsigned char> bytes = glbBytes(Json::object(), m.bin.bytes);
        // Replace the JSON chunk (an empty object) by the hand-written text.
        std::vector<unsigned char> out(bytes.begin(), bytes.begin() + 20);
        out.insert(out.end(), chunk.begin(), chunk.end());
        out.insert(out.end(), bytes.begin() + 24, bytes.end());
        for (int i = 0; i < 4; ++i) {
            out[8 + i] = static_cast<unsigned char>(out.size() >> (8 * i));
            out[12 + i] = static_cast<unsigned char>(chunk.size() >> (8 * i));
        }
        fs::path path = nextPath(".glb");
        writeBytes(path, out.data(), out.size());
        expectHierarchyScene(loadGltf(path), path);
    }
}

TEST_F(GltfLoaderTest, GlbBufferNamedLikeTheBinChunkIsStillAFile)
{
    // Buffers of the BIN chunk reach tinygltf under made-up names; a file's own URI must never
    // be taken for one, however it is spelled.
    for (const char* uri : {"tessera-glb-bin-chunk-buffer-1", "tessera-glb-bin-chunk-buffer-%31", "sub/tessera-glb-bin-chunk-buffer-1"}) {
        SCOPED_TRACE(uri);
        TestModel m = testModel();
        fs::path path = nextPath(".glb");
        fs::path external = path.parent_path() / "tessera-glb-bin-chunk-buffer-1";
        if (std::string(uri).starts_with("sub/")) {
            fs::create_directories(path.parent_path() / "sub");
            external = path.parent_path() / "sub" / "tessera-glb-bin-chunk-buffer-1";
        }
        writeBytes(external, m.bin.bytes.data(), m.bin.bytes.size());
        m.json["buffers"] = Json::array({{{"byteLength", 144}}, {{"byteLength", 144}, {"uri", uri}}});
        for (auto& view : m.json["bufferViews"]) view["buffer"] = 1;
        std::vector<unsigned char> zeros(m.bin.bytes.size(), 0);  // the BIN chunk: not the geometry
        std::vector<unsigned char> bytes = glbBytes(m.json, zeros);
        writeBytes(path, bytes.data(), bytes.size());
        expectHierarchyScene(loadGltf(path), path);
    }
}

TEST_F(GltfLoaderTest, GlbMixesBinChunkAndExternalBuffersInAnyOrder)
{
    // An external file first, the BIN chunk second; the external copy lies 16 bytes further
    // in, so a view that read the other buffer would read the wrong bytes.
    TestModel m = testModel();
    fs::path path = nextPath(".glb");
    std::vector<unsigned char> shifted(16, 0xAB);
    shifted.insert(shifted.end(), m.bin.bytes.begin(), m.bin.bytes.end());
    writeBytes(path.parent_path() / "first.bin", shifted.data(), shifted.size());
    m.json["buffers"] = Json::array({{{"byteLength", shifted.size()}, {"uri", "first.bin"}}, {{"byteLength", 144}}});
    m.json["bufferViews"][0]["buffer"] = 1;
    for (size_t v = 1; v < m.json["bufferViews"].size(); ++v)
        m.json["bufferViews"][v]["byteOffset"] = m.json["bufferViews"][v].value("byteOffset", 0) + 16;
    std::vector<unsigned char> bytes = glbBytes(m.json, m.bin.bytes);
    writeBytes(path, bytes.data(), bytes.size());
    expectHierarchyScene(loadGltf(path), path);
}

TEST_F(GltfLoaderTest, BadBinChunksAreInputErrors)
{
    TestModel m = testModel();
    Json json = m.json;
    json["buffers"][0]["byteLength"] = 148;  // the chunk has 144 bytes
    fs::path path = nextPath(".glb");
    std::vector<unsigned char> bytes = glbBytes(json, m.bin.bytes);
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "BIN chunk");

    json["buffers"][0]["byteLength"] = 144;
    bytes = glbBytes(json, {});
    path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "no BIN chunk");

    json["buffers"].push_back({{"byteLength", 0}});  // unused, but tinygltf copies it too
    bytes = glbBytes(json, m.bin.bytes);
    path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "byteLength 0");
    json["buffers"].erase(1);

    // The chunk after the JSON: too short, not BIN, or not a multiple of 4 bytes long.
    json["buffers"][0]["byteLength"] = 144;
    std::vector<unsigned char> good = glbBytes(json, m.bin.bytes);
    size_t chunk = good.size() - m.bin.bytes.size() - 8;
    auto put32 = [](std::vector<unsigned char>& b, size_t at, uint32_t v) {
        for (int i = 0; i < 4; ++i) b[at + i] = static_cast<unsigned char>(v >> (8 * i));
    };
    bytes = good;
    put32(bytes, chunk + 4, 0x12345678);
    path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "not BIN");
    bytes = good;
    put32(bytes, chunk, 142);
    path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "multiple of 4");
    bytes.resize(chunk + 10);
    put32(bytes, 8, static_cast<uint32_t>(bytes.size()));
    put32(bytes, chunk, 2);
    path = nextPath(".glb");
    writeBytes(path, bytes.data(), bytes.size());
    expectInputError(path, "shorter than 4 bytes");
}

TEST_F(GltfLoaderTest, LargeGlbLoadsLikeItsGltf)
{
    // Tens of MiB: large buffers take other paths (huge pages, reading beside the parse).
    constexpr uint32_t kSide = 720;
    Bin bin;
    std::vector<float> vertices;
    for (uint32_t y = 0; y < kSide; ++y) {
        for (uint32_t x = 0; x < kSide; ++x) {
            float h = std::sin(0.05f * static_cast<float>(x)) * std::cos(0.03f * static_cast<float>(y));
            vertices.insert(vertices.end(), {static_cast<float>(x), h, static_cast<float>(y), 0.0f, 1.0f, 0.0f});
        }
    }
    bin.bytes.resize(vertices.size() * sizeof(float));
    std::memcpy(bin.bytes.data(), vertices.data(), bin.bytes.size());
    size_t index_offset = bin.bytes.size();
    std::vector<uint32_t> indices;
    for (uint32_t y = 0; y + 1 < kSide; ++y) {
        for (uint32_t x = 0; x + 1 < kSide; ++x) {
            uint32_t v = y * kSide + x;
            indices.insert(indices.end(), {v, v + kSide, v + 1, v + 1, v + kSide, v + kSide + 1});
        }
    }
    bin.bytes.resize(index_offset + indices.size() * sizeof(uint32_t));
    std::memcpy(bin.bytes.data() + index_offset, indices.data(), indices.size() * sizeof(uint32_t));
    uint64_t vertex_count = uint64_t{kSide} * kSide;
    Json json = Json::parse(fmt::format(R"({{
      "asset": {{"version": "2.0"}},
      "scene": 0,
      "scenes": [{{"nodes": [0, 1]}}],
      "nodes": [{{"mesh": 0}}, {{"mesh": 0, "translation": [0, 10, 0]}}],
      "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "NORMAL": 1}}, "indices": 2}}]}}],
      "accessors": [
        {{"bufferView": 0, "componentType": 5126, "count": {0}, "type": "VEC3"}},
        {{"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": {0}, "type": "VEC3"}},
        {{"bufferView": 1, "componentType": 5125, "count": {1}, "type": "SCALAR"}}
      ],
      "bufferViews": [
        {{"buffer": 0, "byteLength": {2}, "byteStride": 24}},
        {{"buffer": 0, "byteOffset": {2}, "byteLength": {3}}}
      ],
      "buffers": [{{"byteLength": {4}}}]
    }})", vertex_count, indices.size(), index_offset, indices.size() * sizeof(uint32_t), bin.bytes.size()));
    Scene glb = loadGltf(writeGlb(json, bin));
    Scene gltf = loadGltf(writeGltf(json, bin));
    for (const Scene* scene : {&glb, &gltf}) {
        ASSERT_EQ(scene->meshes.size(), 1u);
        ASSERT_EQ(scene->objects.size(), 2u);
        EXPECT_EQ(scene->indices, indices);
        ASSERT_EQ(scene->vertices.size(), vertex_count);
        for (size_t v = 0; v < vertex_count; v += 997) {
            EXPECT_EQ(scene->vertices[v].position, glm::vec3(vertices[6 * v], vertices[6 * v + 1], vertices[6 * v + 2])) << v;
            EXPECT_EQ(scene->vertices[v].normal, glm::vec3(0, 1, 0)) << v;
        }
        auto far = static_cast<float>(kSide - 1);
        expectBounds(scene->objects[1].world_bounds, {0, 9, 0}, {far, 11, far}, 0.01f);
    }
    EXPECT_EQ(drawnTriangles(glb), 2 * indices.size() / 3);

    // Truncated or cut short, the large file still fails cleanly.
    fs::path path = writeGlb(json, bin);
    fs::resize_file(path, fs::file_size(path) - 4096);
    expectInputError(path, "truncated");
}

TEST_F(GltfLoaderTest, GeometryReadAfterItsMappedPagesAreLetGoIsTheSame)
{
    // Six meshes over the same 8 MiB of vertices, each with an accessor of its own on one
    // index bufferView: the loader lets the file's mapped pages go after every 64 MiB it
    // decodes, so the last meshes read pages that were dropped (and the vertex accessor's
    // cached place in the mapping) again.
    constexpr uint32_t kSide = 600, kMeshes = 6;
    Bin bin;
    std::vector<float> vertices;
    for (uint32_t y = 0; y < kSide; ++y)
        for (uint32_t x = 0; x < kSide; ++x)
            vertices.insert(vertices.end(), {float(x), std::sin(0.07f * float(x + y)), float(y), 0.0f, 1.0f, 0.0f});
    std::vector<uint32_t> indices;
    for (uint32_t y = 0; y + 1 < kSide; ++y)
        for (uint32_t x = 0; x + 1 < kSide; ++x) {
            uint32_t v = y * kSide + x;
            indices.insert(indices.end(), {v, v + kSide, v + 1, v + 1, v + kSide, v + kSide + 1});
        }
    size_t index_offset = vertices.size() * sizeof(float);
    bin.bytes.resize(index_offset + indices.size() * sizeof(uint32_t));
    std::memcpy(bin.bytes.data(), vertices.data(), index_offset);
    std::memcpy(bin.bytes.data() + index_offset, indices.data(), indices.size() * sizeof(uint32_t));
    Json json = Json::parse(fmt::format(R"({{
      "asset": {{"version": "2.0"}},
      "accessors": [
        {{"bufferView": 0, "componentType": 5126, "count": {0}, "type": "VEC3"}},
        {{"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": {0}, "type": "VEC3"}}
      ],
      "bufferViews": [
        {{"buffer": 0, "byteLength": {1}, "byteStride": 24}},
        {{"buffer": 0, "byteOffset": {1}, "byteLength": {2}}}
      ],
      "buffers": [{{"byteLength": {3}}}]
    }})", uint64_t{kSide} * kSide, index_offset, indices.size() * sizeof(uint32_t), bin.bytes.size()));
    for (uint32_t m = 0; m < kMeshes; ++m) {
        json["accessors"].push_back({{"bufferView", 1}, {"componentType", 5125}, {"count", indices.size()}, {"type", "SCALAR"}});
        json["meshes"].push_back({{"primitives", Json::array({{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}}, {"indices", 2 + m}}})}});
        json["nodes"].push_back({{"mesh", m}});
    }
    Scene scene = loadGltf(writeGlb(json, bin));
    ASSERT_EQ(scene.meshes.size(), kMeshes);
    for (const Mesh& mesh : scene.meshes) {
        ASSERT_EQ(mesh.vertex_count, uint64_t{kSide} * kSide);
        ASSERT_EQ(mesh.index_count, indices.size());
        EXPECT_TRUE(std::equal(indices.begin(), indices.end(), scene.indices.begin() + std::ptrdiff_t(mesh.first_index)));
        for (uint32_t v = 0; v < mesh.vertex_count; ++v) {
            const Vertex& got = scene.vertices[mesh.first_vertex + v];
            ASSERT_EQ(got.position, glm::vec3(vertices[6 * v], vertices[6 * v + 1], vertices[6 * v + 2])) << v;
        }
    }
}

// ---- sample models ---------------------------------------------------------------------------

class GltfSampleTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        ASSERT_TRUE(fs::is_directory(kSamples / "glTF2")) << "assimp-testmodels is not installed (launch/setup installs it)";
        spdlog::set_level(spdlog::level::err);
    }
    void TearDown() override { spdlog::set_level(spdlog::level::info); }
};

struct Expected {
    const char* file;
    size_t objects;
    size_t meshes;       // distinct (POSITION, NORMAL, indices, mode) accessor sets
    uint64_t triangles;  // drawn; both counted once from the JSON with a separate script
};

TEST_F(GltfSampleTest, SampleModelsLoadWithTheirTriangleCounts)
{
    const Expected kExpected[] = {
        {"2CylinderEngine-glTF-Binary/2CylinderEngine.glb", 115, 34, 121496},
        {"BoxTextured-glTF/BoxTextured.gltf", 1, 1, 12},
        {"BoxTextured-glTF-Binary/BoxTextured.glb", 1, 1, 12},
        {"BoxTextured-glTF-Embedded/BoxTextured.gltf", 1, 1, 12},
        {"BoxTextured-glTF-pbrSpecularGlossiness/BoxTextured.gltf", 1, 1, 12},
        {"BoxTexcoords-glTF/boxTexcoords.gltf", 1, 1, 12},
        {"ClearCoat-glTF/ClearCoatTest.gltf", 27, 10, 37116},  // primitives share accessors
        {"textureTransform/TextureTransformTest.gltf", 12, 1, 24},
        {"simple_skin/simple_skin.gltf", 1, 1, 8},
        {"cameras/Cameras.gltf", 1, 1, 2},
        {"glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf", 1, 1, 12},
        {"issue_3269/texcoord_crash.gltf", 5, 5, 10},
    };
    for (const Expected& e : kExpected) {
        fs::path path = kSamples / "glTF2" / e.file;
        SCOPED_TRACE(path.string());
        Scene scene = loadGltf(path);
        EXPECT_EQ(scene.objects.size(), e.objects);
        EXPECT_EQ(scene.meshes.size(), e.meshes);
        EXPECT_EQ(drawnTriangles(scene), e.triangles);
        expectUnitNormals(scene);
    }
}

TEST_F(GltfSampleTest, BoxWithBadNormalsGetsRecomputedOnes)
{
    Scene scene = loadGltf(kSamples / "glTF2/BoxBadNormals-glTF-Binary/BoxBadNormals.glb");
    EXPECT_EQ(drawnTriangles(scene), 12u);
    expectUnitNormals(scene);
}

TEST_F(GltfSampleTest, PrimitiveModes)
{
    // Generator files 00-03 and 07-10 hold only points and lines; the others two triangles.
    for (int i = 0; i <= 15; ++i) {
        fs::path path = kSamples / fmt::format("glTF2/glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_{:02}.gltf", i);
        SCOPED_TRACE(path.string());
        bool triangles = (i >= 4 && i <= 6) || i >= 11;
        if (triangles) {
            EXPECT_EQ(drawnTriangles(loadGltf(path)), 2u);
        } else {
            expectInputError(path, "no triangles");
        }
    }
}

TEST_F(GltfSampleTest, MalformedModelsAreInputErrors)
{
    const std::pair<const char*, const char*> kMalformed[] = {
        {"IndexOutOfRange/IndexOutOfRange.gltf", "index 0 is 255"},
        {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "index 0 is 65535"},
        {"MissingBin/BoxTextured.gltf", "BoxTextured0.bin"},
        {"RecursiveNodes/RecursiveNodes.gltf", "recursive"},
        {"SchemaFailures/sceneWrongType.gltf", "scene must be"},
        {"TestNoRootNode/NoScene.gltf", "scene 0 does not exist"},
        {"TestNoRootNode/SceneWithoutNodes.gltf", "no nodes"},
        // Its buffer is 514 bytes but three bufferViews reach to 1800.
        {"IncorrectVertexArrays/Cube.gltf", "runs past the end of buffer"},
        {"BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "NaN or infinite"},
        {"draco/2CylinderEngine.gltf", "KHR_draco_mesh_compression"},
        // Each breaks the schema somewhere, if only in a texture or a name.
        {"wrongTypes/badArray.gltf", "primitives must be an array"},
        {"wrongTypes/badExtension.gltf", "KHR_texture_transform must be an object"},
        {"wrongTypes/badNumber.gltf", "normalTexture"},
        {"wrongTypes/badObject.gltf", "pbrMetallicRoughness must be an object"},
        {"wrongTypes/badString.gltf", "name must be a string"},
        {"wrongTypes/badUint.gltf", "index must be a non-negative integer"},
    };
    for (const auto& [file, fragment] : kMalformed) {
        SCOPED_TRACE(file);
        expectInputError(kSamples / "glTF2" / file, fragment);
    }
}

TEST_F(GltfSampleTest, Gltf1FilesAreRejectedClearly)
{
    for (const auto& entry : fs::recursive_directory_iterator(kSamples / "glTF")) {
        std::string ext = entry.path().extension().string();
        if (ext != ".gltf" && ext != ".glb") continue;
        SCOPED_TRACE(entry.path().string());
        expectInputError(entry.path(), "glTF 1.0");
    }
}

}  // namespace
}  // namespace tessera
