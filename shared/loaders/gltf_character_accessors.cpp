// Reading glTF accessors for the character loader, every range checked against the data
// tinygltf really loaded (the JSON's lengths are not to be trusted).
#include <algorithm>
#include <bit>
#include <span>

#include <fmt/format.h>

#include "loaders/gltf_character_parts.h"
#include "loaders/gltf_types.h"

namespace tessera::gltf_character {
namespace {

// An accessor without a bufferView is zeros the file does not pay for: bounded.
constexpr size_t kMaxUnbackedElements = size_t{1} << 20;

struct ComponentType {
    int gltf;
    uint32_t bit;
    size_t size;
    const char* name;
};

constexpr ComponentType kComponentTypes[] = {
    {TINYGLTF_COMPONENT_TYPE_BYTE, kByte, 1, "BYTE"},
    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, kUnsignedByte, 1, "UNSIGNED_BYTE"},
    {TINYGLTF_COMPONENT_TYPE_SHORT, kShort, 2, "SHORT"},
    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, kUnsignedShort, 2, "UNSIGNED_SHORT"},
    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, kUnsignedInt, 4, "UNSIGNED_INT"},
    {TINYGLTF_COMPONENT_TYPE_FLOAT, kFloat, 4, "FLOAT"},
};

const ComponentType* findComponentType(int gltf)
{
    for (const ComponentType& type : kComponentTypes) {
        if (type.gltf == gltf) return &type;
    }
    return nullptr;
}


uint32_t readLittleEndian(const unsigned char* p, size_t size)
{
    uint32_t value = 0;
    for (size_t i = 0; i < size; ++i) value |= uint32_t{p[i]} << (8 * i);
    return value;
}

double decodeComponent(const unsigned char* p, const ComponentType& type, bool normalized)
{
    uint32_t raw = readLittleEndian(p, type.size);
    switch (type.bit) {
    case kFloat: return double(std::bit_cast<float>(raw));
    case kByte: {
        double v = static_cast<int8_t>(static_cast<uint8_t>(raw));
        return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case kShort: {
        double v = static_cast<int16_t>(static_cast<uint16_t>(raw));
        return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case kUnsignedByte: return normalized ? raw / 255.0 : double(raw);
    case kUnsignedShort: return normalized ? raw / 65535.0 : double(raw);
    default: return normalized ? raw / 4294967295.0 : double(raw);
    }
}

// The bytes of bufferView `view`, checked against what its buffer really holds.
std::span<const unsigned char> viewBytes(const Context& context, int view, const std::string& what)
{
    size_t v = checkedIndex(context, view, context.model.bufferViews.size(), what + " bufferView");
    const tinygltf::BufferView& buffer_view = context.model.bufferViews[v];
    size_t b = checkedIndex(context, buffer_view.buffer, context.model.buffers.size(), fmt::format("bufferView {} buffer", v));
    const std::vector<unsigned char>& data = context.model.buffers[b].data;
    if (buffer_view.byteOffset > data.size() || buffer_view.byteLength > data.size() - buffer_view.byteOffset)
        context.fail(fmt::format("bufferView {} (offset {}, length {}) runs past the end of buffer {}, which holds {} bytes", v,
                                 buffer_view.byteOffset, buffer_view.byteLength, b, data.size()));
    return std::span<const unsigned char>(data.data() + buffer_view.byteOffset, buffer_view.byteLength);
}

// Checks that `count` (>= 1) elements of `element_size` bytes, `stride` (>= element_size)
// apart from `offset`, lie within `bytes`.
void checkRange(const Context& context, std::span<const unsigned char> bytes, size_t offset, size_t count, size_t stride,
                size_t element_size, const std::string& what)
{
    size_t size = bytes.size();
    if (offset > size || element_size > size - offset || count - 1 > (size - offset - element_size) / stride)
        context.fail(fmt::format("{}: {} elements of {} bytes from offset {} (stride {}) run past the end of its {}-byte bufferView",
                                 what, count, element_size, offset, stride, size));
}

const ComponentType& checkRule(const Context& context, const tinygltf::Accessor& accessor, const AccessorRule& rule,
                               const std::string& where)
{
    if (accessor.type != rule.type) context.fail(fmt::format("{} is {}, not {}", where, gltfTypeName(accessor.type), gltfTypeName(rule.type)));
    const ComponentType* type = findComponentType(accessor.componentType);
    if (!type || (type->bit & rule.component_types) == 0)
        context.fail(fmt::format("{} has component type {}, which is not allowed here", where,
                                 type ? type->name : fmt::format("{}", accessor.componentType)));
    if (type->bit != kFloat && rule.normalized == Normalized::Required && !accessor.normalized)
        context.fail(fmt::format("{} has integer components that are not normalized", where));
    if (type->bit != kFloat && rule.normalized == Normalized::Forbidden && accessor.normalized)
        context.fail(fmt::format("{} is normalized, which is not allowed here", where));
    if (accessor.count == 0) context.fail(fmt::format("{} has no elements", where));
    return *type;
}

void readDense(const Context& context, const tinygltf::Accessor& accessor, const ComponentType& type, AccessorValues& out,
               const std::string& where)
{
    if (accessor.bufferView == -1) {
        // No bufferView: zeros (which sparse values then replace).
        if (accessor.count > kMaxUnbackedElements) context.fail(fmt::format("{} has too many elements for one without data", where));
        out.values.assign(out.count * out.components, 0.0);
        return;
    }
    std::span<const unsigned char> bytes = viewBytes(context, accessor.bufferView, where);
    size_t element_size = out.components * type.size;
    size_t stride = context.model.bufferViews[size_t(accessor.bufferView)].byteStride;
    if (stride == 0) stride = element_size;
    if (stride < element_size)
        context.fail(fmt::format("{}: its bufferView's stride {} is less than an element's {} bytes", where, stride, element_size));
    checkRange(context, bytes, accessor.byteOffset, out.count, stride, element_size, where);
    out.values.resize(out.count * out.components);
    const unsigned char* base = bytes.data() + accessor.byteOffset;
    for (size_t i = 0; i < out.count; ++i) {
        for (size_t k = 0; k < out.components; ++k)
            out.values[i * out.components + k] = decodeComponent(base + i * stride + k * type.size, type, accessor.normalized);
    }
}

void applySparse(const Context& context, const tinygltf::Accessor& accessor, const ComponentType& type, AccessorValues& out,
                 const std::string& where)
{
    const auto& sparse = accessor.sparse;
    if (sparse.count < 1 || size_t(sparse.count) > out.count)
        context.fail(fmt::format("{}: sparse count {} is not in 1..{}", where, sparse.count, out.count));
    const ComponentType* index_type = findComponentType(sparse.indices.componentType);
    if (!index_type || (index_type->bit & (kUnsignedByte | kUnsignedShort | kUnsignedInt)) == 0)
        context.fail(fmt::format("{}: sparse indices are not of an unsigned integer type", where));
    if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0) context.fail(fmt::format("{}: negative sparse byteOffset", where));
    auto count = size_t(sparse.count);
    auto index_offset = size_t(sparse.indices.byteOffset);
    auto value_offset = size_t(sparse.values.byteOffset);
    size_t element_size = out.components * type.size;
    std::span<const unsigned char> indices = viewBytes(context, sparse.indices.bufferView, where + " sparse indices");
    std::span<const unsigned char> values = viewBytes(context, sparse.values.bufferView, where + " sparse values");
    checkRange(context, indices, index_offset, count, index_type->size, index_type->size, where + " sparse indices");
    checkRange(context, values, value_offset, count, element_size, element_size, where + " sparse values");
    for (size_t k = 0; k < count; ++k) {
        uint32_t element = readLittleEndian(indices.data() + index_offset + k * index_type->size, index_type->size);
        if (element >= out.count)
            context.fail(fmt::format("{}: sparse index {} is {}, past its {} elements", where, k, element, out.count));
        const unsigned char* value = values.data() + value_offset + k * element_size;
        for (size_t c = 0; c < out.components; ++c)
            out.values[element * out.components + c] = decodeComponent(value + c * type.size, type, accessor.normalized);
    }
}

}  // namespace

size_t checkedIndex(const Context& context, int index, size_t size, const std::string& what)
{
    if (index < 0 || size_t(index) >= size) context.fail(fmt::format("{} {} does not exist (there are {})", what, index, size));
    return size_t(index);
}

const AccessorValues& readAccessor(Context& context, int index, const AccessorRule& rule, const std::string& what)
{
    size_t a = checkedIndex(context, index, context.model.accessors.size(), what + " accessor");
    const tinygltf::Accessor& accessor = context.model.accessors[a];
    std::string where = fmt::format("{} (accessor {})", what, a);
    // Checked at every use: one accessor may serve two uses with different rules.
    const ComponentType& type = checkRule(context, accessor, rule, where);
    context.decoded.resize(context.model.accessors.size());
    std::optional<AccessorValues>& slot = context.decoded[a];
    if (slot) return *slot;
    AccessorValues out;
    out.count = accessor.count;
    out.components = gltfComponentCount(accessor.type);  // only the types its rules allow: no padded matrices
    out.component_bits = type.bit;
    readDense(context, accessor, type, out, where);  // which bounds the count by the data
    context.charge(uint64_t{out.count} * out.components * sizeof(double), where);
    if (accessor.sparse.isSparse) applySparse(context, accessor, type, out, where);
    slot = std::move(out);
    return *slot;
}

}  // namespace tessera::gltf_character
