#pragma once
// The parts of the glTF scene loader (loaders/gltf_loader.h), shared by its source files:
// gltf_file.cpp (the file, its mapped buffers, handing it to tinygltf), gltf_schema.cpp (the
// JSON checks), gltf_accessors.cpp (reading accessors) and gltf_loader.cpp (the scene).
// Internal to the loader: nothing here is public API.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json_fwd.hpp>

#include "loaders/tinygltf.h"
#include "util/huge_pages.h"
#include "util/mapped_file.h"

namespace tessera::gltf_loader {

using Json = nlohmann::json;

// Elements of a sparse accessor without a bufferView take memory the file does not pay for.
constexpr size_t kMaxUnbackedElements = size_t{1} << 22;
// Decoded geometry may be this many times the file's binary data (quantized data and
// strips expand), plus a fixed allowance.
constexpr uint64_t kBudgetPerDataByte = 16;
constexpr uint64_t kBudgetBase = uint64_t{256} << 20;

// Throws InputError("SOURCE: problem") (on one line).
[[noreturn]] void fail(const std::string& source, std::string_view problem);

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

uint32_t readLe32(const unsigned char* p);

// ---- the file (gltf_file.cpp) ----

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

// Reads the JSON of a .gltf or .glb, the GLB container checked ourselves: tinygltf trusts
// chunk lengths further than the data goes.
GltfFile readGltfFile(const std::filesystem::path& path, const std::string& source);

// The URIs tinygltf resolves are percent-decoded first, as here (tinygltf's dlib::urldecode).
std::string urlDecode(std::string_view uri);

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
    int bufferOf(const std::string& path) const;

    // Every buffer's bytes, by index: mapped, or as tinygltf loaded them.
    std::vector<std::span<const unsigned char>> bytes(const tinygltf::Model& model, const std::string& source) const;

    // Drops the pages read so far (they are read again if needed): see MappedFile::release.
    void release() const;
};

// The JSON to hand tinygltf: every buffer in the BIN chunk or a file of its own is mapped into
// `mapped` and given its made-up uri and byteLength 1 in `root`, which is then written out.
// Empty when no buffer is mapped (the file's text is then handed over as it is).
std::string jsonForTinygltf(Json& root, const GltfFile& file, const std::filesystem::path& path, MappedBuffers& mapped,
                            const std::string& source);

// What tinygltf makes of `json`, its file callbacks answering for the `mapped` buffers.
tinygltf::Model parseModel(std::string_view json, MappedBuffers& mapped, const std::filesystem::path& path, const std::string& source);

// ---- the JSON checks (gltf_schema.cpp) ----

// The JSON, its nesting bounded before it is parsed.
Json parseJson(std::string_view text, const std::string& source);

// Checks what tinygltf would not, or would quietly drop: the version, the schema's JSON types,
// the extensions, and that every bufferView lies inside its buffer's declared byteLength.
void checkGltfJson(const Json& root, const std::string& source);

// ---- accessors (gltf_accessors.cpp) ----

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

// Reads the accessors of `model` from `buffers` (each buffer's bytes, by index), checked
// against the buffers' real sizes, and keeps the budget of what the file may make the loader
// allocate.
class AccessorReader {
public:
    AccessorReader(const tinygltf::Model& model, std::vector<std::span<const unsigned char>> buffers, std::string source);

    // Accessor `index` as T (float or uint32_t), checked to be of `expected_type`
    // (TINYGLTF_TYPE_*); `what` names its use in errors. Each accessor is read once, however
    // many primitives share it.
    template <typename T>
    const Elements<T>& decoded(int index, int expected_type, const std::string& what);

    // Bounds what a file can make us allocate by what it holds: shared accessors could
    // otherwise expand without limit.
    void charge(uint64_t bytes, const std::string& what);

private:
    const tinygltf::Model& model_;
    std::vector<std::span<const unsigned char>> buffers_;
    std::string source_;
    // By accessor index; each accessor is read once, however many primitives share it.
    std::vector<std::optional<Elements<float>>> float_accessors_;
    std::vector<std::optional<Elements<uint32_t>>> index_accessors_;
    uint64_t budget_ = 0;
    uint64_t charged_ = 0;

    [[noreturn]] void fail(std::string_view problem) const;
    std::span<const unsigned char> viewBytes(int view_index, const std::string& what) const;
    void checkRange(std::span<const unsigned char> bytes, size_t offset, size_t count, size_t stride, size_t element_size,
                    const std::string& what) const;
    const tinygltf::Accessor& accessor(int index, int expected_type, const std::string& what) const;
    template <typename T>
    std::vector<std::optional<Elements<T>>>& cacheFor();
    template <typename T>
    Elements<T> readAccessor(int index, int expected_type, const std::string& what);
    template <typename T>
    void applySparse(const tinygltf::Accessor& a, int index, std::vector<T>& out, const std::string& what);
};

}  // namespace tessera::gltf_loader
