// Reading the accessors of a glTF scene: decoding their components, sparse ones patched,
// every range checked against the buffers' real sizes, and the budget of what the file may
// make the loader allocate.
#include <algorithm>
#include <bit>
#include <limits>
#include <type_traits>
#include <utility>

#include <fmt/format.h>

#include "loaders/gltf_loader_parts.h"
#include "loaders/gltf_types.h"

namespace tessera::gltf_loader {
namespace {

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

}  // namespace

AccessorReader::AccessorReader(const tinygltf::Model& model, std::vector<std::span<const unsigned char>> buffers, std::string source)
    : model_(model), buffers_(std::move(buffers)), source_(std::move(source)), float_accessors_(model.accessors.size()),
      index_accessors_(model.accessors.size())
{
    uint64_t data_bytes = 0;
    for (std::span<const unsigned char> buffer : buffers_) data_bytes += buffer.size();
    budget_ = kBudgetPerDataByte * data_bytes + kBudgetBase;
}

void AccessorReader::charge(uint64_t bytes, const std::string& what)
{
    charged_ += bytes;
    if (charged_ > budget_)
        fail(fmt::format("{}: the geometry expands to more than {} MiB, far beyond the file's data", what, budget_ >> 20));
}

void AccessorReader::fail(std::string_view problem) const
{
    gltf_loader::fail(source_, problem);
}

// The bytes of a bufferView, checked against the buffer's real size.
std::span<const unsigned char> AccessorReader::viewBytes(int view_index, const std::string& what) const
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
void AccessorReader::checkRange(std::span<const unsigned char> bytes, size_t offset, size_t count, size_t stride, size_t element_size,
                                const std::string& what) const
{
    size_t size = bytes.size();
    if (offset > size || element_size > size - offset || (count - 1) > (size - offset - element_size) / stride)
        fail(fmt::format("{}: {} elements of {} bytes at offset {} (stride {}) run past the end of its {}-byte bufferView", what,
                         count, element_size, offset, stride, size));
}

const tinygltf::Accessor& AccessorReader::accessor(int index, int expected_type, const std::string& what) const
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

template <typename T>
const Elements<T>& AccessorReader::decoded(int index, int expected_type, const std::string& what)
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
std::vector<std::optional<Elements<T>>>& AccessorReader::cacheFor()
{
    if constexpr (std::is_same_v<T, float>) return float_accessors_;
    else return index_accessors_;
}

template <typename T>
Elements<T> AccessorReader::readAccessor(int index, int expected_type, const std::string& what)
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
void AccessorReader::applySparse(const tinygltf::Accessor& a, int index, std::vector<T>& out, const std::string& what)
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

// Used with floats (positions, normals) and indices alone.
template const Elements<float>& AccessorReader::decoded<float>(int, int, const std::string&);
template const Elements<uint32_t>& AccessorReader::decoded<uint32_t>(int, int, const std::string&);

}  // namespace tessera::gltf_loader
