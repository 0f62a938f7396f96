// The JSON checks of the glTF scene loader: what tinygltf would not check, or would quietly
// drop (the version, the schema's JSON types, the extensions, the bufferViews' ranges).
#include <algorithm>
#include <initializer_list>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "loaders/gltf_loader_parts.h"
#include "loaders/gltf_types.h"

namespace tessera::gltf_loader {
namespace {

// tinygltf copies nested JSON (extras) recursively; deep nesting must not reach it.
constexpr int kMaxJsonDepth = 64;
constexpr uint64_t kMaxJsonInteger = uint64_t{1} << 53;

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

}  // namespace

Json parseJson(std::string_view text, const std::string& source)
{
    if (jsonDepth(text) > kMaxJsonDepth) fail(source, fmt::format("JSON is nested deeper than {} levels", kMaxJsonDepth));
    try {
        return Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
        fail(source, std::string("invalid JSON: ") + e.what());
    }
}

void checkGltfJson(const Json& root, const std::string& source)
{
    checkVersion(root, source);
    SchemaChecker(source).check(root);
    checkExtensions(root, source);
    checkBufferViewRanges(root, source);
}

}  // namespace tessera::gltf_loader
