// The skinned mesh of a glTF character: its primitives' triangles, distinct vertices, skin
// weights and charts.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "loaders/gltf_character_parts.h"

namespace tessera::gltf_character {
namespace {

constexpr uint32_t kUnused = ~uint32_t{0};
constexpr uint32_t kIntegers = kByte | kUnsignedByte | kShort | kUnsignedShort;
// Weights summing to one within this (plus the rounding of quantized weights) pass as such.
constexpr double kWeightSumTolerance = 2e-3;

const AccessorRule kPositionRule{TINYGLTF_TYPE_VEC3, kFloat | kIntegers, Normalized::Either};
const AccessorRule kNormalRule{TINYGLTF_TYPE_VEC3, kFloat | kByte | kShort, Normalized::Required};
const AccessorRule kTexcoordRule{TINYGLTF_TYPE_VEC2, kFloat | kIntegers, Normalized::Either};
const AccessorRule kJointsRule{TINYGLTF_TYPE_VEC4, kUnsignedByte | kUnsignedShort, Normalized::Forbidden};
const AccessorRule kWeightsRule{TINYGLTF_TYPE_VEC4, kFloat | kUnsignedByte | kUnsignedShort, Normalized::Required};
const AccessorRule kIndicesRule{TINYGLTF_TYPE_SCALAR, kUnsignedByte | kUnsignedShort | kUnsignedInt, Normalized::Forbidden};

// Float values compared and hashed by their bits (+0 and -0 made one).
template <size_t N>
struct Bits {
    std::array<uint32_t, N> words{};

    void set(size_t at, float value) { words[at] = std::bit_cast<uint32_t>(value + 0.0f); }
    bool operator==(const Bits&) const = default;
};

struct BitsHash {
    template <size_t N>
    size_t operator()(const Bits<N>& bits) const
    {
        uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a over the words
        for (uint32_t w : bits.words) h = (h ^ w) * 0x100000001b3ull;
        return size_t(h ^ (h >> 32));
    }
};

using VertexKey = Bits<16>;  // position, normal, texcoord, joints (two to a word), weights

struct WeightSet {
    const AccessorValues* joints;
    const AccessorValues* weights;
};

// One primitive's attributes as read, by glTF vertex.
struct PrimitiveData {
    std::string what;  // "mesh M primitive P"
    size_t count = 0;  // vertices
    const AccessorValues* positions = nullptr;
    const AccessorValues* normals = nullptr;    // or none
    const AccessorValues* texcoords = nullptr;  // or none
    std::vector<WeightSet> weight_sets;
    double weight_tolerance = kWeightSumTolerance;
};

struct Influence {
    uint16_t joint;  // of the character (the skin's joint reordered)
    double weight;
};

int attribute(const tinygltf::Primitive& primitive, const std::string& name)
{
    auto it = primitive.attributes.find(name);
    return it == primitive.attributes.end() ? -1 : it->second;
}

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

glm::vec3 vec3At(const AccessorValues& values, size_t v)
{
    return glm::vec3(float(values.at(v, 0)), float(values.at(v, 1)), float(values.at(v, 2)));
}

// Half a quantization step per weight, summed over the four of a set.
double quantizationTolerance(uint32_t component_bits)
{
    if (component_bits == kUnsignedByte) return 4 * 0.5 / 255.0;
    if (component_bits == kUnsignedShort) return 4 * 0.5 / 65535.0;
    return 0.0;
}

// The triangles of a primitive of `mode` from its corners (TRIANGLES: as they are).
std::vector<uint32_t> triangulate(const Context& context, int mode, std::vector<uint32_t> corners, const std::string& what)
{
    if (mode == TINYGLTF_MODE_TRIANGLES) {
        if (corners.size() % 3 != 0) context.fail(fmt::format("{} is TRIANGLES with {} corners, not a multiple of 3", what, corners.size()));
        return corners;
    }
    std::vector<uint32_t> out;
    for (size_t i = 0; i + 2 < corners.size(); ++i) {
        if (mode == TINYGLTF_MODE_TRIANGLE_FAN) out.insert(out.end(), {corners[i + 1], corners[i + 2], corners[0]});
        else if (i % 2 == 0) out.insert(out.end(), {corners[i], corners[i + 1], corners[i + 2]});
        else out.insert(out.end(), {corners[i + 1], corners[i], corners[i + 2]});  // strips alternate their winding
    }
    return out;
}

class MeshBuilder {
public:
    MeshBuilder(Context& context, const Skeleton& skeleton, Character& character)
        : context_(context), skeleton_(skeleton), character_(character)
    {
    }

    void add(int mesh, size_t p)
    {
        const tinygltf::Primitive& primitive = context_.model.meshes[size_t(mesh)].primitives[p];
        std::string what = fmt::format("mesh {} primitive {}", mesh, p);
        int mode = primitive.mode;
        if (mode < TINYGLTF_MODE_POINTS || mode > TINYGLTF_MODE_TRIANGLE_FAN) context_.fail(fmt::format("{} has unknown mode {}", what, mode));
        if (mode < TINYGLTF_MODE_TRIANGLES) {
            ++skipped_;
            return;
        }
        PrimitiveData data = readAttributes(primitive, what);
        std::vector<uint32_t> triangles = triangulate(context_, mode, corners(primitive, data), what);
        if (triangles.empty()) {
            ++skipped_;
            return;
        }
        context_.charge(triangles.size() * (sizeof(uint32_t) + sizeof(Vertex) + sizeof(SkinWeights) + 2 * sizeof(uint32_t)), what);
        if (!colored_) {
            character_.color = materialColor(primitive.material);
            colored_ = true;
        }
        append(data, triangles);
    }

    void finish() const
    {
        if (skipped_ > 0) spdlog::warn("{}: skipped {} primitives without triangles (points, lines or empty)", context_.source, skipped_);
        if (off_sum_ > 0)
            spdlog::warn("{}: the skin weights of {} vertices did not sum to one; normalised them", context_.source, off_sum_);
    }

private:
    Context& context_;
    const Skeleton& skeleton_;
    Character& character_;
    size_t skipped_ = 0;
    size_t off_sum_ = 0;  // vertices whose weights did not sum to one
    uint32_t next_chart_ = 0;
    bool colored_ = false;
    std::vector<Influence> influences_;  // scratch of skinOf

    PrimitiveData readAttributes(const tinygltf::Primitive& primitive, const std::string& what)
    {
        PrimitiveData data;
        data.what = what;
        int position = attribute(primitive, "POSITION");
        if (position == -1) context_.fail(fmt::format("{} has no POSITION", what));
        data.positions = &readAccessor(context_, position, kPositionRule, what + " POSITION");
        data.count = data.positions->count;
        if (data.count >= kUnused) context_.fail(fmt::format("{} has too many vertices", what));
        data.normals = optionalAttribute(primitive, "NORMAL", kNormalRule, data);
        data.texcoords = optionalAttribute(primitive, "TEXCOORD_0", kTexcoordRule, data);
        for (size_t set = 0;; ++set) {
            int joints = attribute(primitive, fmt::format("JOINTS_{}", set));
            int weights = attribute(primitive, fmt::format("WEIGHTS_{}", set));
            if (joints == -1 && weights == -1 && set > 0) break;
            if (joints == -1 || weights == -1)
                context_.fail(fmt::format("{} has {} without {}", what, joints == -1 ? "WEIGHTS" : "JOINTS",
                                          fmt::format("{}_{}", joints == -1 ? "JOINTS" : "WEIGHTS", set)));
            WeightSet ws{&sized(joints, kJointsRule, fmt::format("JOINTS_{}", set), data),
                         &sized(weights, kWeightsRule, fmt::format("WEIGHTS_{}", set), data)};
            data.weight_tolerance += quantizationTolerance(ws.weights->component_bits);
            data.weight_sets.push_back(ws);
        }
        return data;
    }

    // An attribute whose count must be the primitive's vertex count.
    const AccessorValues& sized(int index, const AccessorRule& rule, const std::string& name, const PrimitiveData& data)
    {
        const AccessorValues& values = readAccessor(context_, index, rule, data.what + " " + name);
        if (values.count != data.count)
            context_.fail(fmt::format("{} has {} {} values for {} positions", data.what, values.count, name, data.count));
        return values;
    }

    const AccessorValues* optionalAttribute(const tinygltf::Primitive& primitive, const char* name, const AccessorRule& rule,
                                            const PrimitiveData& data)
    {
        int index = attribute(primitive, name);
        return index == -1 ? nullptr : &sized(index, rule, name, data);
    }

    // The primitive's corners: its indices, or every vertex in order.
    std::vector<uint32_t> corners(const tinygltf::Primitive& primitive, const PrimitiveData& data)
    {
        std::vector<uint32_t> out;
        if (primitive.indices == -1) {
            out.resize(data.count);
            std::iota(out.begin(), out.end(), 0u);
            return out;
        }
        const AccessorValues& indices = readAccessor(context_, primitive.indices, kIndicesRule, data.what + " indices");
        out.reserve(indices.count);
        for (size_t i = 0; i < indices.count; ++i) {
            double index = indices.values[i];
            if (index >= double(data.count))
                context_.fail(fmt::format("{} index {} is {}, past its {} vertices", data.what, i, index, data.count));
            out.push_back(uint32_t(index));
        }
        return out;
    }

    uint32_t materialColor(int material) const
    {
        if (material == -1) return packColor(0.8f, 0.8f, 0.8f);
        size_t m = checkedIndex(context_, material, context_.model.materials.size(), "material");
        const std::vector<double>& f = context_.model.materials[m].pbrMetallicRoughness.baseColorFactor;
        if (f.size() != 4) return packColor(0.8f, 0.8f, 0.8f);
        auto channel = [](double v) { return std::isnan(v) ? 0.0f : float(std::clamp(v, 0.0, 1.0)); };
        return packColor(channel(f[0]), channel(f[1]), channel(f[2]), channel(f[3]));
    }

    // The vertex's influences over all weight sets, the 4 largest renormalised.
    SkinWeights skinOf(const PrimitiveData& data, size_t v)
    {
        size_t joint_count = skeleton_.joint_of_slot.size();
        influences_.clear();
        double total = 0.0;
        for (const WeightSet& set : data.weight_sets) {
            for (size_t k = 0; k < kMaxJointInfluences; ++k) {
                double joint = set.joints->at(v, k);
                double weight = set.weights->at(v, k);
                if (!std::isfinite(weight)) context_.fail(fmt::format("{} vertex {} has a NaN or infinite weight", data.what, v));
                if (weight < 0.0) context_.fail(fmt::format("{} vertex {} has a negative weight {}", data.what, v, weight));
                if (joint >= double(joint_count))
                    context_.fail(fmt::format("{} vertex {}: joint out of range: joint {} of a skin of {} joints", data.what, v, joint,
                                              joint_count));
                if (weight == 0.0) continue;
                total += weight;
                uint16_t j = skeleton_.joint_of_slot[size_t(joint)];
                auto same = std::find_if(influences_.begin(), influences_.end(), [&](const Influence& i) { return i.joint == j; });
                if (same != influences_.end()) same->weight += weight;
                else influences_.push_back({j, weight});
            }
        }
        if (influences_.empty()) context_.fail(fmt::format("{} vertex {} has all-zero weights", data.what, v));
        if (std::abs(total - 1.0) > data.weight_tolerance) ++off_sum_;
        std::sort(influences_.begin(), influences_.end(),
                  [](const Influence& a, const Influence& b) { return a.weight > b.weight || (a.weight == b.weight && a.joint < b.joint); });
        size_t kept = std::min<size_t>(influences_.size(), kMaxJointInfluences);
        double sum = 0.0;
        for (size_t k = 0; k < kept; ++k) sum += influences_[k].weight;
        SkinWeights out;
        for (size_t k = 0; k < kMaxJointInfluences; ++k) {
            out.joints[k] = k < kept ? influences_[k].joint : uint16_t{0};
            out.weights[k] = k < kept ? float(influences_[k].weight / sum) : 0.0f;
        }
        return out;
    }

    // Smooth normals of the used vertices, over the triangles of vertices of equal position:
    // the file's vertices are split at texture seams, the shading should not be.
    std::vector<glm::vec3> smoothNormals(const PrimitiveData& data, const std::vector<uint32_t>& triangles) const
    {
        std::unordered_map<Bits<3>, uint32_t, BitsHash> of_position;
        std::vector<uint32_t> proxy_of(data.count, kUnused);
        std::vector<Vertex> proxies;
        std::vector<uint32_t> proxy_triangles;
        proxy_triangles.reserve(triangles.size());
        for (uint32_t v : triangles) {
            if (proxy_of[v] == kUnused) {
                glm::vec3 p = vec3At(*data.positions, v);
                Bits<3> key;
                for (int c = 0; c < 3; ++c) key.set(size_t(c), p[c]);
                auto [it, added] = of_position.emplace(key, uint32_t(proxies.size()));
                if (added) proxies.push_back({p, glm::vec3(0.0f)});
                proxy_of[v] = it->second;
            }
            proxy_triangles.push_back(proxy_of[v]);
        }
        computeNormals(proxies, proxy_triangles);
        std::vector<glm::vec3> normals(data.count, glm::vec3(0.0f, 1.0f, 0.0f));
        for (size_t v = 0; v < data.count; ++v) {
            if (proxy_of[v] != kUnused) normals[v] = proxies[proxy_of[v]].normal;
        }
        return normals;
    }

    // The file's normals made unit length; empty where there are none or some is zero.
    std::vector<glm::vec3> fileNormals(const PrimitiveData& data) const
    {
        std::vector<glm::vec3> normals;
        if (!data.normals) return normals;
        normals.resize(data.count);
        for (size_t v = 0; v < data.count; ++v) {
            glm::vec3 n = vec3At(*data.normals, v);
            if (!finite(n)) context_.fail(fmt::format("{} vertex {} has a NaN or infinite normal", data.what, v));
            float length = glm::length(n);
            if (!(length > 1e-6f)) {
                spdlog::warn("{}: {} has zero-length normals; computing its normals", context_.source, data.what);
                return {};
            }
            normals[v] = n / length;
        }
        return normals;
    }

    VertexKey keyOf(const Vertex& vertex, glm::vec2 texcoord, const SkinWeights& skin) const
    {
        VertexKey key;
        for (int c = 0; c < 3; ++c) {
            key.set(size_t(c), vertex.position[c]);
            key.set(size_t(3 + c), vertex.normal[c]);
        }
        key.set(6, texcoord.x);
        key.set(7, texcoord.y);
        key.words[8] = uint32_t(skin.joints[0]) | uint32_t(skin.joints[1]) << 16;
        key.words[9] = uint32_t(skin.joints[2]) | uint32_t(skin.joints[3]) << 16;
        for (size_t k = 0; k < kMaxJointInfluences; ++k) key.set(10 + k, skin.weights[k]);
        return key;
    }

    // Adds the primitive's used vertices, exact duplicates merged, its triangles and charts.
    void append(const PrimitiveData& data, std::vector<uint32_t>& triangles)
    {
        std::vector<glm::vec3> normals = fileNormals(data);
        if (normals.empty()) normals = smoothNormals(data, triangles);
        std::vector<bool> used(data.count, false);
        for (uint32_t v : triangles) used[v] = true;
        auto first = uint32_t(character_.vertices.size());
        std::unordered_map<VertexKey, uint32_t, BitsHash> merged;
        std::vector<uint32_t> vertex_of(data.count, kUnused);
        for (size_t v = 0; v < data.count; ++v) {
            if (!used[v]) continue;
            Vertex vertex{vec3At(*data.positions, v), normals[v]};
            if (!finite(vertex.position)) context_.fail(fmt::format("{} vertex {} has a NaN or infinite position", data.what, v));
            glm::vec2 texcoord(0.0f);
            if (data.texcoords) texcoord = glm::vec2(float(data.texcoords->at(v, 0)), float(data.texcoords->at(v, 1)));
            if (!std::isfinite(texcoord.x) || !std::isfinite(texcoord.y))
                context_.fail(fmt::format("{} vertex {} has a NaN or infinite TEXCOORD_0", data.what, v));
            SkinWeights skin = skinOf(data, v);
            auto [it, added] = merged.emplace(keyOf(vertex, texcoord, skin), uint32_t(character_.vertices.size()));
            if (added) {
                character_.vertices.push_back(vertex);
                character_.skin.push_back(skin);
            }
            vertex_of[v] = it->second;
        }
        for (uint32_t& v : triangles) v = vertex_of[v];
        assignCharts(triangles, first);
        character_.indices.insert(character_.indices.end(), triangles.begin(), triangles.end());
    }

    // Charts of the vertices from `first` on: the connected components of `triangles`,
    // numbered on from the charts so far in the order of their first triangle.
    void assignCharts(const std::vector<uint32_t>& triangles, uint32_t first)
    {
        size_t count = character_.vertices.size() - first;
        std::vector<uint32_t> root(count);
        std::iota(root.begin(), root.end(), 0u);
        auto find = [&](uint32_t v) {
            while (root[v] != v) v = root[v] = root[root[v]];  // path halving
            return v;
        };
        for (size_t t = 0; t < triangles.size(); t += 3) {
            uint32_t a = find(triangles[t] - first);
            for (size_t k = 1; k < 3; ++k) {
                uint32_t b = find(triangles[t + k] - first);
                if (a != b) root[std::max(a, b)] = std::min(a, b);
                a = std::min(a, b);
            }
        }
        std::vector<uint32_t> chart_of_root(count, kUnused);
        for (size_t t = 0; t < triangles.size(); t += 3) {
            uint32_t r = find(triangles[t] - first);
            if (chart_of_root[r] == kUnused) chart_of_root[r] = next_chart_++;
        }
        character_.chart.resize(character_.vertices.size());
        for (size_t v = 0; v < count; ++v) character_.chart[first + v] = chart_of_root[find(uint32_t(v))];
    }
};

}  // namespace

void readMesh(Context& context, int mesh, const Skeleton& skeleton, Character& character)
{
    MeshBuilder builder(context, skeleton, character);
    const std::vector<tinygltf::Primitive>& primitives = context.model.meshes[size_t(mesh)].primitives;
    for (size_t p = 0; p < primitives.size(); ++p) builder.add(mesh, p);
    builder.finish();
    if (character.indices.empty()) context.fail(fmt::format("mesh {} has no triangles", mesh));
}

}  // namespace tessera::gltf_character
