#include "wall/scene_segment.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>
#include <xxhash.h>

#include "util/align.h"
#include "lod/prepare_lod.h"
#include "util/error.h"

namespace tessera {

namespace {

constexpr uint64_t kMagic = 0x314e4353'53455454ull;  // "TTESSCN1"
constexpr uint32_t kVersion = 5;
constexpr size_t kAlign = 64;

static_assert(std::is_trivially_copyable_v<Vertex> && std::is_trivially_copyable_v<Mesh> &&
              std::is_trivially_copyable_v<Object> && std::is_trivially_copyable_v<Aabb> &&
              std::is_trivially_copyable_v<LodStep> && std::is_trivially_copyable_v<HierarchyNode>);

struct Range {
    uint64_t offset;
    uint64_t count;
};

struct SceneHeader {
    uint64_t magic;
    uint32_t version;
    uint32_t header_bytes;
    uint64_t total_bytes;
    Aabb bounds;
    Range name, vertices, indices, meshes, objects, collapse_to, lod_steps;
    Range hierarchy_nodes, hierarchy_slots, copy_offsets;
    uint64_t block_objects;
    uint64_t block_proxies;
};
static_assert(std::is_standard_layout_v<SceneHeader> && std::is_trivially_copyable_v<SceneHeader>);


struct Layout {
    Range name, vertices, indices, meshes, objects, collapse_to, lod_steps;
    Range hierarchy_nodes, hierarchy_slots, copy_offsets;
    size_t total = 0;
};

Layout layoutFor(const SceneView& scene, const std::string& name, const SceneView& extra)
{
    Layout l;
    size_t at = alignUp(sizeof(SceneHeader), kAlign);
    auto place = [&](size_t count, size_t element) {
        Range r{at, count};
        at = alignUp(at + count * element, kAlign);
        return r;
    };
    l.name = place(name.size(), 1);
    l.vertices = place(scene.vertices.size() + extra.vertices.size(), sizeof(Vertex));
    l.indices = place(scene.indices.size() + extra.indices.size(), sizeof(uint32_t));
    l.meshes = place(scene.meshes.size() + extra.meshes.size(), sizeof(Mesh));
    l.objects = place(scene.staticObjects().size(), sizeof(Object));
    l.collapse_to = place(scene.collapse_to.size() + extra.collapse_to.size(), sizeof(uint32_t));
    l.lod_steps = place(scene.lod_steps.size() + extra.lod_steps.size(), sizeof(LodStep));
    l.hierarchy_nodes = place(scene.hierarchy.nodes.size(), sizeof(HierarchyNode));
    l.hierarchy_slots = place(scene.hierarchy.slots.size(), sizeof(uint32_t));
    l.copy_offsets = place(scene.hierarchy.copy_offsets.size(), sizeof(glm::vec3));
    l.total = at;
    return l;
}

template <typename T>
std::span<const T> spanOf(const std::byte* base, size_t bytes, const Range& r, const char* what)
{
    if (r.offset % alignof(T) != 0 || r.offset > bytes || r.count > (bytes - r.offset) / sizeof(T))
        throw std::runtime_error(fmt::format("scene segment: the {} array does not fit in the {}-byte block", what, bytes));
    return {reinterpret_cast<const T*>(base + r.offset), size_t(r.count)};
}

}  // namespace

size_t sceneSegmentBytes(const SceneView& scene, const std::string& name, const SceneView& extra_meshes)
{
    return layoutFor(scene, name, extra_meshes).total;
}

void writeSceneSegment(void* memory, size_t bytes, const SceneView& scene, const std::string& name, const CopiedPiece& copied,
                       const SceneView& extra_meshes)
{
    const SceneView& extra = extra_meshes;
    if (!extra.meshes.empty() && scene.collapse_to.empty() != extra.collapse_to.empty())
        throw std::logic_error("writeSceneSegment: the scene and its extra meshes must both have LOD arrays or neither");
    Layout l = layoutFor(scene, name, extra);
    if (bytes < l.total) throw std::logic_error("writeSceneSegment: block too small");
    auto* base = static_cast<std::byte*>(memory);
    SceneHeader header{kMagic, kVersion, uint32_t(sizeof(SceneHeader)), l.total, scene.bounds,
                       l.name, l.vertices, l.indices, l.meshes, l.objects, l.collapse_to, l.lod_steps,
                       l.hierarchy_nodes, l.hierarchy_slots, l.copy_offsets, scene.hierarchy.block_objects,
                       scene.hierarchy.block_proxies};
    std::memcpy(base, &header, sizeof header);
    // memcpy from an empty vector's null data() is undefined even for 0 bytes.
    auto copy = [&](const Range& r, const void* data, size_t size, size_t at = 0) {
        constexpr size_t kPiece = size_t{64} << 20;
        const auto* from = static_cast<const std::byte*>(data);
        for (size_t done = 0; done < size; done += kPiece) {
            size_t n = std::min(kPiece, size - done);
            std::memcpy(base + r.offset + at + done, from + done, n);
            if (copied) copied(std::span<const std::byte>(from + done, n));
        }
    };
    copy(l.name, name.data(), name.size());
    copy(l.vertices, scene.vertices.data(), scene.vertices.size_bytes());
    copy(l.indices, scene.indices.data(), scene.indices.size_bytes());
    copy(l.meshes, scene.meshes.data(), scene.meshes.size_bytes());
    copy(l.objects, scene.objects.data(), scene.staticObjects().size_bytes());
    copy(l.collapse_to, scene.collapse_to.data(), scene.collapse_to.size_bytes());
    copy(l.lod_steps, scene.lod_steps.data(), scene.lod_steps.size_bytes());
    // The extra meshes after the scene's, their offsets moved past its arrays.
    copy(l.vertices, extra.vertices.data(), extra.vertices.size_bytes(), scene.vertices.size_bytes());
    copy(l.indices, extra.indices.data(), extra.indices.size_bytes(), scene.indices.size_bytes());
    copy(l.collapse_to, extra.collapse_to.data(), extra.collapse_to.size_bytes(), scene.collapse_to.size_bytes());
    copy(l.lod_steps, extra.lod_steps.data(), extra.lod_steps.size_bytes(), scene.lod_steps.size_bytes());
    auto* meshes = reinterpret_cast<Mesh*>(base + l.meshes.offset) + scene.meshes.size();
    for (size_t m = 0; m < extra.meshes.size(); ++m) {
        meshes[m] = extra.meshes[m];
        meshes[m].first_vertex += scene.vertices.size();
        meshes[m].first_index += scene.indices.size();
    }
    copy(l.hierarchy_nodes, scene.hierarchy.nodes.data(), scene.hierarchy.nodes.size_bytes());
    copy(l.hierarchy_slots, scene.hierarchy.slots.data(), scene.hierarchy.slots.size_bytes());
    copy(l.copy_offsets, scene.hierarchy.copy_offsets.data(), scene.hierarchy.copy_offsets.size_bytes());
}

MappedScene viewSceneSegment(const void* memory, size_t bytes)
{
    if (bytes < sizeof(SceneHeader)) throw std::runtime_error("scene segment: block smaller than its header");
    const auto* base = static_cast<const std::byte*>(memory);
    SceneHeader header;
    std::memcpy(&header, base, sizeof header);
    if (header.magic != kMagic || header.version != kVersion || header.header_bytes != sizeof(SceneHeader))
        throw std::runtime_error("scene segment: not a Tessera scene block of this version");
    if (header.total_bytes > bytes)
        throw std::runtime_error(fmt::format("scene segment: header says {} bytes, block has {}", header.total_bytes, bytes));
    MappedScene out;
    auto name = spanOf<char>(base, bytes, header.name, "name");
    out.name.assign(name.begin(), name.end());
    out.view.vertices = spanOf<Vertex>(base, bytes, header.vertices, "vertex");
    out.view.indices = spanOf<uint32_t>(base, bytes, header.indices, "index");
    out.view.meshes = spanOf<Mesh>(base, bytes, header.meshes, "mesh");
    out.view.objects = spanOf<Object>(base, bytes, header.objects, "object");
    out.view.bounds = header.bounds;
    out.view.collapse_to = spanOf<uint32_t>(base, bytes, header.collapse_to, "collapse");
    out.view.lod_steps = spanOf<LodStep>(base, bytes, header.lod_steps, "LOD step");
    out.view.hierarchy.nodes = spanOf<HierarchyNode>(base, bytes, header.hierarchy_nodes, "hierarchy node");
    out.view.hierarchy.slots = spanOf<uint32_t>(base, bytes, header.hierarchy_slots, "hierarchy slot");
    out.view.hierarchy.copy_offsets = spanOf<glm::vec3>(base, bytes, header.copy_offsets, "copy offset");
    if (header.block_objects > UINT32_MAX || header.block_proxies > UINT32_MAX)
        throw std::runtime_error("scene segment: the hierarchy's block is too large");
    out.view.hierarchy.block_objects = uint32_t(header.block_objects);
    out.view.hierarchy.block_proxies = uint32_t(header.block_proxies);
    return out;
}

MappedScene readSceneSegment(const void* memory, size_t bytes)
{
    MappedScene out = viewSceneSegment(memory, bytes);
    bool has_lod = !out.view.collapse_to.empty();
    if ((has_lod && out.view.collapse_to.size() != out.view.vertices.size()) ||
        out.view.lod_steps.size() != out.view.collapse_to.size())
        throw std::runtime_error("scene segment: the LOD arrays do not run parallel to the vertices");
    // Meshes and objects index each other; a reader must not trust them unchecked.
    for (const Mesh& m : out.view.meshes)
        if (!rangeInside(m.first_vertex, m.vertex_count, out.view.vertices.size()) ||
            !rangeInside(m.first_index, m.index_count, out.view.indices.size()))
            throw std::runtime_error("scene segment: a mesh range lies outside the geometry arrays");
        else if (has_lod && (m.min_vertex_count == 0 || m.min_vertex_count > m.vertex_count))
            throw std::runtime_error("scene segment: a mesh's coarsest LOD does not fit its vertex count");
    for (const Object& o : out.view.objects)
        if (o.mesh >= out.view.meshes.size()) throw std::runtime_error("scene segment: an object names a mesh that does not exist");
    // Every index below its mesh's vertex count and collapse_to[v] < v: a damaged block must not
    // send the reformation shader's collapse walk out of its mesh or round in circles.
    try {
        validateScene(out.view, "scene segment");
        validateLod(out.view, "scene segment");
        validateHierarchy(out.view.hierarchy, out.view.objects, "scene segment");
    } catch (const InputError& e) {
        throw std::runtime_error(e.what());
    }
    return out;
}

uint64_t sceneSegmentHash(const void* memory, size_t bytes) { return XXH3_64bits(memory, bytes); }

}  // namespace tessera
