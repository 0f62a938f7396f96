#pragma once
// The scene model shared by coordinator and workers.
//
// A scene is a set of *objects*: the unit that load balancing, LOD selection and streaming
// work on (one per glTF node x primitive, one per procedural part). Each object references a
// *mesh* by index and places it with an affine transform; a mesh used by several objects is
// stored once (CAD assemblies repeat parts). All geometry lives in flat arrays addressed by
// offsets, never pointers, so that the same layout can later be placed in shared memory and
// mapped from a cache file.
//
// Indices are mesh-local: index i of mesh m refers to vertices[m.first_vertex + i].
//
// Level of detail (filled by preprocessing, shared/lod/): a prepared mesh stores its vertices
// in collapse order and its triangles in the order they vanish (last to vanish first), so that
// the LOD with vNum vertices is the first tNum triangles, each index i remapped by
// `while (i >= vNum) i = collapse_to[i]` (lod/lod_prefix.h). The two LOD arrays run parallel
// to the vertex array: for vertex v of a mesh, collapse_to[v] < v is the vertex v collapses
// into (v itself for the coarsest LOD's vertices), and lod_steps[v] describes vNum = v + 1:
// its triangle count and its geometric error.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "scene/aabb.h"
#include "scene/object_hierarchy.h"

namespace tessera {

struct Vertex {
    glm::vec3 position;
    glm::vec3 normal;  // unit length, mesh space
};
static_assert(sizeof(Vertex) == 24);

struct LodStep {
    uint32_t triangles;   // tNum: how many of the mesh's triangles the LOD draws
    uint32_t referenced;  // 1 + the largest index those triangles store before remapping: the
                          // collapse_to entries [vNum, referenced) are what remapping reads
    float error = 0.0f;   // how far the LOD may lie from full detail, mesh units (lod/lod_error.h)
    // The largest move of a vertex onto the opposite normal so far (a thin part folded flat,
    // lod/simplify_mesh.h), mesh units: the width of what the LOD no longer shows. 0: none.
    float fold = 0.0f;
};
static_assert(sizeof(LodStep) == 16);

// Whether [first, first + count) lies inside an array of `size` elements, without overflow.
constexpr bool rangeInside(uint64_t first, uint64_t count, uint64_t size)
{
    return first <= size && count <= size - first;
}

struct Mesh {
    uint64_t first_vertex = 0;  // into Scene::vertices (and the LOD arrays)
    uint64_t first_index = 0;   // into Scene::indices; a multiple of 3
    uint32_t vertex_count = 0;
    uint32_t index_count = 0;   // 3 per triangle
    Aabb bounds;                // mesh space
    uint32_t min_vertex_count = 0;  // vNum of the coarsest LOD; 0 while the mesh has no LOD
    uint32_t reserved = 0;

    uint32_t triangleCount() const { return index_count / 3; }
    bool hasLod() const { return min_vertex_count != 0; }
};
static_assert(sizeof(Mesh) == 56);

// Packs an sRGB-ish base colour as RGBA8 (R in the low byte).
constexpr uint32_t packColor(float r, float g, float b, float a = 1.0f)
{
    auto q = [](float v) -> uint32_t {
        v = v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v);
        return static_cast<uint32_t>(v * 255.0f + 0.5f);
    };
    return q(r) | (q(g) << 8) | (q(b) << 16) | (q(a) << 24);
}

struct Object {
    glm::mat4 transform{1.0f};  // mesh space -> world space, affine
    Aabb world_bounds;          // the mesh bounds transformed
    uint32_t mesh = 0;          // into Scene::meshes
    uint32_t color = packColor(0.8f, 0.8f, 0.8f);
};

// Read-only view of a scene's arrays; what the renderer and (later) the shared-memory
// geometry hand around.
struct SceneView {
    std::span<const Vertex> vertices;
    std::span<const uint32_t> indices;
    std::span<const Mesh> meshes;
    std::span<const Object> objects;
    Aabb bounds;
    std::span<const uint32_t> collapse_to;  // empty, or parallel to vertices
    std::span<const LodStep> lod_steps;     // empty, or parallel to vertices
    HierarchyView hierarchy;                // empty, or over all static objects (scene/object_hierarchy.h)
    // Crowd instances (crowd/crowd_placement.h), the last `crowd_objects` of `objects`, after the
    // placed objects and the far-field proxies: placed anew every frame, in no hierarchy.
    size_t crowd_objects = 0;

    bool hasLod() const { return !collapse_to.empty(); }
    // The objects that do not move: placed objects and far-field proxies.
    std::span<const Object> staticObjects() const { return objects.first(objects.size() - crowd_objects); }
    std::span<const Object> crowdObjects() const { return objects.last(crowd_objects); }
    // The objects the scene is made of, without the far-field proxies that stand in for them
    // and without a crowd.
    std::span<const Object> placedObjects() const { return placedPart(staticObjects(), hierarchy); }
    static std::span<const Object> placedPart(std::span<const Object> all, const HierarchyView& h)
    {
        return h.empty() ? all : all.first(std::min<size_t>(all.size(), h.placedObjects()));
    }
};

class Scene {
public:
    std::string name;  // the spec or file it came from
    std::vector<Vertex> vertices;
    std::vector<uint32_t> indices;
    std::vector<Mesh> meshes;
    std::vector<Object> objects;
    std::vector<uint32_t> collapse_to;  // LOD arrays: empty until preprocessing fills them
    std::vector<LodStep> lod_steps;
    ObjectHierarchy hierarchy;          // empty until buildHierarchy()

    // Appends a mesh; indices are mesh-local and must be < vertices.size(). Returns its index.
    uint32_t addMesh(std::span<const Vertex> mesh_vertices, std::span<const uint32_t> mesh_indices);
    // Appends an object placing `mesh` with `transform`. Returns its index.
    uint32_t addObject(uint32_t mesh, const glm::mat4& transform, uint32_t color);

    Aabb bounds() const;  // union of all objects' world bounds
    // (Re)builds the object hierarchy over the placed objects, as one block, dropping the
    // far-field proxies (whose meshes stay, unused).
    void buildHierarchy();
    std::span<const Object> placedObjects() const { return SceneView::placedPart(objects, hierarchy.view()); }
    SceneView view() const;
};

struct SceneStats {
    uint64_t objects = 0;          // instances drawn (placed objects, not counting far-field proxies)
    uint64_t proxies = 0;          // far-field proxies (lod/far_field.h), and their triangles at full detail
    uint64_t proxy_triangles = 0;
    uint64_t meshes = 0;           // unique meshes stored
    uint64_t triangles = 0;        // drawn: sum over objects of their mesh's triangles
    uint64_t vertices = 0;         // drawn: sum over objects of their mesh's vertices
    uint64_t stored_triangles = 0; // in the mesh arrays, each mesh once
    uint64_t stored_vertices = 0;
    uint64_t memory_bytes = 0;     // what the arrays occupy, meshes counted once
    uint64_t flat_memory_bytes = 0;// what they would occupy with every instance copied
    Aabb bounds;
};

SceneStats computeStats(const SceneView& scene);

// Checks the invariants every loader promises (indices in range, finite positions and
// transforms, at least one triangle); throws InputError naming `source` otherwise.
void validateScene(const SceneView& scene, const std::string& source);
inline void validateScene(const Scene& scene, const std::string& source) { validateScene(scene.view(), source); }

// A copy of `scene` in which every placed object has a mesh of its own (the geometry of shared
// meshes duplicated), as most CAD exports store it. Far-field proxies are left out.
Scene flattenInstances(const SceneView& scene);

// Recomputes area-weighted smooth vertex normals of one mesh in place.
void computeNormals(std::span<Vertex> vertices, std::span<const uint32_t> indices);

}  // namespace tessera
