#include "loaders/gltf_loader.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <new>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "loaders/gltf_types.h"
#include "loaders/tinygltf.h"
#include "util/error.h"
#include "util/huge_pages.h"
#include "util/text.h"
#include "util/time.h"
#include "util/file.h"
#include "util/mapped_file.h"

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace tessera {
namespace {

using Json = nlohmann::json;

constexpr uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kGlbChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kGlbChunkBin = 0x004E4942;   // "BIN\0"
constexpr size_t kGlbHeaderSize = 12;
constexpr size_t kGlbChunkHeaderSize = 8;
// tinygltf copies nested JSON (extras) recursively; deep nesting must not reach it.
constexpr int kMaxJsonDepth = 64;
// Node graphs this deep are broken or hostile, not CAD assemblies.
constexpr uint32_t kMaxNodeDepth = 1000;
// Elements of a sparse accessor without a bufferView take memory the file does not pay for.
constexpr size_t kMaxUnbackedElements = size_t{1} << 22;
// Decoded geometry may be this many times the file's binary data (quantized data and
// strips expand), plus a fixed allowance.
constexpr uint64_t kBudgetPerDataByte = 16;
constexpr uint64_t kBudgetBase = uint64_t{256} << 20;
constexpr uint64_t kMaxJsonInteger = uint64_t{1} << 53;
constexpr uint32_t kDefaultColor = packColor(0.8f, 0.8f, 0.8f);
// The scene's arrays are reserved 1/kAppendRoom larger than the file's geometry (reserveScene).
constexpr uint64_t kAppendRoom = 32;
// Mapped input pages are let go each time this much geometry has been decoded from them.
constexpr uint64_t kReleaseInputEvery = uint64_t{64} << 20;


[[noreturn]] void fail(const std::string& source, std::string_view problem)
{
    throw InputError(oneLine(source) + ": " + oneLine(problem));
}


// Resizes a vector about to be overwritten whole, large ones on huge pages.
template <typename T>
void resizeLarge(std::vector<T>& v, size_t size)
{
    if (size > v.capacity()) {
        v.clear();
        v.reserve(size);
        adviseHugePages(v.data(), size * sizeof(T));
    }
    v.resize(size);
}

// Reads exactly `size` bytes at `offset`; false if the file has fewer.
bool readAt(std::ifstream& in, uint64_t offset, void* data, size_t size)
{
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset));
    if (!in) return false;
    in.read(static_cast<char*>(data), static_cast<std::streamsize>(size));
    return static_cast<size_t>(in.gcount()) == size;
}

// Reads a regular file whole into the buffer that `allocate(size)` returns.
template <typename Allocate>
bool readRegularFile(const std::filesystem::path& path, Allocate&& allocate, std::string& error)
{
    std::ifstream in;
    uint64_t size = 0;
    if (!openRegularFile(path, in, size, error)) return false;
    unsigned char* data = allocate(static_cast<size_t>(size));
    if (!readAt(in, 0, data, static_cast<size_t>(size))) {
        error = "read error";
        return false;
    }
    return true;
}

uint32_t readLe32(const unsigned char* p)
{
    return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
}

// ---- reading the file -----------------------------------------------------------------------

// A glTF file as read so far: its JSON, and where a GLB keeps its BIN chunk. The BIN chunk is
// not read but mapped (see MappedBuffers).
struct GltfFile {
    std::ifstream in;
    uint64_t size = 0;
    bool binary = false;
    std::string json;  // the whole text of a .gltf, the JSON chunk of a GLB
    bool has_bin = false;
    uint64_t bin_offset = 0;  // of the BIN chunk's data in the file
    uint64_t bin_length = 0;
    // What tinygltf rejects about the chunk after the JSON; reported where tinygltf would.
    std::string bin_problem;
};

[[noreturn]] void failRead(const std::string& source)
{
    fail(source, "cannot read file: read error");
}

// Checks the GLB container ourselves: tinygltf trusts chunk lengths further than the data goes.
void readGlb(GltfFile& file, const unsigned char* head, size_t head_size, const std::string& source)
{
    if (head_size < kGlbHeaderSize + kGlbChunkHeaderSize) fail(source, "truncated glTF binary header");
    uint32_t version = readLe32(head + 4);
    if (version == 1) fail(source, "glTF 1.0 binary files are not supported (only glTF 2.0)");
    if (version != 2) fail(source, fmt::format("unsupported glTF binary version {}", version));
    uint64_t length = readLe32(head + 8);
    if (length > file.size) fail(source, fmt::format("truncated: the header says {} bytes but the file has {}", length, file.size));
    uint64_t json_length = readLe32(head + 12);
    if (readLe32(head + 16) != kGlbChunkJson) fail(source, "the first GLB chunk is not JSON");
    uint64_t json_end = kGlbHeaderSize + kGlbChunkHeaderSize + json_length;
    if (json_end > length) fail(source, "truncated: the JSON chunk runs past the end of the file");
    if (json_length == 0) file.bin_problem = "the JSON chunk is empty";
    if (json_end < length) {
        if (length - json_end < kGlbChunkHeaderSize) fail(source, "truncated GLB chunk header");
        unsigned char chunk[kGlbChunkHeaderSize];
        if (!readAt(file.in, json_end, chunk, sizeof(chunk))) failRead(source);
        uint64_t bin_length = readLe32(chunk);
        bool is_bin = readLe32(chunk + 4) == kGlbChunkBin;
        if (is_bin && json_end + kGlbChunkHeaderSize + bin_length > length)
            fail(source, "truncated: the BIN chunk runs past the end of the file");
        // The checks LoadBinaryFromMemory made of the second chunk.
        auto problem = [&]() -> std::string {
            if (length - json_end < kGlbChunkHeaderSize + 4) return "the chunk after the JSON chunk is shorter than 4 bytes";
            if (!is_bin) return "the chunk after the JSON chunk is not BIN";
            if (bin_length < 4) return fmt::format("the BIN chunk is {} bytes, less than 4", bin_length);
            if (bin_length % 4 != 0) return fmt::format("the BIN chunk length {} is not a multiple of 4", bin_length);
            return {};
        };
        if (file.bin_problem.empty()) file.bin_problem = problem();
        if (file.bin_problem.empty()) {
            file.has_bin = true;
            file.bin_offset = json_end + kGlbChunkHeaderSize;
            file.bin_length = bin_length;
        }
    }
    if (length > std::numeric_limits<unsigned int>::max()) fail(source, "GLB files over 4 GiB are not supported");
    file.json.resize(static_cast<size_t>(json_length));
    if (!readAt(file.in, kGlbHeaderSize + kGlbChunkHeaderSize, file.json.data(), file.json.size())) failRead(source);
}

GltfFile readGltfFile(const std::filesystem::path& path, const std::string& source)
{
    GltfFile file;
    std::string error;
    if (!openRegularFile(path, file.in, file.size, error)) fail(source, "cannot read file: " + error);
    unsigned char head[kGlbHeaderSize + kGlbChunkHeaderSize] = {};
    auto head_size = static_cast<size_t>(std::min<uint64_t>(file.size, sizeof(head)));
    if (!readAt(file.in, 0, head, head_size)) failRead(source);
    file.binary = head_size >= 4 && readLe32(head) == kGlbMagic;
    if (file.binary) {
        readGlb(file, head, head_size, source);
    } else {
        if (file.size > std::numeric_limits<unsigned int>::max()) fail(source, "glTF files over 4 GiB are not supported");
        file.json.resize(static_cast<size_t>(file.size));
        if (!readAt(file.in, 0, file.json.data(), file.json.size())) failRead(source);
    }
    return file;
}

// The URIs tinygltf resolves are percent-decoded first, as here (tinygltf's dlib::urldecode).
std::string urlDecode(std::string_view uri)
{
    auto hex = [](unsigned char c) -> unsigned {
        if (c >= '0' && c <= '9') return c - '0';
        if (c >= 'a' && c <= 'f') return c - 'a' + 10u;
        if (c >= 'A' && c <= 'F') return c - 'A' + 10u;
        return 0;
    };
    std::string out;
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '+') {
            out += ' ';
        } else if (uri[i] == '%' && uri.size() > i + 2) {
            out += static_cast<char>(((hex(static_cast<unsigned char>(uri[i + 1])) << 4) | hex(static_cast<unsigned char>(uri[i + 2]))) & 0xFF);
            i += 2;
        } else {
            out += uri[i];
        }
    }
    return out;
}

// Where the loader finds each buffer's bytes. Buffers in a GLB's BIN chunk or in files of
// their own are mapped (util/mapped_file.h), never copied, so that a file of several GiB is
// not held in memory while it is read: tinygltf is handed each such buffer under a made-up
// uri with a byteLength of 1, which the file callbacks answer with one byte. Buffers in data:
// URIs (part of the JSON, so small) are what tinygltf decoded.
struct MappedBuffers {
    std::string name;  // the made-up uri is name + buffer index; no URI in the file contains name
    std::vector<std::optional<std::span<const unsigned char>>> mapped;  // by buffer index
    std::vector<MappedFile> files;  // what the mapped buffers lie in
    std::optional<size_t> glb;      // the GLB itself among `files`, once a buffer of its BIN chunk is mapped

    // The buffer whose made-up uri is the last component of `path`, or -1.
    int bufferOf(const std::string& path) const
    {
        if (name.empty()) return -1;
        size_t at = path.rfind(name);
        if (at == std::string::npos || (at > 0 && path[at - 1] != '/')) return -1;
        std::string_view digits = std::string_view(path).substr(at + name.size());
        if (digits.empty() || digits.size() > 9 || !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
            return -1;
        size_t index = std::stoul(std::string(digits));
        return index < mapped.size() && mapped[index] ? static_cast<int>(index) : -1;
    }

    // Every buffer's bytes, by index: mapped, or as tinygltf loaded them.
    std::vector<std::span<const unsigned char>> bytes(const tinygltf::Model& model, const std::string& source) const
    {
        if (model.buffers.size() != mapped.size() && !mapped.empty())
            fail(source, fmt::format("tinygltf read {} buffers where the JSON has {}", model.buffers.size(), mapped.size()));
        std::vector<std::span<const unsigned char>> out;
        for (size_t b = 0; b < model.buffers.size(); ++b)
            out.push_back(b < mapped.size() && mapped[b] ? *mapped[b] : std::span<const unsigned char>(model.buffers[b].data));
        return out;
    }

    // Drops the pages read so far (they are read again if needed): see MappedFile::release.
    void release() const
    {
        for (const MappedFile& file : files) file.release();
    }
};

// ---- tinygltf callbacks ----------------------------------------------------------------------

bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*)
{
    return true;  // textures are not drawn
}

bool fileExists(const std::string& path, void* user)
{
    if (static_cast<const MappedBuffers*>(user)->bufferOf(path) >= 0) return true;
    std::error_code ec;
    return std::filesystem::is_regular_file(path, ec);
}

std::string expandFilePath(const std::string& path, void*)
{
    return path;  // the default runs wordexp() on URIs from the file
}

bool isImagePath(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const char* image : {".png", ".jpg", ".jpeg", ".ktx", ".ktx2", ".webp", ".dds", ".basis", ".gif", ".bmp"}) {
        if (ext == image) return true;
    }
    return false;
}

bool readWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user)
{
    // A mapped buffer: the loader reads it from its mapping, tinygltf gets the one byte it was told of.
    if (static_cast<const MappedBuffers*>(user)->bufferOf(path) >= 0) {
        out->assign(1, 0);
        return true;
    }
    // Images are never decoded: hand back nothing, which tinygltf treats as a missing texture.
    if (isImagePath(path)) {
        out->clear();
        return true;
    }
    std::string error;
    auto allocate = [out](size_t size) {
        resizeLarge(*out, size);
        return out->data();
    };
    if (readRegularFile(path, allocate, error)) return true;
    if (err) *err = error;
    return false;
}

bool writeWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*)
{
    if (err) *err = "writing is disabled";
    return false;
}

// ---- JSON checks -----------------------------------------------------------------------------

Json parseJson(std::string_view text, const std::string& source)
{
    if (jsonDepth(text) > kMaxJsonDepth) fail(source, fmt::format("JSON is nested deeper than {} levels", kMaxJsonDepth));
    try {
        return Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
        fail(source, std::string("invalid JSON: ") + e.what());
    }
}

// glTF 1.0 keyed its top-level collections by name; 2.0 uses arrays.
bool looksLikeGltf1(const Json& root)
{
    for (const char* key : {"scenes", "nodes", "meshes", "accessors", "buffers"}) {
        auto it = root.find(key);
        if (it != root.end() && it->is_object()) return true;
    }
    return false;
}

void checkVersion(const Json& root, const std::string& source)
{
    if (!root.is_object()) fail(source, "the glTF JSON is not an object");
    const Json* version = nullptr;
    if (auto asset = root.find("asset"); asset != root.end() && asset->is_object()) {
        if (auto v = asset->find("version"); v != asset->end()) version = &*v;
    }
    bool gltf1 = looksLikeGltf1(root);
    if (version && version->is_number()) gltf1 = gltf1 || version->get<double>() < 2.0;
    if (version && version->is_string()) gltf1 = gltf1 || version->get<std::string>().starts_with("1");
    if (gltf1) fail(source, "glTF 1.0 is not supported (only glTF 2.0)");
    if (!version || !version->is_string()) fail(source, "asset.version is missing or not a string");
    if (!version->get<std::string>().starts_with("2.")) fail(source, fmt::format("unsupported glTF version \"{}\"", version->get<std::string>()));
}

enum class Kind { Index, Unsigned, Integer, Number, Bool, String, Object, IndexArray, NumberArray, StringArray, ObjectArray, Any };

struct Field {
    const char* key;
    Kind kind;
    bool required = false;
    size_t size = 0;  // NumberArray: the exact length, 0 for any
};

// Checks the JSON types of the glTF schema: tinygltf silently drops optional values of the
// wrong type, which would turn a broken file into a quietly different scene.
class SchemaChecker {
public:
    explicit SchemaChecker(const std::string& source) : source_(source) {}

    void check(const Json& root)
    {
        fields(root, "glTF",
               {{"asset", Kind::Object, true}, {"scene", Kind::Index}, {"extensionsUsed", Kind::StringArray},
                {"extensionsRequired", Kind::StringArray}, {"extras", Kind::Any}});
        for (const char* key : {"scenes", "nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "textures",
                                "images", "samplers", "cameras", "skins", "animations"})
            fields(root, "glTF", {{key, Kind::ObjectArray}});
        each(root, "scenes", [&](const Json& o, const std::string& at) { fields(o, at, {{"nodes", Kind::IndexArray}}); });
        each(root, "nodes", [&](const Json& o, const std::string& at) { checkNode(o, at); });
        each(root, "meshes", [&](const Json& o, const std::string& at) { checkMesh(o, at); });
        each(root, "accessors", [&](const Json& o, const std::string& at) { checkAccessor(o, at); });
        each(root, "bufferViews", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"buffer", Kind::Index, true}, {"byteOffset", Kind::Unsigned}, {"byteLength", Kind::Unsigned, true},
                           {"byteStride", Kind::Unsigned}, {"target", Kind::Integer}});
        });
        each(root, "buffers", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"byteLength", Kind::Unsigned, true}, {"uri", Kind::String}});
        });
        each(root, "materials", [&](const Json& o, const std::string& at) { checkMaterial(o, at); });
        each(root, "textures", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"sampler", Kind::Index}, {"source", Kind::Index}});
        });
        each(root, "images", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"uri", Kind::String}, {"mimeType", Kind::String}, {"bufferView", Kind::Index}});
        });
        each(root, "samplers", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"magFilter", Kind::Integer}, {"minFilter", Kind::Integer}, {"wrapS", Kind::Integer}, {"wrapT", Kind::Integer}});
        });
        each(root, "cameras", [&](const Json& o, const std::string& at) { fields(o, at, {{"type", Kind::String, true}}); });
        each(root, "skins", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"joints", Kind::IndexArray, true}, {"skeleton", Kind::Index}, {"inverseBindMatrices", Kind::Index}});
        });
        each(root, "animations", [&](const Json& o, const std::string& at) {
            fields(o, at, {{"channels", Kind::ObjectArray, true}, {"samplers", Kind::ObjectArray, true}});
        });
        if (auto asset = root.find("asset"); asset != root.end())
            fields(*asset, "asset", {{"version", Kind::String, true}, {"minVersion", Kind::String}, {"generator", Kind::String}});
    }

private:
    const std::string& source_;

    [[noreturn]] void wrongType(const std::string& at, const char* key, std::string_view expected) const
    {
        fail(source_, fmt::format("{}.{} must be {}", at, key, expected));
    }

    static bool isUnsigned(const Json& v, uint64_t max)
    {
        if (v.is_number_unsigned()) return v.get<uint64_t>() <= max;
        return v.is_number_integer() && v.get<int64_t>() >= 0 && static_cast<uint64_t>(v.get<int64_t>()) <= max;
    }

    static bool allOf(const Json& v, bool (*test)(const Json&))
    {
        return v.is_array() && std::all_of(v.begin(), v.end(), test);
    }

    void checkKind(const Json& v, const std::string& at, const Field& f) const
    {
        constexpr auto kMaxIndex = static_cast<uint64_t>(std::numeric_limits<int>::max());
        switch (f.kind) {
        case Kind::Index:
            if (!isUnsigned(v, kMaxIndex)) wrongType(at, f.key, "a non-negative integer index");
            break;
        case Kind::Unsigned:
            if (!isUnsigned(v, kMaxJsonInteger)) wrongType(at, f.key, "a non-negative integer");
            break;
        case Kind::Integer:
            if (!v.is_number_integer()) wrongType(at, f.key, "an integer");
            break;
        case Kind::Number:
            if (!v.is_number()) wrongType(at, f.key, "a number");
            break;
        case Kind::Bool:
            if (!v.is_boolean()) wrongType(at, f.key, "a boolean");
            break;
        case Kind::String:
            if (!v.is_string()) wrongType(at, f.key, "a string");
            break;
        case Kind::Object:
            if (!v.is_object()) wrongType(at, f.key, "an object");
            break;
        case Kind::IndexArray:
            if (!allOf(v, [](const Json& e) { return isUnsigned(e, kMaxIndex); }))
                wrongType(at, f.key, "an array of non-negative integer indices");
            break;
        case Kind::NumberArray:
            if (!allOf(v, [](const Json& e) { return e.is_number(); }) || (f.size != 0 && v.size() != f.size))
                wrongType(at, f.key, f.size ? fmt::format("an array of {} numbers", f.size) : std::string("an array of numbers"));
            break;
        case Kind::StringArray:
            if (!allOf(v, [](const Json& e) { return e.is_string(); })) wrongType(at, f.key, "an array of strings");
            break;
        case Kind::ObjectArray:
            if (!allOf(v, [](const Json& e) { return e.is_object(); })) wrongType(at, f.key, "an array of objects");
            break;
        case Kind::Any:
            break;
        }
    }

    // Checks the listed members of `object` plus what every glTF object may carry.
    void fields(const Json& object, const std::string& at, std::initializer_list<Field> list) const
    {
        for (const Field& f : list) {
            auto it = object.find(f.key);
            if (it == object.end()) {
                if (f.required) fail(source_, fmt::format("{}.{} is missing", at, f.key));
                continue;
            }
            checkKind(*it, at, f);
        }
        if (auto name = object.find("name"); name != object.end() && !name->is_string()) wrongType(at, "name", "a string");
        if (auto ext = object.find("extensions"); ext != object.end()) {
            if (!ext->is_object()) wrongType(at, "extensions", "an object");
            for (auto e = ext->begin(); e != ext->end(); ++e) {
                if (!e->is_object()) fail(source_, fmt::format("{}.extensions.{} must be an object", at, e.key()));
            }
        }
    }

    template <typename Check>
    void each(const Json& root, const char* key, Check&& check) const
    {
        auto array = root.find(key);
        if (array == root.end()) return;
        for (size_t i = 0; i < array->size(); ++i) check((*array)[i], fmt::format("{}[{}]", key, i));
    }

    void checkNode(const Json& node, const std::string& at) const
    {
        fields(node, at,
               {{"children", Kind::IndexArray}, {"mesh", Kind::Index}, {"camera", Kind::Index}, {"skin", Kind::Index},
                {"matrix", Kind::NumberArray, false, 16}, {"translation", Kind::NumberArray, false, 3},
                {"rotation", Kind::NumberArray, false, 4}, {"scale", Kind::NumberArray, false, 3},
                {"weights", Kind::NumberArray}});
    }

    void checkMesh(const Json& mesh, const std::string& at) const
    {
        fields(mesh, at, {{"primitives", Kind::ObjectArray, true}, {"weights", Kind::NumberArray}});
        const Json& primitives = mesh["primitives"];
        for (size_t p = 0; p < primitives.size(); ++p) {
            const Json& primitive = primitives[p];
            std::string where = fmt::format("{}.primitives[{}]", at, p);
            fields(primitive, where,
                   {{"attributes", Kind::Object, true}, {"indices", Kind::Index}, {"material", Kind::Index},
                    {"mode", Kind::Index}, {"targets", Kind::ObjectArray}});
            const Json& attributes = primitive["attributes"];
            for (auto a = attributes.begin(); a != attributes.end(); ++a) {
                if (!isUnsigned(*a, static_cast<uint64_t>(std::numeric_limits<int>::max())))
                    fail(source_, fmt::format("{}.attributes.{} must be a non-negative integer index", where, a.key()));
            }
        }
    }

    void checkAccessor(const Json& accessor, const std::string& at) const
    {
        fields(accessor, at,
               {{"bufferView", Kind::Index}, {"byteOffset", Kind::Unsigned}, {"componentType", Kind::Integer, true},
                {"count", Kind::Unsigned, true}, {"type", Kind::String, true}, {"normalized", Kind::Bool},
                {"min", Kind::NumberArray}, {"max", Kind::NumberArray}, {"sparse", Kind::Object}});
        auto sparse = accessor.find("sparse");
        if (sparse == accessor.end()) return;
        std::string where = at + ".sparse";
        fields(*sparse, where, {{"count", Kind::Index, true}, {"indices", Kind::Object, true}, {"values", Kind::Object, true}});
        fields((*sparse)["indices"], where + ".indices",
               {{"bufferView", Kind::Index, true}, {"byteOffset", Kind::Index}, {"componentType", Kind::Integer, true}});
        fields((*sparse)["values"], where + ".values", {{"bufferView", Kind::Index, true}, {"byteOffset", Kind::Index}});
    }

    void checkTextureInfo(const Json& material, const std::string& at, const char* key) const
    {
        auto info = material.find(key);
        if (info == material.end()) return;
        if (!info->is_object()) wrongType(at, key, "an object");
        fields(*info, at + "." + key,
               {{"index", Kind::Index, true}, {"texCoord", Kind::Index}, {"scale", Kind::Number}, {"strength", Kind::Number}});
    }

    void checkMaterial(const Json& material, const std::string& at) const
    {
        fields(material, at,
               {{"pbrMetallicRoughness", Kind::Object}, {"emissiveFactor", Kind::NumberArray, false, 3},
                {"alphaMode", Kind::String}, {"alphaCutoff", Kind::Number}, {"doubleSided", Kind::Bool}});
        for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) checkTextureInfo(material, at, key);
        auto pbr = material.find("pbrMetallicRoughness");
        if (pbr == material.end()) return;
        std::string where = at + ".pbrMetallicRoughness";
        fields(*pbr, where,
               {{"baseColorFactor", Kind::NumberArray, false, 4}, {"metallicFactor", Kind::Number},
                {"roughnessFactor", Kind::Number}});
        for (const char* key : {"baseColorTexture", "metallicRoughnessTexture"}) checkTextureInfo(*pbr, where, key);
    }
};

bool contains(const Json& root, const char* list, const std::string& extension)
{
    auto it = root.find(list);
    return it != root.end() && std::any_of(it->begin(), it->end(), [&](const Json& e) { return e == extension; });
}

void checkExtensions(const Json& root, const std::string& source)
{
    for (const char* compression : {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_meshopt_compression"}) {
        if (contains(root, "extensionsRequired", compression) || contains(root, "extensionsUsed", compression))
            fail(source, fmt::format("compressed meshes ({}) are not supported", compression));
    }
    auto required = root.find("extensionsRequired");
    if (required == root.end()) return;
    for (const Json& extension : *required) {
        spdlog::debug("{}: ignoring required extension {}", source, extension.get<std::string>());
    }
}

// Every bufferView must lie inside its buffer's declared byteLength (tinygltf makes the loaded
// data exactly that long, and hands image views to callbacks without checking).
void checkBufferViewRanges(const Json& root, const std::string& source)
{
    auto views = root.find("bufferViews");
    if (views == root.end()) return;
    auto buffers = root.find("buffers");
    size_t buffer_count = buffers == root.end() ? 0 : buffers->size();
    for (size_t v = 0; v < views->size(); ++v) {
        const Json& view = (*views)[v];
        uint64_t buffer = view["buffer"].get<uint64_t>();
        if (buffer >= buffer_count) fail(source, fmt::format("bufferViews[{}].buffer {} does not exist", v, buffer));
        uint64_t offset = view.value("byteOffset", uint64_t{0});
        uint64_t length = view["byteLength"].get<uint64_t>();
        uint64_t size = (*buffers)[buffer]["byteLength"].get<uint64_t>();
        if (offset > size || length > size - offset)
            fail(source, fmt::format("bufferViews[{}] (offset {}, length {}) runs past the end of buffer {} ({} bytes)", v,
                                     offset, length, buffer, size));
    }
}

// ---- accessor decoding -----------------------------------------------------------------------

size_t componentSize(int component_type)
{
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;  // INT and DOUBLE are not glTF 2.0 types
    }
}

bool isIndexComponent(int component_type)
{
    return component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE || component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ||
           component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

uint32_t decodeIndex(const unsigned char* p, int component_type)
{
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return static_cast<uint32_t>(p[0] | (p[1] << 8));
    default: return readLe32(p);
    }
}

// Integer components become floats as the spec's normalization (or KHR_mesh_quantization) says.
float decodeFloat(const unsigned char* p, int component_type, bool normalized)
{
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
        auto v = static_cast<float>(static_cast<int8_t>(p[0]));
        return normalized ? std::max(v / 127.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0f : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
        auto v = static_cast<float>(static_cast<int16_t>(decodeIndex(p, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT)));
        return normalized ? std::max(v / 32767.0f, -1.0f) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        auto v = static_cast<float>(decodeIndex(p, component_type));
        return normalized ? v / 65535.0f : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        auto v = static_cast<double>(readLe32(p));
        return static_cast<float>(normalized ? v / 4294967295.0 : v);
    }
    default: return std::bit_cast<float>(readLe32(p));
    }
}

template <typename T>
T decode(const unsigned char* p, int component_type, bool normalized)
{
    if constexpr (std::is_same_v<T, float>) return decodeFloat(p, component_type, normalized);
    else return decodeIndex(p, component_type);
}

// Whether components of `component_type` are stored exactly as T in memory (glTF is little-endian).
template <typename T>
bool isNative(int component_type)
{
    if constexpr (std::endian::native != std::endian::little) return false;
    if constexpr (std::is_same_v<T, float>) return component_type == TINYGLTF_COMPONENT_TYPE_FLOAT;
    else return component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
}

// ---- the loader ------------------------------------------------------------------------------

// The elements of an accessor as T: read where they lie in the buffer when the file stores
// them as T already (the common case, and loading speed matters), else decoded once.
template <typename T>
struct Elements {
    const unsigned char* base = nullptr;
    size_t stride = 0;      // bytes from one element to the next
    size_t count = 0;       // elements
    size_t components = 0;  // per element
    std::vector<T> decoded;  // what `base` points into, when the elements were decoded

    T at(size_t element) const
    {
        T value;
        std::memcpy(&value, base + element * stride, sizeof(T));
        return value;
    }

    glm::vec3 vec3(size_t element) const
    {
        static_assert(sizeof(glm::vec3) == 3 * sizeof(float));
        glm::vec3 value;
        std::memcpy(&value, base + element * stride, sizeof(value));
        return value;
    }
};

// Space reused from primitive to primitive: only growing it initializes anything.
template <typename T>
std::span<T> scratch(std::vector<T>& buffer, size_t size)
{
    if (buffer.size() < size) resizeLarge(buffer, size);
    return std::span<T>(buffer.data(), size);
}

template <typename T>
void reserveLarge(std::vector<T>& v, size_t size)
{
    v.reserve(size);
    adviseHugePages(v.data(), v.capacity() * sizeof(T));
}

class GltfLoader {
public:
    // Loads into `scene`, which is empty (its arrays perhaps reserved), from `buffers` (each
    // buffer's bytes, by index); calls `release_input` now and then to let the pages read so
    // far go.
    GltfLoader(const tinygltf::Model& model, std::vector<std::span<const unsigned char>> buffers,
               std::function<void()> release_input, std::string source, Scene& scene)
        : model_(model), buffers_(std::move(buffers)), release_input_(std::move(release_input)), source_(std::move(source)),
          scene_(scene), float_accessors_(model.accessors.size()), index_accessors_(model.accessors.size())
    {
        uint64_t data_bytes = 0;
        for (std::span<const unsigned char> buffer : buffers_) data_bytes += buffer.size();
        budget_ = kBudgetPerDataByte * data_bytes + kBudgetBase;
    }

    void load()
    {
        scene_.name = source_;
        std::vector<int> roots = sceneRoots();
        traverse(roots);
    }

private:
    struct Pending {
        int node;
        glm::dmat4 parent;
        uint32_t depth;
    };

    const tinygltf::Model& model_;
    std::vector<std::span<const unsigned char>> buffers_;
    std::function<void()> release_input_;
    uint64_t next_release_ = kReleaseInputEvery;  // bytes of geometry decoded
    std::string source_;
    Scene& scene_;
    // Primitives with the same accessors are the same geometry, whichever glTF mesh holds them
    // (writers split a mesh per material): one scene Mesh each, or nothing when skipped.
    struct GeometryKey {
        int position;
        int normal;
        int indices;
        int mode;
        auto operator<=>(const GeometryKey&) const = default;
    };
    std::map<GeometryKey, std::optional<uint32_t>> meshes_;
    // By accessor index; each accessor is read once, however many primitives share it.
    std::vector<std::optional<Elements<float>>> float_accessors_;
    std::vector<std::optional<Elements<uint32_t>>> index_accessors_;
    uint64_t budget_ = 0;
    uint64_t charged_ = 0;
    // Scratch space of buildMesh.
    std::vector<uint32_t> corners_;
    std::vector<uint32_t> triangles_;
    std::vector<uint32_t> used_;
    std::vector<uint32_t> remap_;  // kUnused between primitives
    std::vector<Vertex> vertices_;
    static constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();

    [[noreturn]] void fail(std::string_view problem) const { tessera::fail(source_, problem); }

    // ---- node graph ----

    std::vector<int> nodeParents() const
    {
        const auto& nodes = model_.nodes;
        std::vector<int> parents(nodes.size(), -1);
        for (size_t n = 0; n < nodes.size(); ++n) {
            for (int child : nodes[n].children) {
                if (child < 0 || static_cast<size_t>(child) >= nodes.size())
                    fail(fmt::format("node {} has child {}, which does not exist", n, child));
                if (static_cast<size_t>(child) == n) fail(fmt::format("node graph is recursive: node {} is its own child", n));
                if (parents[child] >= 0)
                    fail(fmt::format("node {} has more than one parent (nodes {} and {}); the node graph must be a tree", child,
                                     parents[child], n));
                parents[child] = static_cast<int>(n);
            }
        }
        return parents;
    }

    [[noreturn]] void failNotRoot(int node, const std::vector<int>& parents) const
    {
        int ancestor = parents[node];
        for (size_t steps = 0; ancestor >= 0 && steps < parents.size(); ++steps) {
            if (ancestor == node) fail(fmt::format("node graph is recursive: node {} is its own ancestor", node));
            ancestor = parents[ancestor];
        }
        fail(fmt::format("scene root node {} is also a child of node {}", node, parents[node]));
    }

    int sceneIndex() const
    {
        int scene = model_.defaultScene;
        if (scene >= 0 && static_cast<size_t>(scene) >= model_.scenes.size())
            fail(fmt::format("scene {} does not exist (the file has {} scenes)", scene, model_.scenes.size()));
        if (scene < 0 && !model_.scenes.empty()) scene = 0;
        return scene;
    }

    std::vector<int> sceneRoots() const
    {
        std::vector<int> parents = nodeParents();
        int scene = sceneIndex();
        std::vector<int> roots;
        if (scene < 0) {
            // No scene in the file: draw every root node.
            for (size_t n = 0; n < parents.size(); ++n) {
                if (parents[n] < 0) roots.push_back(static_cast<int>(n));
            }
            if (model_.nodes.empty()) fail("the file has no scenes and no nodes");
            if (roots.empty()) fail("node graph is recursive: every node has a parent");
            return roots;
        }
        roots = model_.scenes[scene].nodes;
        if (roots.empty()) fail(fmt::format("scene {} has no nodes", scene));
        std::vector<bool> listed(model_.nodes.size(), false);
        for (int root : roots) {
            if (root < 0 || static_cast<size_t>(root) >= model_.nodes.size())
                fail(fmt::format("scene {} lists node {}, which does not exist", scene, root));
            if (listed[root]) fail(fmt::format("scene {} lists node {} twice", scene, root));
            listed[root] = true;
            if (parents[root] >= 0) failNotRoot(root, parents);
        }
        return roots;
    }

    glm::dmat4 localTransform(const tinygltf::Node& node, int index) const
    {
        if (node.matrix.size() == 16) return glm::make_mat4(node.matrix.data());
        glm::dmat4 m(1.0);
        if (node.translation.size() == 3) m = glm::translate(m, glm::make_vec3(node.translation.data()));
        if (node.rotation.size() == 4) {
            const auto& r = node.rotation;
            glm::dquat q(r[3], r[0], r[1], r[2]);  // glTF stores x, y, z, w
            double length = glm::length(q);
            if (!std::isfinite(length) || length < 1e-12) fail(fmt::format("node {} has an invalid rotation", index));
            m *= glm::mat4_cast(q / length);
        }
        if (node.scale.size() == 3) m = glm::scale(m, glm::make_vec3(node.scale.data()));
        return m;
    }

    // Each node is reached at most once: the graph was checked to be a forest of trees.
    void traverse(const std::vector<int>& roots)
    {
        std::vector<Pending> stack;
        for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, glm::dmat4(1.0), 1});
        auto start = SteadyClock::now(), shown = start;
        uint64_t visited = 0;
        while (!stack.empty()) {
            Pending pending = stack.back();
            stack.pop_back();
            if (++visited % 4096 == 0 && secondsSince(shown) >= 2.0) {  // a large file takes minutes
                shown = SteadyClock::now();
                spdlog::info("{}: {} nodes of {} read into {} objects, {:.0f} s", source_, visited, model_.nodes.size(),
                             scene_.objects.size(), secondsSince(start));
            }
            if (pending.depth > kMaxNodeDepth) fail(fmt::format("node hierarchy is deeper than {} levels", kMaxNodeDepth));
            const tinygltf::Node& node = model_.nodes[pending.node];
            glm::dmat4 world = pending.parent * localTransform(node, pending.node);
            if (node.mesh >= 0) addNodeObjects(pending.node, world);
            for (auto it = node.children.rbegin(); it != node.children.rend(); ++it)
                stack.push_back({*it, world, pending.depth + 1});
        }
    }

    void addNodeObjects(int node, const glm::dmat4& world)
    {
        int mesh = model_.nodes[node].mesh;
        if (static_cast<size_t>(mesh) >= model_.meshes.size())
            fail(fmt::format("node {} uses mesh {}, which does not exist", node, mesh));
        const auto& primitives = model_.meshes[mesh].primitives;
        for (size_t p = 0; p < primitives.size(); ++p) {
            std::optional<uint32_t> scene_mesh = sceneMesh(mesh, static_cast<int>(p));
            if (!scene_mesh) continue;
            scene_.addObject(*scene_mesh, glm::mat4(world), materialColor(primitives[p].material));
        }
    }

    uint32_t materialColor(int material) const
    {
        if (material < 0) return kDefaultColor;
        if (static_cast<size_t>(material) >= model_.materials.size())
            fail(fmt::format("material {} does not exist", material));
        const std::vector<double>& f = model_.materials[material].pbrMetallicRoughness.baseColorFactor;
        if (f.size() != 4) return kDefaultColor;
        auto channel = [](double v) { return std::isnan(v) ? 0.0f : static_cast<float>(std::clamp(v, 0.0, 1.0)); };
        return packColor(channel(f[0]), channel(f[1]), channel(f[2]), channel(f[3]));
    }

    // ---- meshes ----

    static int attribute(const tinygltf::Primitive& primitive, const char* name)
    {
        auto it = primitive.attributes.find(name);
        return it == primitive.attributes.end() ? -1 : it->second;
    }

    static GeometryKey geometryKey(const tinygltf::Primitive& primitive)
    {
        return GeometryKey{attribute(primitive, "POSITION"), attribute(primitive, "NORMAL"), primitive.indices, primitive.mode};
    }

    std::optional<uint32_t> sceneMesh(int mesh, int primitive_index)
    {
        const tinygltf::Primitive& primitive = model_.meshes[mesh].primitives[primitive_index];
        GeometryKey key = geometryKey(primitive);
        auto it = meshes_.find(key);
        if (it == meshes_.end()) {
            it = meshes_.emplace(key, buildMesh(mesh, primitive_index)).first;
            uint64_t decoded = scene_.vertices.size() * sizeof(Vertex) + scene_.indices.size() * sizeof(uint32_t);
            if (decoded >= next_release_) {
                release_input_();
                next_release_ = decoded + kReleaseInputEvery;
            }
        }
        return it->second;
    }

    std::optional<uint32_t> buildMesh(int mesh, int primitive_index)
    {
        const tinygltf::Primitive& primitive = model_.meshes[mesh].primitives[primitive_index];
        std::string what = fmt::format("mesh {} primitive {}", mesh, primitive_index);
        int mode = primitive.mode;
        if (mode < TINYGLTF_MODE_POINTS || mode > TINYGLTF_MODE_TRIANGLE_FAN) fail(fmt::format("{} has unknown mode {}", what, mode));
        if (mode < TINYGLTF_MODE_TRIANGLES) {
            spdlog::warn("{}: skipping {} ({} primitives are not drawn)", source_, what, modeName(mode));
            return std::nullopt;
        }
        if (primitive.extensions.count("KHR_draco_mesh_compression"))
            fail(fmt::format("{} is Draco-compressed, which is not supported", what));
        auto position = primitive.attributes.find("POSITION");
        if (position == primitive.attributes.end()) fail(fmt::format("{} has no POSITION attribute", what));

        const Elements<float>& positions = decoded<float>(position->second, TINYGLTF_TYPE_VEC3, what + " POSITION");
        size_t vertex_count = positions.count;
        if (vertex_count > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many vertices", what));
        std::span<uint32_t> triangles = triangulate(mode, cornerIndices(primitive, vertex_count, what), what);
        if (triangles.empty()) {
            spdlog::warn("{}: skipping {} (it has no triangles)", source_, what);
            return std::nullopt;
        }
        std::span<const uint32_t> used = compactVertices(triangles, vertex_count);
        charge(used.size() * sizeof(Vertex) + triangles.size() * sizeof(uint32_t), what);
        std::span<Vertex> vertices = scratch(vertices_, used.size());
        for (size_t v = 0; v < used.size(); ++v) {
            vertices[v].position = positions.vec3(used[v]);
            if (!std::isfinite(vertices[v].position.x) || !std::isfinite(vertices[v].position.y) || !std::isfinite(vertices[v].position.z))
                fail(fmt::format("{} vertex {} has a NaN or infinite position", what, used[v]));
        }
        if (!readNormals(primitive, vertex_count, used, vertices, what)) computeNormals(vertices, triangles);
        return scene_.addMesh(vertices, triangles);
    }

    // Renumbers `triangles` to the vertices they use (keeping their order) and returns the old
    // index of each: primitives often share one large vertex accessor.
    std::span<const uint32_t> compactVertices(std::span<uint32_t> triangles, size_t vertex_count)
    {
        if (remap_.size() < vertex_count) remap_.resize(vertex_count, kUnused);
        std::span<uint32_t> used;
        size_t used_count = 0;
        if (vertex_count <= 4 * triangles.size()) {
            for (uint32_t i : triangles) remap_[i] = 0;
            used = scratch(used_, vertex_count);
            for (size_t v = 0; v < vertex_count; ++v) {
                if (remap_[v] == kUnused) continue;
                remap_[v] = static_cast<uint32_t>(used_count);
                used[used_count++] = static_cast<uint32_t>(v);
            }
        } else {
            // Few of many: visit only what the triangles use.
            used = scratch(used_, triangles.size());
            for (uint32_t i : triangles) {
                if (remap_[i] != kUnused) continue;
                remap_[i] = 0;
                used[used_count++] = i;
            }
            std::sort(used.begin(), used.begin() + static_cast<std::ptrdiff_t>(used_count));
            for (size_t k = 0; k < used_count; ++k) remap_[used[k]] = static_cast<uint32_t>(k);
        }
        used = used.first(used_count);
        if (used_count != vertex_count) {  // else the numbering is unchanged
            for (uint32_t& i : triangles) i = remap_[i];
        }
        for (uint32_t v : used) remap_[v] = kUnused;
        return used;
    }

    // Bounds what a file can make us allocate by what it holds: shared accessors could
    // otherwise expand without limit.
    void charge(uint64_t bytes, const std::string& what)
    {
        charged_ += bytes;
        if (charged_ > budget_)
            fail(fmt::format("{}: the geometry expands to more than {} MiB, far beyond the file's data", what, budget_ >> 20));
    }

    static const char* modeName(int mode)
    {
        switch (mode) {
        case TINYGLTF_MODE_POINTS: return "POINTS";
        case TINYGLTF_MODE_LINE: return "LINES";
        case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
        default: return "LINE_STRIP";
        }
    }

    // Normalizes the file's normals; false when there are none or any is unusable.
    bool readNormals(const tinygltf::Primitive& primitive, size_t vertex_count, std::span<const uint32_t> used,
                     std::span<Vertex> vertices, const std::string& what)
    {
        auto attribute = primitive.attributes.find("NORMAL");
        if (attribute == primitive.attributes.end()) return false;
        const Elements<float>& normals = decoded<float>(attribute->second, TINYGLTF_TYPE_VEC3, what + " NORMAL");
        if (normals.count != vertex_count)
            fail(fmt::format("{} has {} normals but {} positions", what, normals.count, vertex_count));
        for (size_t v = 0; v < vertices.size(); ++v) {
            glm::vec3 n = normals.vec3(used[v]);
            float length = glm::length(n);
            if (!std::isfinite(length) || length < 1e-6f) {
                spdlog::warn("{}: {} has zero or invalid normals; recomputing them", source_, what);
                return false;
            }
            vertices[v].normal = n / length;
        }
        return true;
    }

    std::span<uint32_t> cornerIndices(const tinygltf::Primitive& primitive, size_t vertex_count, const std::string& what)
    {
        if (primitive.indices < 0) {
            std::span<uint32_t> corners = scratch(corners_, vertex_count);
            for (size_t i = 0; i < vertex_count; ++i) corners[i] = static_cast<uint32_t>(i);
            return corners;
        }
        const Elements<uint32_t>& indices = decoded<uint32_t>(primitive.indices, TINYGLTF_TYPE_SCALAR, what + " indices");
        std::span<uint32_t> corners = scratch(corners_, indices.count);
        if (indices.stride == sizeof(uint32_t)) {
            std::memcpy(corners.data(), indices.base, corners.size_bytes());
        } else {
            for (size_t i = 0; i < corners.size(); ++i) corners[i] = indices.at(i);
        }
        for (size_t i = 0; i < corners.size(); ++i) {
            if (corners[i] >= vertex_count)
                fail(fmt::format("{} index {} is {} but it has {} vertices", what, i, corners[i], vertex_count));
        }
        return corners;
    }

    // The triangles of `corners` (which TRIANGLES returns as they are).
    std::span<uint32_t> triangulate(int mode, std::span<uint32_t> corners, const std::string& what)
    {
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (corners.size() % 3 != 0)
                fail(fmt::format("{} is TRIANGLES with {} corners, not a multiple of 3", what, corners.size()));
            if (corners.size() > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many indices", what));
            return corners;
        }
        size_t count = corners.size() < 3 ? 0 : corners.size() - 2;
        if (count * 3 > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{} has too many indices", what));
        std::span<uint32_t> triangles = scratch(triangles_, count * 3);
        for (size_t i = 0; i < count; ++i) {
            auto put = [&](uint32_t a, uint32_t b, uint32_t c) {
                triangles[3 * i] = a;
                triangles[3 * i + 1] = b;
                triangles[3 * i + 2] = c;
            };
            if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
                put(corners[i + 1], corners[i + 2], corners[0]);
            } else if (i % 2 == 0) {  // strips alternate winding
                put(corners[i], corners[i + 1], corners[i + 2]);
            } else {
                put(corners[i + 1], corners[i], corners[i + 2]);
            }
        }
        return triangles;
    }

    // ---- accessors ----

    // The bytes of a bufferView, checked against the buffer's real size.
    std::span<const unsigned char> viewBytes(int view_index, const std::string& what) const
    {
        if (view_index < 0 || static_cast<size_t>(view_index) >= model_.bufferViews.size())
            fail(fmt::format("{} uses bufferView {}, which does not exist", what, view_index));
        const tinygltf::BufferView& view = model_.bufferViews[view_index];
        if (view.buffer < 0 || static_cast<size_t>(view.buffer) >= buffers_.size())
            fail(fmt::format("bufferView {} uses buffer {}, which does not exist", view_index, view.buffer));
        std::span<const unsigned char> data = buffers_[view.buffer];
        if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
            fail(fmt::format("bufferView {} runs past the end of buffer {} ({} bytes)", view_index, view.buffer, data.size()));
        return std::span<const unsigned char>(data.data() + view.byteOffset, view.byteLength);
    }

    // Checks that `count` elements of `element_size` bytes, `stride` apart from `offset`, fit.
    void checkRange(std::span<const unsigned char> bytes, size_t offset, size_t count, size_t stride, size_t element_size,
                    const std::string& what) const
    {
        size_t size = bytes.size();
        if (offset > size || element_size > size - offset || (count - 1) > (size - offset - element_size) / stride)
            fail(fmt::format("{}: {} elements of {} bytes at offset {} (stride {}) run past the end of its {}-byte bufferView", what,
                             count, element_size, offset, stride, size));
    }

    const tinygltf::Accessor& accessor(int index, int expected_type, const std::string& what) const
    {
        if (index < 0 || static_cast<size_t>(index) >= model_.accessors.size())
            fail(fmt::format("{} uses accessor {}, which does not exist", what, index));
        const tinygltf::Accessor& a = model_.accessors[index];
        if (a.type != expected_type) fail(fmt::format("{}: accessor {} is {}, not {}", what, index, gltfTypeName(a.type), gltfTypeName(expected_type)));
        if (componentSize(a.componentType) == 0)
            fail(fmt::format("{}: accessor {} has unsupported componentType {}", what, index, a.componentType));
        if (expected_type == TINYGLTF_TYPE_SCALAR && !isIndexComponent(a.componentType))
            fail(fmt::format("{}: accessor {} has componentType {}, not an unsigned integer type", what, index, a.componentType));
        if (a.count == 0) fail(fmt::format("{}: accessor {} has count 0", what, index));
        return a;
    }

    // Each accessor is read once, however many primitives share it.
    template <typename T>
    const Elements<T>& decoded(int index, int expected_type, const std::string& what)
    {
        auto& cache = cacheFor<T>();
        if (index >= 0 && static_cast<size_t>(index) < cache.size() && cache[index]) return *cache[index];
        Elements<T> elements = readAccessor<T>(index, expected_type, what);  // checks the index
        std::optional<Elements<T>>& slot = cache[index];
        slot = std::move(elements);
        if (!slot->base) {
            slot->base = reinterpret_cast<const unsigned char*>(slot->decoded.data());
            slot->stride = slot->components * sizeof(T);
        }
        return *slot;
    }

    template <typename T>
    std::vector<std::optional<Elements<T>>>& cacheFor()
    {
        if constexpr (std::is_same_v<T, float>) return float_accessors_;
        else return index_accessors_;
    }

    template <typename T>
    Elements<T> readAccessor(int index, int expected_type, const std::string& what)
    {
        const tinygltf::Accessor& a = accessor(index, expected_type, what);
        size_t components = gltfComponentCount(a.type);
        size_t component_size = componentSize(a.componentType);
        size_t element_size = components * component_size;
        if (a.count > std::numeric_limits<uint32_t>::max()) fail(fmt::format("{}: accessor {} has too many elements", what, index));
        charge(uint64_t{a.count} * components * sizeof(T), what);
        Elements<T> out;
        out.count = a.count;
        out.components = components;
        std::vector<T>& values = out.decoded;
        if (a.bufferView < 0) {
            // No bufferView means zeros (then patched by sparse data).
            if (!a.sparse.isSparse) fail(fmt::format("{}: accessor {} has no bufferView", what, index));
            if (a.count > kMaxUnbackedElements) fail(fmt::format("{}: accessor {} is too large without a bufferView", what, index));
            values.assign(a.count * components, T{});
        } else {
            std::span<const unsigned char> bytes = viewBytes(a.bufferView, what);
            size_t view_stride = model_.bufferViews[a.bufferView].byteStride;
            size_t stride = view_stride ? view_stride : element_size;
            if (stride < element_size)
                fail(fmt::format("{}: bufferView {} stride {} is smaller than an element ({} bytes)", what, a.bufferView, stride, element_size));
            checkRange(bytes, a.byteOffset, a.count, stride, element_size, fmt::format("{} accessor {}", what, index));
            const unsigned char* base = bytes.data() + a.byteOffset;
            if (isNative<T>(a.componentType)) {
                if (!a.sparse.isSparse) {
                    // The common case, loading speed matters: the elements are already what we
                    // want, where they are.
                    out.base = base;
                    out.stride = stride;
                    return out;
                }
                resizeLarge(values, a.count * components);
                for (size_t i = 0; i < a.count; ++i) std::memcpy(&values[i * components], base + i * stride, element_size);
            } else {
                resizeLarge(values, a.count * components);
                for (size_t i = 0; i < a.count; ++i) {
                    for (size_t c = 0; c < components; ++c)
                        values[i * components + c] = decode<T>(base + i * stride + c * component_size, a.componentType, a.normalized);
                }
            }
        }
        if (a.sparse.isSparse) applySparse(a, index, values, what);
        return out;
    }

    template <typename T>
    void applySparse(const tinygltf::Accessor& a, int index, std::vector<T>& out, const std::string& what)
    {
        const auto& sparse = a.sparse;
        std::string where = fmt::format("{} accessor {} sparse", what, index);
        if (sparse.count < 1 || static_cast<size_t>(sparse.count) > a.count)
            fail(fmt::format("{}: count {} is not in 1..{}", where, sparse.count, a.count));
        if (!isIndexComponent(sparse.indices.componentType))
            fail(fmt::format("{}: indices componentType {} is not an unsigned integer type", where, sparse.indices.componentType));
        if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0) fail(fmt::format("{}: negative byteOffset", where));
        size_t count = static_cast<size_t>(sparse.count);
        size_t components = gltfComponentCount(a.type);
        size_t component_size = componentSize(a.componentType);
        size_t index_size = componentSize(sparse.indices.componentType);
        std::span<const unsigned char> indices = viewBytes(sparse.indices.bufferView, where + " indices");
        std::span<const unsigned char> values = viewBytes(sparse.values.bufferView, where + " values");
        auto index_offset = static_cast<size_t>(sparse.indices.byteOffset);
        auto value_offset = static_cast<size_t>(sparse.values.byteOffset);
        checkRange(indices, index_offset, count, index_size, index_size, where + " indices");
        checkRange(values, value_offset, count, components * component_size, components * component_size, where + " values");
        for (size_t k = 0; k < count; ++k) {
            uint32_t element = decodeIndex(indices.data() + index_offset + k * index_size, sparse.indices.componentType);
            if (element >= a.count) fail(fmt::format("{}: index {} is {} but the accessor has {} elements", where, k, element, a.count));
            const unsigned char* value = values.data() + value_offset + k * components * component_size;
            for (size_t c = 0; c < components; ++c)
                out[element * components + c] = decode<T>(value + c * component_size, a.componentType, a.normalized);
        }
    }
};

// Faults in the pages of reserved memory on another thread before the loader writes them: the
// first touch of hundreds of MiB takes about as long as tinygltf's parse, which it overlaps.
// The contents are left alone (MADV_POPULATE_WRITE), so the memory may be written meanwhile.
class Prefault {
public:
    Prefault() = default;
    Prefault(const Prefault&) = delete;
    Prefault& operator=(const Prefault&) = delete;
    ~Prefault() { stop(); }

    void start(std::vector<std::span<std::byte>> ranges)
    {
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
        auto populate = [this, ranges = std::move(ranges)] {
            constexpr uintptr_t kPiece = uintptr_t{64} << 20;  // between looks at cancel_
            auto page = static_cast<uintptr_t>(sysconf(_SC_PAGESIZE));
            for (std::span<std::byte> range : ranges) {
                uintptr_t begin = (reinterpret_cast<uintptr_t>(range.data()) + page - 1) / page * page;
                uintptr_t end = (reinterpret_cast<uintptr_t>(range.data()) + range.size()) / page * page;
                for (uintptr_t at = begin; at < end; at += kPiece) {
                    if (cancel_ || madvise(reinterpret_cast<void*>(at), std::min(kPiece, end - at), MADV_POPULATE_WRITE) != 0) return;
                }
            }
        };
        try {
            thread_ = std::thread(std::move(populate));
        } catch (const std::system_error&) {
            // Only a head start: the loader faults the pages in itself.
        }
#else
        static_cast<void>(ranges);
#endif
    }

    void stop()
    {
        cancel_ = true;
        if (thread_.joinable()) thread_.join();
    }

private:
    std::thread thread_;
    std::atomic<bool> cancel_{false};
};

// How many bytes of data buffer `b` will really hold, as far as can be told before tinygltf
// loads it: the JSON's byteLength is untrusted.
uint64_t bufferDataBytes(const Json& buffer, const GltfFile& file, const std::filesystem::path& path)
{
    auto length = buffer["byteLength"].get<uint64_t>();
    auto uri = buffer.find("uri");
    if (uri == buffer.end() || uri->get_ref<const std::string&>().empty()) return file.has_bin ? std::min(length, file.bin_length) : 0;
    const auto& text = uri->get_ref<const std::string&>();
    if (text.starts_with("data:")) return std::min<uint64_t>(length, text.size());
    std::error_code ec;
    uint64_t size = std::filesystem::file_size(path.parent_path() / urlDecode(text), ec);
    return ec ? 0 : std::min(length, size);
}

// Reserves the scene's arrays from the JSON's accessor counts, each geometry (primitives with
// the same accessors) once, and starts faulting them in: grown mesh by mesh they would be
// copied again and again. An upper bound, never beyond what the loader's budget allows, and
// faulted in no further than the file's data goes.
void reserveScene(const Json& root, const GltfFile& file, const std::filesystem::path& path, Scene& scene, Prefault& prefault)
{
    static const Json kNone = Json::array();
    auto list = [&](const char* key) -> const Json& {
        auto it = root.find(key);
        return it == root.end() ? kNone : *it;
    };
    // The types are schema-checked by now, the indices are not.
    const Json& buffers = list("buffers");
    std::vector<uint64_t> buffer_bytes;
    uint64_t data_bytes = 0;
    for (const Json& buffer : buffers) {
        buffer_bytes.push_back(bufferDataBytes(buffer, file, path));
        data_bytes += buffer_bytes.back();
    }
    const Json& accessors = list("accessors");
    const Json& views = list("bufferViews");
    auto count = [&](int64_t index) -> uint64_t {
        if (index < 0 || static_cast<uint64_t>(index) >= accessors.size()) return 0;
        const Json& a = accessors[static_cast<size_t>(index)];
        uint64_t limit = kMaxUnbackedElements;
        if (auto view = a.find("bufferView"); view != a.end()) {
            limit = 0;
            if (view->get<uint64_t>() < views.size()) {
                const Json& v = views[view->get<size_t>()];
                auto buffer = v["buffer"].get<uint64_t>();  // in range: checkBufferViewRanges
                limit = std::min(v["byteLength"].get<uint64_t>(), buffer_bytes[static_cast<size_t>(buffer)]);  // a byte an element at least
            }
        }
        return std::min(a["count"].get<uint64_t>(), limit);
    };
    auto member = [](const Json& object, const char* key) -> int64_t {
        auto it = object.find(key);
        return it == object.end() ? -1 : it->get<int64_t>();
    };
    struct Key {
        int64_t position, normal, indices, mode;
        auto operator<=>(const Key&) const = default;
    };
    std::vector<Key> keys;
    for (const Json& mesh : list("meshes")) {
        for (const Json& primitive : mesh["primitives"]) {
            const Json& attributes = primitive["attributes"];
            Key key{member(attributes, "POSITION"), member(attributes, "NORMAL"), member(primitive, "indices"), member(primitive, "mode")};
            if (key.mode < 0) key.mode = TINYGLTF_MODE_TRIANGLES;
            if (key.mode >= TINYGLTF_MODE_TRIANGLES && key.mode <= TINYGLTF_MODE_TRIANGLE_FAN) keys.push_back(key);
        }
    }
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    uint64_t budget = kBudgetPerDataByte * data_bytes + kBudgetBase;
    uint64_t vertices = 0;
    uint64_t indices = 0;
    for (const Key& key : keys) {
        uint64_t positions = count(key.position);
        uint64_t corners = key.indices >= 0 ? count(key.indices) : positions;
        vertices += std::min(positions, corners);
        indices += key.mode == TINYGLTF_MODE_TRIANGLES ? corners - corners % 3 : (corners < 3 ? 0 : 3 * (corners - 2));
        if (vertices * sizeof(Vertex) + indices * sizeof(uint32_t) > budget) return;
    }
    uint64_t objects = 0;
    const Json& meshes = list("meshes");
    for (const Json& node : list("nodes")) {
        int64_t mesh = member(node, "mesh");
        if (mesh >= 0 && static_cast<uint64_t>(mesh) < meshes.size()) objects += meshes[static_cast<size_t>(mesh)]["primitives"].size();
    }
    // With room for what preprocessing appends (the far field's proxies: about 0.5% of the
    // geometry), so that arrays of GiBs are not copied to grow; room never touched costs nothing.
    reserveLarge(scene.vertices, static_cast<size_t>(vertices + vertices / kAppendRoom));
    reserveLarge(scene.indices, static_cast<size_t>(indices + indices / kAppendRoom));
    reserveLarge(scene.meshes, keys.size());
    if (objects * sizeof(Object) <= budget) reserveLarge(scene.objects, static_cast<size_t>(objects));
    // Decoded geometry is about as large as the data; shared accessors may make the estimate far more.
    uint64_t limit = 2 * data_bytes;
    auto vertex_bytes = static_cast<size_t>(std::min<uint64_t>(vertices * sizeof(Vertex), limit));
    auto index_bytes = static_cast<size_t>(std::min<uint64_t>(indices * sizeof(uint32_t), limit - vertex_bytes));
    prefault.start({std::as_writable_bytes(std::span(scene.vertices.data(), scene.vertices.capacity())).first(vertex_bytes),
                    std::as_writable_bytes(std::span(scene.indices.data(), scene.indices.capacity())).first(index_bytes)});
}

// Finds, in JSON text that is known to be valid, the end of each element of the root object's
// "buffers" array: the last such member, as parsers keep the last of duplicate keys.
class BufferScanner {
public:
    explicit BufferScanner(std::string_view text) : text_(text) {}

    struct Element {
        size_t close;  // offset of the element's closing brace
        bool empty;    // {}
    };

    // Empty if the root has no "buffers" or the text is not what was expected.
    std::optional<std::vector<Element>> buffers()
    {
        if (text_.starts_with("\xEF\xBB\xBF")) at_ = 3;  // a byte order mark, which parsers skip
        space();
        if (!take('{')) return std::nullopt;
        std::optional<size_t> buffers;
        space();
        if (!take('}')) {
            do {
                space();
                std::optional<std::string_view> key = string();
                space();
                if (!key || !take(':')) return std::nullopt;
                space();
                if (keyIs(*key, "buffers")) buffers = at_;
                if (!value()) return std::nullopt;
                space();
            } while (take(','));
            if (!take('}')) return std::nullopt;
        }
        if (!buffers) return std::nullopt;
        at_ = *buffers;
        std::vector<Element> elements;
        if (!take('[')) return std::nullopt;
        space();
        if (take(']')) return elements;
        do {
            space();
            if (peek() != '{') return std::nullopt;
            size_t open = at_;
            if (!value()) return std::nullopt;
            size_t inside = open + 1;
            while (inside < at_ && isSpace(text_[inside])) ++inside;
            elements.push_back({at_ - 1, inside == at_ - 1});
            space();
        } while (take(','));
        if (!take(']')) return std::nullopt;
        return elements;
    }

private:
    std::string_view text_;
    size_t at_ = 0;

    static bool isSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
    char peek() const { return at_ < text_.size() ? text_[at_] : '\0'; }
    void space()
    {
        while (at_ < text_.size() && isSpace(text_[at_])) ++at_;
    }
    bool take(char c)
    {
        if (peek() != c) return false;
        ++at_;
        return true;
    }

    // The raw text of a string, escapes and all.
    std::optional<std::string_view> string()
    {
        if (!take('"')) return std::nullopt;
        size_t start = at_;
        while (at_ < text_.size() && text_[at_] != '"') at_ += text_[at_] == '\\' ? 2 : 1;
        if (at_ >= text_.size()) return std::nullopt;
        return text_.substr(start, at_++ - start);
    }

    bool value()
    {
        char c = peek();
        if (c == '"') return string().has_value();
        if (c == '{' || c == '[') {
            int depth = 0;
            while (at_ < text_.size()) {
                c = text_[at_];
                if (c == '"') {
                    if (!string()) return false;
                    continue;
                }
                ++at_;
                if (c == '{' || c == '[') ++depth;
                if ((c == '}' || c == ']') && --depth == 0) return true;
            }
            return false;
        }
        size_t start = at_;  // a number, true, false or null
        while (at_ < text_.size() && !isSpace(text_[at_]) && text_[at_] != ',' && text_[at_] != '}' && text_[at_] != ']') ++at_;
        return at_ > start;
    }

    // Whether the raw string `raw` means `name`, which is plain ASCII.
    static bool keyIs(std::string_view raw, std::string_view name)
    {
        if (raw.find('\\') == std::string_view::npos) return raw == name;
        std::string decoded;
        for (size_t k = 0; k < raw.size(); ++k) {
            if (raw[k] != '\\') {
                decoded += raw[k];
                continue;
            }
            if (++k >= raw.size()) return false;
            switch (raw[k]) {
            case 'u': {
                if (k + 4 >= raw.size()) return false;
                unsigned code = 0;
                for (size_t h = 1; h <= 4; ++h) {
                    char d = raw[k + h];
                    code = code * 16 + static_cast<unsigned>(d >= 'a' ? d - 'a' + 10 : d >= 'A' ? d - 'A' + 10 : d - '0');
                }
                if (code == 0 || code >= 0x80) return false;  // not in `name`
                decoded += static_cast<char>(code);
                k += 4;
                break;
            }
            case 'b': decoded += '\b'; break;
            case 'f': decoded += '\f'; break;
            case 'n': decoded += '\n'; break;
            case 'r': decoded += '\r'; break;
            case 't': decoded += '\t'; break;
            default: decoded += raw[k]; break;  // " \ /
            }
        }
        return decoded == name;
    }
};

// Maps what buffer `b` holds: a part of the GLB's BIN chunk (no uri) or a file of its own,
// checked as tinygltf would check it.
std::span<const unsigned char> mapBuffer(const Json& buffer, size_t b, const GltfFile& file, const std::filesystem::path& path,
                                         MappedBuffers& mapped, const std::string& source)
{
    auto length = buffer["byteLength"].get<uint64_t>();
    auto uri = buffer.find("uri");
    std::string error;
    if (uri == buffer.end() || uri->get_ref<const std::string&>().empty()) {
        if (!file.binary) fail(source, fmt::format("buffers[{}] has no uri (only a GLB's BIN chunk holds buffers without one)", b));
        if (!file.has_bin) fail(source, fmt::format("buffers[{}] has no uri but the file has no BIN chunk", b));
        if (length == 0) fail(source, fmt::format("buffers[{}] in the BIN chunk has byteLength 0", b));
        if (length > file.bin_length)
            fail(source, fmt::format("buffers[{}].byteLength {} is more than the BIN chunk holds ({} bytes)", b, length, file.bin_length));
        if (!mapped.glb) {
            std::optional<MappedFile> self = MappedFile::open(path, error);
            if (!self || self->size() != file.size) fail(source, "cannot read file: " + (self ? std::string("it changed while read") : error));
            mapped.glb = mapped.files.size();
            mapped.files.push_back(std::move(*self));
        }
        return mapped.files[*mapped.glb].bytes().subspan(size_t(file.bin_offset), size_t(length));
    }
    std::filesystem::path external = path.parent_path() / urlDecode(uri->get_ref<const std::string&>());
    std::optional<MappedFile> data = MappedFile::open(external, error);
    if (!data) fail(source, fmt::format("buffers[{}]: cannot read {}: {}", b, external.string(), error));
    if (data->size() != length)
        fail(source, fmt::format("buffers[{}]: {} has size {} bytes, not the byteLength {}", b, external.string(), data->size(), length));
    mapped.files.push_back(std::move(*data));
    return mapped.files.back().bytes();
}

// The JSON to hand tinygltf: every buffer in the BIN chunk or a file of its own is mapped
// (see MappedBuffers) and appears to tinygltf under a made-up uri with byteLength 1, added
// to the file's own text (which tinygltf then reads exactly as the file has it). Empty when
// no buffer is mapped (the text is then handed over as it is).
std::string jsonForTinygltf(const Json& root, const GltfFile& file, const std::filesystem::path& path, MappedBuffers& mapped,
                            const std::string& source)
{
    auto buffers = root.find("buffers");
    if (buffers == root.end()) return {};
    auto isMapped = [](const Json& buffer) {
        auto uri = buffer.find("uri");
        return uri == buffer.end() || !uri->get_ref<const std::string&>().starts_with("data:");
    };
    if (std::none_of(buffers->begin(), buffers->end(), isMapped)) return {};
    // A name that no URI in the file resolves to, nor any path that tinygltf joins from one.
    std::vector<std::string> uris;
    size_t longest = 0;
    for (const char* list : {"buffers", "images"}) {
        auto items = root.find(list);
        if (items == root.end()) continue;
        for (const Json& item : *items) {
            auto uri = item.find("uri");
            if (uri == item.end()) continue;
            uris.push_back(urlDecode(uri->get_ref<const std::string&>()));
            longest = std::max(longest, uris.back().size());
        }
    }
    mapped.name = "tessera-mapped-buffer-";
    if (std::any_of(uris.begin(), uris.end(), [&](const std::string& uri) { return uri.find(mapped.name) != std::string::npos; }))
        mapped.name.append(longest + 1 - std::min(longest, mapped.name.size()), 'x');
    std::optional<std::vector<BufferScanner::Element>> elements = BufferScanner(file.json).buffers();
    if (!elements || elements->size() != buffers->size()) fail(source, "cannot find the buffers in the JSON");
    std::string text;
    text.reserve(file.json.size() + buffers->size() * (mapped.name.size() + 40));
    size_t copied = 0;
    mapped.mapped.assign(buffers->size(), std::nullopt);
    for (size_t b = 0; b < buffers->size(); ++b) {
        const Json& buffer = (*buffers)[b];
        if (!isMapped(buffer)) continue;
        mapped.mapped[b] = mapBuffer(buffer, b, file, path, mapped, source);
        // Last in the object, so that they win over the file's own members.
        const BufferScanner::Element& element = (*elements)[b];
        text.append(file.json, copied, element.close - copied);
        text += fmt::format("{}\"uri\":\"{}{}\",\"byteLength\":1", element.empty ? "" : ",", mapped.name, b);
        copied = element.close;
    }
    text.append(file.json, copied);
    if (text.size() > std::numeric_limits<unsigned int>::max()) fail(source, "the JSON is over 4 GiB");
    return text;
}

tinygltf::Model parseModel(std::string_view json, MappedBuffers& mapped, const std::filesystem::path& path, const std::string& source)
{
    tinygltf::TinyGLTF gltf;
    gltf.SetImageLoader(skipImage, nullptr);
    gltf.SetFsCallbacks(tinygltf::FsCallbacks{fileExists, expandFilePath, readWholeFile, writeWholeFile, &mapped});
    std::string base_dir = path.parent_path().string();
    if (base_dir.empty()) base_dir = ".";
    tinygltf::Model model;
    std::string err;
    std::string warn;
    bool ok = false;
    try {
        // A GLB too: its container was checked, and its BIN chunk is mapped.
        ok = gltf.LoadASCIIFromString(&model, &err, &warn, json.data(), static_cast<unsigned int>(json.size()), base_dir);
    } catch (const std::exception& e) {
        fail(source, std::string("tinygltf failed: ") + e.what());
    }
    if (!warn.empty()) spdlog::debug("{}: tinygltf: {}", source, oneLine(warn));
    if (!ok) fail(source, err.empty() ? std::string("tinygltf could not load the file") : err);
    return model;
}

// Checks the JSON ourselves (reserving the scene's arrays from it) and maps the buffers, then
// lets tinygltf parse it while the arrays are faulted in beside.
tinygltf::Model loadModel(const std::filesystem::path& path, const std::string& source, Scene& scene, Prefault& prefault,
                          MappedBuffers& mapped)
{
    GltfFile file = readGltfFile(path, source);
    std::string json;
    {
        Json root = parseJson(file.json, source);
        checkVersion(root, source);
        SchemaChecker(source).check(root);
        checkExtensions(root, source);
        checkBufferViewRanges(root, source);
        if (file.binary && !file.bin_problem.empty()) fail(source, "invalid glTF binary: " + file.bin_problem);
        json = jsonForTinygltf(root, file, path, mapped, source);
        reserveScene(root, file, path, scene, prefault);
    }
    if (!json.empty()) std::string().swap(file.json);
    return parseModel(json.empty() ? std::string_view(file.json) : std::string_view(json), mapped, path, source);
}

}  // namespace

Scene loadGltf(const std::filesystem::path& path)
{
    std::string source = path.string();
    Scene scene;
    Prefault prefault;  // of the scene's arrays, stopped before they could be freed
    MappedBuffers mapped;
    auto start = SteadyClock::now();
    tinygltf::Model model = loadModel(path, source, scene, prefault, mapped);
    if (secondsSince(start) >= 2.0)
        spdlog::info("{}: parsed {} nodes and {} accessors in {:.1f} s", source, model.nodes.size(), model.accessors.size(),
                     secondsSince(start));
    GltfLoader(model, mapped.bytes(model, source), [&mapped] { mapped.release(); }, source, scene).load();
    prefault.stop();
    validateScene(scene, source);
    return scene;
}

std::vector<std::filesystem::path> gltfExternalFiles(const std::filesystem::path& path)
{
    std::vector<std::filesystem::path> files;
    try {
        GltfFile file = readGltfFile(path, path.string());
        Json json = Json::parse(file.json, nullptr, false);
        if (!json.is_object()) return files;
        auto buffers = json.find("buffers");
        if (buffers == json.end() || !buffers->is_array()) return files;
        std::filesystem::path base = path.parent_path();
        for (const Json& buffer : *buffers) {
            if (!buffer.is_object()) continue;
            auto uri = buffer.find("uri");
            if (uri == buffer.end() || !uri->is_string()) continue;
            const std::string& text = uri->get_ref<const std::string&>();
            if (text.starts_with("data:")) continue;
            files.push_back(base / urlDecode(text));
        }
    } catch (const InputError&) {
        files.clear();
    }
    return files;
}

}  // namespace tessera
