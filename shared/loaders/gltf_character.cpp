// Loading a glTF character: the file (checked before tinygltf sees it), the node graph, and
// the parts put together (gltf_character_*.cpp).
#include "loaders/gltf_character.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "loaders/gltf_character_parts.h"
#include "loaders/gltf_types.h"
#include "loaders/tinygltf_load.h"
#include "util/error.h"
#include "util/text.h"
#include "util/file.h"

namespace tessera {
namespace gltf_character {
namespace {

// Characters are small; this bounds what one file (and each of its buffers) may make us read.
constexpr uint64_t kMaxFileBytes = uint64_t{512} << 20;
// nlohmann's parser, inside tinygltf, recurses per level of nesting.
constexpr int kMaxJsonDepth = 64;
// What may be decoded and built: this many bytes per byte of buffer data, plus a base.
constexpr uint64_t kBudgetPerDataByte = 64;
constexpr uint64_t kBudgetBase = uint64_t{64} << 20;
// Node chains this deep are broken or hostile (joints and roots walk them).
constexpr size_t kMaxNodeDepth = 1000;
constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kGlbJson = 0x4E4F534A;   // "JSON"
constexpr size_t kGlbHeader = 12;
constexpr size_t kGlbChunkHeader = 8;


// tinygltf's messages quote the file's URIs, data: URIs (whole buffers) too: those are cut short.
std::string shortenDataUris(std::string text)
{
    constexpr size_t kKept = 40;
    for (size_t at = text.find("data:"); at != std::string::npos; at = text.find("data:", at + 1)) {
        size_t end = text.find_first_of(" \n\r\t'\"", at);
        if (end == std::string::npos) end = text.size();
        if (end - at > kKept + 3) text.replace(at + kKept, end - at - kKept, "...");
    }
    return text;
}

[[noreturn]] void failFile(const std::string& source, std::string_view problem)
{
    throw InputError(source + ": " + oneLine(problem));
}

// ---- tinygltf's file callbacks (loaders/tinygltf_load.h sets the others) ----

bool fileExists(const std::string& path, void*)
{
    std::error_code ec;
    return std::filesystem::is_regular_file(path, ec);
}

bool isImagePath(const std::string& path)
{
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    for (const char* image : {".png", ".jpg", ".jpeg", ".ktx", ".ktx2", ".webp", ".dds", ".basis", ".gif", ".bmp", ".tga"}) {
        if (ext == image) return true;
    }
    return false;
}

bool readWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*)
{
    if (isImagePath(path)) {  // never decoded: nothing, which tinygltf takes for a missing image
        out->clear();
        return true;
    }
    try {
        std::string bytes = readSmallFile(path, kMaxFileBytes, "glTF buffer");
        out->assign(bytes.begin(), bytes.end());
        return true;
    } catch (const InputError& e) {
        if (err) *err = e.what();
        return false;
    }
}

// ---- the file ----

uint32_t readLe32(std::string_view bytes, size_t at)
{
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v |= uint32_t{static_cast<unsigned char>(bytes[at + i])} << (8 * i);
    return v;
}

// The JSON chunk of a GLB, its container checked: tinygltf trusts the BIN chunk's length
// further than the data goes.
std::string_view glbJson(std::string_view bytes, const std::string& source)
{
    if (bytes.size() < kGlbHeader + kGlbChunkHeader) failFile(source, "truncated glTF binary header");
    if (uint32_t version = readLe32(bytes, 4); version != 2) failFile(source, fmt::format("unsupported glTF binary version {}", version));
    uint64_t length = readLe32(bytes, 8);
    if (length > bytes.size()) failFile(source, fmt::format("truncated: the header says {} bytes, the file has {}", length, bytes.size()));
    uint64_t json_length = readLe32(bytes, 12);
    if (readLe32(bytes, 16) != kGlbJson) failFile(source, "the first GLB chunk is not JSON");
    uint64_t json_end = kGlbHeader + kGlbChunkHeader + json_length;
    if (json_end > length) failFile(source, "truncated: the JSON chunk runs past the end of the file");
    if (json_end < length) {
        if (length - json_end < kGlbChunkHeader) failFile(source, "truncated GLB chunk header");
        if (json_end + kGlbChunkHeader + readLe32(bytes, size_t(json_end)) > length)
            failFile(source, "truncated: the BIN chunk runs past the end of the file");
    }
    return bytes.substr(kGlbHeader + kGlbChunkHeader, size_t(json_length));
}

tinygltf::Model parseFile(const std::filesystem::path& path, const std::string& source)
{
    std::string bytes = readSmallFile(path, kMaxFileBytes, "glTF character");
    bool binary = bytes.size() >= 4 && readLe32(bytes, 0) == kGlbMagic;
    std::string_view json = binary ? glbJson(bytes, source) : std::string_view(bytes);
    if (jsonDepth(json) > kMaxJsonDepth) failFile(source, fmt::format("the JSON is nested deeper than {} levels", kMaxJsonDepth));
    // bytes.size() < kMaxFileBytes, as tinygltf's 4 GiB limit wants
    TinygltfResult parsed = loadWithTinygltf(bytes, binary, path, fileExists, readWholeFile, nullptr, source);
    if (parsed.threw) failFile(source, "tinygltf failed: " + *parsed.threw);
    if (!parsed.ok) failFile(source, parsed.err.empty() ? std::string("tinygltf could not load the file") : shortenDataUris(parsed.err));
    return std::move(parsed.model);
}

// ---- the node graph ----

// By node: its parent, -1 for none; fails unless the graph is a forest.
std::vector<int> nodeParents(const Context& context)
{
    const auto& nodes = context.model.nodes;
    std::vector<int> parents(nodes.size(), -1);
    for (size_t n = 0; n < nodes.size(); ++n) {
        for (int child : nodes[n].children) {
            size_t c = checkedIndex(context, child, nodes.size(), fmt::format("node {} child", n));
            if (parents[c] >= 0) context.fail(fmt::format("node {} has two parents (nodes {} and {})", c, parents[c], n));
            parents[c] = int(n);
        }
    }
    // With one parent each, a cycle is a chain of parents that comes back to itself. Each
    // node is walked once: up to a node done before (whose depth is known) or a root.
    constexpr size_t kNew = 0;
    constexpr size_t kOnChain = ~size_t{0};
    std::vector<size_t> depth(nodes.size(), kNew);  // else 1 for a root, ...
    std::vector<size_t> chain;
    for (size_t n = 0; n < nodes.size(); ++n) {
        chain.clear();
        int a = int(n);
        for (; a >= 0 && depth[size_t(a)] == kNew; a = parents[size_t(a)]) {
            depth[size_t(a)] = kOnChain;
            chain.push_back(size_t(a));
        }
        if (a >= 0 && depth[size_t(a)] == kOnChain) context.fail(fmt::format("the node graph has a cycle through node {}", a));
        size_t above = a >= 0 ? depth[size_t(a)] : 0;
        for (size_t k = chain.size(); k-- > 0;) depth[chain[k]] = ++above;
        if (above > kMaxNodeDepth) context.fail(fmt::format("the node hierarchy is deeper than {} levels", kMaxNodeDepth));
    }
    return parents;
}

// The first node with a mesh and a skin; warns of the other nodes' meshes.
size_t skinnedMeshNode(const Context& context)
{
    const auto& nodes = context.model.nodes;
    std::optional<size_t> found;
    size_t others = 0;
    for (size_t n = 0; n < nodes.size(); ++n) {
        if (nodes[n].mesh == -1) continue;
        if (!found && nodes[n].skin != -1) found = n;
        else ++others;
    }
    if (!found) context.fail("no node has both a mesh and a skin (the file has no skinned mesh)");
    if (others > 0) spdlog::warn("{}: ignoring the meshes of {} other nodes (a character is one skinned mesh)", context.source, others);
    return *found;
}

void checkExtensions(const Context& context)
{
    for (const std::string& extension : context.model.extensionsRequired) {
        if (extension == "KHR_draco_mesh_compression" || extension == "EXT_meshopt_compression" || extension == "KHR_meshopt_compression")
            context.fail(fmt::format("compressed meshes ({}) are not supported", extension));
    }
}

uint64_t dataBytes(const tinygltf::Model& model)
{
    uint64_t bytes = 0;
    for (const tinygltf::Buffer& buffer : model.buffers) bytes += buffer.data.size();
    return bytes;
}

}  // namespace

void Context::fail(std::string_view problem) const
{
    failFile(source, problem);
}

void Context::charge(uint64_t bytes, std::string_view what)
{
    charged += bytes;
    if (charged > budget) fail(fmt::format("{}: the file expands to more than {} MiB, far beyond its data", what, budget >> 20));
}

}  // namespace gltf_character

Character loadGltfCharacter(const std::filesystem::path& path)
{
    using namespace gltf_character;
    std::string source = path.string();
    tinygltf::Model model = parseFile(path, source);
    Context context{model, source, {}, kBudgetPerDataByte * dataBytes(model) + kBudgetBase, 0, {}};
    checkExtensions(context);
    context.parents = nodeParents(context);
    size_t node = skinnedMeshNode(context);
    size_t skin = checkedIndex(context, model.nodes[node].skin, model.skins.size(), fmt::format("node {} skin", node));
    size_t mesh = checkedIndex(context, model.nodes[node].mesh, model.meshes.size(), fmt::format("node {} mesh", node));
    Character character;
    character.name = path.stem().string();
    Skeleton skeleton = readSkeleton(context, int(skin));
    readMesh(context, int(mesh), skeleton, character);
    character.animations = readAnimations(context, skeleton);
    character.joints = std::move(skeleton.joints);
    character.walk_speed = 0.0f;
    validateCharacter(character, source);
    return character;
}

}  // namespace tessera
