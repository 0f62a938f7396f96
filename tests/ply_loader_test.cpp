// The PLY loader: ascii and both binary byte orders written by the tests, broken variants,
// and assimp's sample files where Debian's assimp-testmodels package is installed.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include "loader_expectations.h"
#include "loaders/ply_loader.h"
#include "util/error.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;

const fs::path kSamples = "/usr/share/assimp/models/PLY";

enum class Format { Ascii, Little, Big };

const char* formatName(Format format)
{
    switch (format) {
    case Format::Ascii: return "ascii";
    case Format::Little: return "binary_little_endian";
    case Format::Big: return "binary_big_endian";
    }
    return "";
}

// Writes a PLY body value by value in the chosen format; types are PLY type names.
class PlyBody {
public:
    explicit PlyBody(Format format, std::string eol = "\n") : format_(format), eol_(std::move(eol)) {}

    PlyBody& value(const std::string& type, double v)
    {
        if (format_ == Format::Ascii) {
            if (!text_.empty() && text_.back() != '\n') text_ += ' ';  // eol ends in '\n' 
            text_ += fmt::format("{}", v);
            return *this;
        }
        if (type == "char" || type == "int8") put(static_cast<int8_t>(v));
        else if (type == "uchar" || type == "uint8") put(static_cast<uint8_t>(v));
        else if (type == "short" || type == "int16") put(static_cast<int16_t>(v));
        else if (type == "ushort" || type == "uint16") put(static_cast<uint16_t>(v));
        else if (type == "int" || type == "int32") put(static_cast<int32_t>(v));
        else if (type == "uint" || type == "uint32") put(static_cast<uint32_t>(v));
        else if (type == "float" || type == "float32") put(static_cast<float>(v));
        else put(v);
        return *this;
    }

    PlyBody& raw(const std::string& text)
    {
        text_ += text;
        return *this;
    }

    PlyBody& endLine()
    {
        if (format_ == Format::Ascii) text_ += eol_;
        return *this;
    }

    const std::string& bytes() const { return text_; }

private:
    Format format_;
    std::string eol_;
    std::string text_;

    template <typename T>
    void put(T v)
    {
        unsigned char raw_bytes[sizeof(T)];
        std::memcpy(raw_bytes, &v, sizeof(T));
        bool little = std::endian::native == std::endian::little;
        if ((format_ == Format::Little) != little) std::reverse(raw_bytes, raw_bytes + sizeof(T));
        text_.append(reinterpret_cast<const char*>(raw_bytes), sizeof(T));
    }
};

struct Types {
    const char* position = "float";
    const char* count = "uchar";
    const char* index = "int";
};

// Five vertices (a unit quad and an apex), faces: the quad, a triangle, a 2-gon to skip.
// Extra properties, lists and elements around them must all be skipped by their types.
std::string testPly(Format format, Types types, bool normals, const std::string& eol = "\n")
{
    std::string h = "ply" + eol + fmt::format("format {} 1.0", formatName(format)) + eol + "comment written by the test" + eol +
                    "obj_info nothing here" + eol + "element vertex 5" + eol;
    h += fmt::format("property {} x", types.position) + eol + "property uchar red" + eol + "property float confidence" + eol;
    h += fmt::format("property {} y", types.position) + eol + fmt::format("property {} z", types.position) + eol;
    h += "property list uchar int vertex_tags" + eol;
    if (normals) h += "property float nx" + eol + "property float ny" + eol + "property float nz" + eol;
    h += "element material 0" + eol + "property float shininess" + eol;
    h += "element face 3" + eol + "property uchar flags" + eol;
    h += fmt::format("property list {} {} vertex_indices", types.count, types.index) + eol;
    h += "property list uchar float texcoord" + eol;
    h += "element edge 1" + eol + "property int vertex1" + eol + "property list ushort short path" + eol;
    h += "end_header" + eol;

    PlyBody body(format, eol);
    const double positions[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {1, 1, 2}};
    for (int v = 0; v < 5; ++v) {
        body.value(types.position, positions[v][0]).value("uchar", 200).value("float", 0.25);
        body.value(types.position, positions[v][1]).value(types.position, positions[v][2]);
        body.value("uchar", v % 3);
        for (int t = 0; t < v % 3; ++t) body.value("int", 7);
        if (normals) body.value("float", 0).value("float", 0).value("float", 2);
        body.endLine();
    }
    const std::vector<std::vector<int>> faces = {{0, 1, 2, 3}, {0, 1, 4}, {0, 1}};
    for (const auto& face : faces) {
        body.value("uchar", 1).value(types.count, static_cast<double>(face.size()));
        for (int i : face) body.value(types.index, i);
        body.value("uchar", 2).value("float", 0.5).value("float", 0.75).endLine();
    }
    body.value("int", 3).value("ushort", 2).value("short", -1).value("short", 4).endLine();
    return h + body.bytes();
}

void writeText(const fs::path& path, const std::string& text)
{
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    ASSERT_TRUE(out.good()) << path;
}

void expectInputError(const fs::path& path, const std::string& fragment = "")
{
    test::expectInputErrorFrom(loadPly, path, fragment);
}

void expectLoadsOrInputError(const fs::path& path)
{
    test::expectLoadsOrInputErrorFrom(loadPly, path);
}

void expectTestScene(const Scene& scene, const fs::path& path)
{
    EXPECT_EQ(scene.name, path.string());
    ASSERT_EQ(scene.meshes.size(), 1u);
    ASSERT_EQ(scene.objects.size(), 1u);
    EXPECT_EQ(scene.meshes[0].vertex_count, 5u);
    // The quad fans into two triangles; the 2-gon is dropped.
    EXPECT_EQ(scene.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 1, 4}));
    EXPECT_EQ(scene.vertices[4].position, glm::vec3(1, 1, 2));
    EXPECT_EQ(scene.objects[0].world_bounds.min, glm::vec3(0, 0, 0));
    EXPECT_EQ(scene.objects[0].world_bounds.max, glm::vec3(1, 1, 2));
    EXPECT_EQ(scene.objects[0].transform, glm::mat4(1.0f));
    for (const Vertex& v : scene.vertices) EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5f);
}

class PlyLoaderTest : public ::testing::Test {
protected:
    fs::path dir_;
    int files_ = 0;

    void SetUp() override
    {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        std::string name = fmt::format("tessera-ply-{}-{}-{}", getpid(), info->test_suite_name(), info->name());
        std::replace(name.begin(), name.end(), '/', '_');
        dir_ = fs::temp_directory_path() / name;
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        spdlog::set_level(spdlog::level::err);  // skipped 2-gons are expected here
    }

    void TearDown() override
    {
        spdlog::set_level(spdlog::level::info);
        std::error_code ec;
        fs::remove_all(dir_, ec);
    }

    fs::path write(const std::string& text)
    {
        fs::path path = dir_ / fmt::format("case{}.ply", files_++);
        writeText(path, text);
        return path;
    }
};

struct FormatCase {
    Format format;
    Types types;
};

void PrintTo(const FormatCase& c, std::ostream* os)
{
    *os << formatName(c.format) << " " << c.types.position << " list " << c.types.count << " " << c.types.index;
}

class PlyFormatTest : public PlyLoaderTest, public ::testing::WithParamInterface<FormatCase> {};

TEST_P(PlyFormatTest, LoadsQuadAndTriangleSkippingEverythingElse)
{
    const FormatCase& c = GetParam();
    fs::path path = write(testPly(c.format, c.types, false));
    Scene scene = loadPly(path);
    expectTestScene(scene, path);
    // No normals in the file: computed, the quad's facing +Z.
    EXPECT_NEAR(scene.vertices[3].normal.z, 1.0f, 1e-6f);
}

TEST_P(PlyFormatTest, FileNormalsAreNormalized)
{
    const FormatCase& c = GetParam();
    fs::path path = write(testPly(c.format, c.types, true));
    Scene scene = loadPly(path);
    expectTestScene(scene, path);
    for (const Vertex& v : scene.vertices) EXPECT_EQ(v.normal, glm::vec3(0, 0, 1));
}

TEST_P(PlyFormatTest, CrlfLineEndings)
{
    const FormatCase& c = GetParam();
    fs::path path = write(testPly(c.format, c.types, false, "\r\n"));
    expectTestScene(loadPly(path), path);
}

TEST_P(PlyFormatTest, EveryTruncationFailsCleanly)
{
    const FormatCase& c = GetParam();
    std::string text = testPly(c.format, c.types, true);
    fs::path path = write(text);
    // Shrinking in place is far cheaper than rewriting the file (ext4 flushes rewrites).
    for (size_t length = text.size(); length-- > 0;) {
        fs::resize_file(path, length);
        SCOPED_TRACE(length);
        expectLoadsOrInputError(path);
        if (HasFatalFailure()) return;
    }
}

INSTANTIATE_TEST_SUITE_P(Formats, PlyFormatTest,
                         ::testing::Values(FormatCase{Format::Ascii, {}}, FormatCase{Format::Little, {}},
                                           FormatCase{Format::Big, {}},
                                           FormatCase{Format::Little, {"double", "ushort", "uint"}},
                                           FormatCase{Format::Big, {"double", "uint8", "uint16"}},
                                           FormatCase{Format::Big, {"short", "int", "uchar"}},
                                           FormatCase{Format::Ascii, {"int32", "uint32", "uint8"}}));

TEST_F(PlyLoaderTest, VertexIndexNameAndFacesBeforeVertices)
{
    fs::path path = write(
        "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar uint vertex_index\n"
        "element vertex 3\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
        "3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n");
    Scene scene = loadPly(path);
    EXPECT_EQ(scene.indices, (std::vector<uint32_t>{0, 1, 2}));
    EXPECT_EQ(scene.vertices[1].position, glm::vec3(1, 0, 0));
}

TEST_F(PlyLoaderTest, TrailingBlanksAndBareHeaderLinesAreTolerated)
{
    // As in cube.ply and Wuson.ply from real exporters.
    fs::path path = write(
        "ply\nformat ascii 1.0   \nCreated by some exporter without a comment keyword\nelement vertex 3   \n"
        "property float x \nproperty float y\nproperty float z\nelement face 1\n"
        "property list uchar int vertex_indices \nend_header\n0 0 0\n+1 0 0\n0 1e0 0\n3 0 1 2\n");
    EXPECT_EQ(loadPly(path).indices.size(), 3u);
}

TEST_F(PlyLoaderTest, PropertylessElementWithHugeCountIsSkipped)
{
    fs::path path = write(
        "ply\nformat binary_little_endian 1.0\nelement nothing 99999999999999\n"
        "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n" +
        [] {
            PlyBody body(Format::Little);
            for (float v : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) body.value("float", v);
            body.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2);
            return body.bytes();
        }());
    EXPECT_EQ(loadPly(path).indices.size(), 3u);
}

// ---- broken files ----------------------------------------------------------------------------

const std::string kHeader3 =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST_F(PlyLoaderTest, MissingOrUnreadableFileIsAnInputError)
{
    expectInputError(dir_ / "nope.ply", "No such file");
    fs::create_directories(dir_ / "folder.ply");
    expectInputError(dir_ / "folder.ply", "directory");
    expectInputError(write(""), "does not start with \"ply\"");
}

TEST_F(PlyLoaderTest, BadHeadersAreInputErrors)
{
    expectInputError(write("plyx\nformat ascii 1.0\nend_header\n"), "does not start");
    expectInputError(write("solid cube\nfacet normal 0 0 1\n"), "does not start");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 0\n"), "end_header");
    expectInputError(write("ply\nformat utf8 1.0\nend_header\n"), "unknown format");
    expectInputError(write("ply\nelement vertex 1\nend_header\n"), "no format");
    expectInputError(write("ply\nformat ascii 1.0\nproperty float x\nend_header\n"), "property before any element");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n"), "float128");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\nend_header\n"), "count type");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex -1\nend_header\n"), "not a valid count");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 18446744073709551616\nend_header\n"), "not a valid count");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n"),
                     "no z property");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar int corners\nend_header\n0 0 0\n1 0\n"),
                     "vertex_indices");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "element face 1\nproperty list uchar float vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                     "not an integer type");
}

TEST_F(PlyLoaderTest, CountsBeyondTheFileSizeAreRejectedBeforeAllocating)
{
    expectInputError(write("ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nproperty float x\n"
                           "property float y\nproperty float z\nend_header\n0123456789"),
                     "99999999999");
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
                           "property float z\nend_header\n0 0 0\n"),
                     "4000000000");
    // A list length of 2^32 - 1 in a file of a few bytes.
    PlyBody body(Format::Little);
    for (int i = 0; i < 9; ++i) body.value("float", static_cast<float>(i % 2));
    body.value("uint", 4294967295.0).value("int", 0);
    expectInputError(write("ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nelement face 1\nproperty list uint int vertex_indices\nend_header\n" +
                           body.bytes()),
                     "ends early");
}

TEST_F(PlyLoaderTest, OutOfRangeIndicesAreInputErrors)
{
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"), "out of range");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"), "out of range");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1 99999999999\n"), "out of range");
}

TEST_F(PlyLoaderTest, NanAndInfinitePositionsAreInputErrors)
{
    expectInputError(write(kHeader3 + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n"), "NaN");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 inf\n3 0 1 2\n"), "NaN or infinite");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 1e300\n3 0 1 2\n"), "NaN or infinite");
    PlyBody body(Format::Big);
    for (int i = 0; i < 9; ++i) body.value("float", i == 4 ? std::numeric_limits<double>::quiet_NaN() : 0.0);
    body.value("uchar", 3).value("int", 0).value("int", 1).value("int", 2);
    std::string header = kHeader3;
    header.replace(header.find("ascii"), 5, "binary_big_endian");
    expectInputError(write(header + body.bytes()), "vertex 1 has a NaN");
}

TEST_F(PlyLoaderTest, BadDataAreInputErrors)
{
    expectInputError(write(kHeader3 + "0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n"), "not a number");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n3.5 0 1 2\n"), "not an integer");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n"), "ends early");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n"), "declares 3 items");
}

TEST_F(PlyLoaderTest, NoFacesIsAnInputError)
{
    expectInputError(write("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                           "end_header\n0 0 0\n1 0 0\n0 1 0\n"),
                     "no faces");
    expectInputError(write(kHeader3 + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n"), "no faces");  // only a 2-gon
    expectInputError(write("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n"),
                     "no vertex element");
}

// ---- sample files ----------------------------------------------------------------------------

class PlySampleTest : public ::testing::Test {
protected:
    void SetUp() override
    {
        ASSERT_TRUE(fs::is_directory(kSamples)) << "assimp-testmodels is not installed (launch/setup installs it)";
        spdlog::set_level(spdlog::level::err);
    }
    void TearDown() override { spdlog::set_level(spdlog::level::info); }
};

TEST_F(PlySampleTest, SampleFilesLoadWithTheirTriangleCounts)
{
    const std::pair<const char*, size_t> kExpected[] = {
        {"Wuson.ply", 3732},   // ascii, triangles, header line without "comment"
        {"cube.ply", 12},      // ascii quads, float32/uint8/int32 type names
        {"cube_binary.ply", 12},
        {"cube_uv.ply", 12},
        {"float-color.ply", 1},
    };
    for (const auto& [file, triangles] : kExpected) {
        SCOPED_TRACE(file);
        Scene scene = loadPly(kSamples / file);
        EXPECT_EQ(scene.indices.size() / 3, triangles);
        for (const Vertex& v : scene.vertices) EXPECT_NEAR(glm::length(v.normal), 1.0f, 1e-5f);
    }
    EXPECT_EQ(loadPly(kSamples / "Wuson.ply").vertices.size(), 11184u);
}

TEST_F(PlySampleTest, UnusableSampleFilesAreInputErrors)
{
    expectInputError(kSamples / "points.ply", "no faces");
    // 70051 vertices of 31 bytes do not fit in its 2171512 bytes of data: truncated.
    expectInputError(kSamples / "pond.0.ply", "70051");
    // Declares a list in the vertex element that the rows do not hold.
    expectInputError(kSamples / "issue623.ply", "not an integer");
}

}  // namespace
}  // namespace tessera
