// Reading a glTF file: the GLB container, the buffers mapped rather than read, and the JSON
// handed to tinygltf with file callbacks that answer for the mapped buffers.
#include <algorithm>
#include <cctype>
#include <limits>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "loaders/gltf_loader_parts.h"
#include "loaders/tinygltf_load.h"
#include "util/file.h"

namespace tessera::gltf_loader {
namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kGlbChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kGlbChunkBin = 0x004E4942;   // "BIN\0"
constexpr size_t kGlbHeaderSize = 12;
constexpr size_t kGlbChunkHeaderSize = 8;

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

}  // namespace

uint32_t readLe32(const unsigned char* p)
{
    return uint32_t{p[0]} | (uint32_t{p[1]} << 8) | (uint32_t{p[2]} << 16) | (uint32_t{p[3]} << 24);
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

// ---- mapped buffers --------------------------------------------------------------------------

int MappedBuffers::bufferOf(const std::string& path) const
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

std::vector<std::span<const unsigned char>> MappedBuffers::bytes(const tinygltf::Model& model, const std::string& source) const
{
    if (model.buffers.size() != mapped.size() && !mapped.empty())
        fail(source, fmt::format("tinygltf read {} buffers where the JSON has {}", model.buffers.size(), mapped.size()));
    std::vector<std::span<const unsigned char>> out;
    for (size_t b = 0; b < model.buffers.size(); ++b)
        out.push_back(b < mapped.size() && mapped[b] ? *mapped[b] : std::span<const unsigned char>(model.buffers[b].data));
    return out;
}

void MappedBuffers::release() const
{
    for (const MappedFile& file : files) file.release();
}

namespace {

// ---- tinygltf's file callbacks ---------------------------------------------------------------

bool fileExists(const std::string& path, void* user)
{
    if (static_cast<const MappedBuffers*>(user)->bufferOf(path) >= 0) return true;
    std::error_code ec;
    return std::filesystem::is_regular_file(path, ec);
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

}  // namespace

std::string jsonForTinygltf(Json& root, const GltfFile& file, const std::filesystem::path& path, MappedBuffers& mapped,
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
    mapped.mapped.assign(buffers->size(), std::nullopt);
    for (size_t b = 0; b < buffers->size(); ++b) {
        Json& buffer = (*buffers)[b];
        if (!isMapped(buffer)) continue;
        mapped.mapped[b] = mapBuffer(buffer, b, file, path, mapped, source);  // reads the real byteLength first
        buffer["uri"] = fmt::format("{}{}", mapped.name, b);
        buffer["byteLength"] = 1;
    }
    // One JSON parser, no second to keep right: dumping costs 0.09 s more than splicing did on a 71.6 MB JSON (<2% of its 5 s load).
    std::string text = root.dump();
    if (text.size() > std::numeric_limits<unsigned int>::max()) fail(source, "the JSON is over 4 GiB");
    return text;
}

tinygltf::Model parseModel(std::string_view json, MappedBuffers& mapped, const std::filesystem::path& path, const std::string& source)
{
    // As JSON text, a GLB too: its container was checked, and its BIN chunk is mapped.
    TinygltfResult parsed = loadWithTinygltf(json, false, path, fileExists, readWholeFile, &mapped, source);
    if (parsed.threw) fail(source, "tinygltf failed: " + *parsed.threw);
    if (!parsed.ok) fail(source, parsed.err.empty() ? std::string("tinygltf could not load the file") : parsed.err);
    return std::move(parsed.model);
}

}  // namespace tessera::gltf_loader
