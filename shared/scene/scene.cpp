#include "scene/scene.h"

#include <cmath>

#include "util/error.h"

namespace tessera {

uint32_t Scene::addMesh(std::span<const Vertex> mesh_vertices, std::span<const uint32_t> mesh_indices)
{
    Mesh mesh;
    mesh.first_vertex = vertices.size();
    mesh.first_index = indices.size();
    mesh.vertex_count = static_cast<uint32_t>(mesh_vertices.size());
    mesh.index_count = static_cast<uint32_t>(mesh_indices.size());
    for (const Vertex& v : mesh_vertices) mesh.bounds.extend(v.position);
    vertices.insert(vertices.end(), mesh_vertices.begin(), mesh_vertices.end());
    indices.insert(indices.end(), mesh_indices.begin(), mesh_indices.end());
    meshes.push_back(mesh);
    return static_cast<uint32_t>(meshes.size() - 1);
}

uint32_t Scene::addObject(uint32_t mesh, const glm::mat4& transform, uint32_t color)
{
    Object object;
    object.mesh = mesh;
    object.transform = transform;
    object.color = color;
    object.world_bounds = transformAabb(transform, meshes[mesh].bounds);
    objects.push_back(object);
    return static_cast<uint32_t>(objects.size() - 1);
}

Aabb Scene::bounds() const
{
    Aabb box;
    for (const Object& o : objects) box.extend(o.world_bounds);
    return box;
}

SceneView Scene::view() const
{
    return SceneView{vertices, indices, meshes, objects, bounds(), collapse_to, lod_steps, hierarchy.view()};
}

void Scene::buildHierarchy()
{
    objects.resize(placedObjects().size());
    hierarchy = buildObjectHierarchy(objects);
}

Scene flattenInstances(const SceneView& scene)
{
    Scene flat;
    SceneStats stats = computeStats(scene);
    flat.vertices.reserve(stats.vertices);
    flat.indices.reserve(stats.triangles * 3);
    for (const Object& o : scene.placedObjects()) {
        const Mesh& m = scene.meshes[o.mesh];
        uint32_t mesh = flat.addMesh(scene.vertices.subspan(m.first_vertex, m.vertex_count),
                                     scene.indices.subspan(m.first_index, m.index_count));
        if (scene.hasLod()) {
            auto collapse = scene.collapse_to.subspan(m.first_vertex, m.vertex_count);
            auto steps = scene.lod_steps.subspan(m.first_vertex, m.vertex_count);
            flat.collapse_to.insert(flat.collapse_to.end(), collapse.begin(), collapse.end());
            flat.lod_steps.insert(flat.lod_steps.end(), steps.begin(), steps.end());
            flat.meshes[mesh].min_vertex_count = m.min_vertex_count;
        }
        flat.addObject(mesh, o.transform, o.color);
    }
    return flat;
}

SceneStats computeStats(const SceneView& scene)
{
    SceneStats stats;
    const auto placed = scene.placedObjects();
    stats.objects = placed.size();
    stats.meshes = scene.meshes.size();
    stats.stored_vertices = scene.vertices.size();
    stats.stored_triangles = scene.indices.size() / 3;
    for (const Object& o : placed) {
        const Mesh& m = scene.meshes[o.mesh];
        stats.triangles += m.triangleCount();
        stats.vertices += m.vertex_count;
    }
    for (const Object& o : scene.objects.subspan(placed.size())) {
        ++stats.proxies;
        stats.proxy_triangles += scene.meshes[o.mesh].triangleCount();
    }
    uint64_t object_bytes = scene.objects.size() * sizeof(Object);
    uint64_t mesh_bytes = scene.meshes.size() * sizeof(Mesh);
    stats.memory_bytes = scene.vertices.size_bytes() + scene.indices.size_bytes() + mesh_bytes + object_bytes;
    // Flattened: every object carries its own copy of its mesh's vertices and indices.
    stats.flat_memory_bytes = stats.vertices * sizeof(Vertex) + stats.triangles * 3 * sizeof(uint32_t) +
                              stats.objects * (sizeof(Mesh) + sizeof(Object));
    stats.bounds = scene.bounds;
    return stats;
}

static bool finite(const glm::vec3& v)
{
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

void validateScene(const SceneView& scene, const std::string& source)
{
    if (scene.objects.empty()) failInput("{}: scene has no triangles to draw", source);
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        if (mesh.index_count % 3 != 0) failInput("{}: mesh {} has {} indices, not a multiple of 3", source, m, mesh.index_count);
        if (!rangeInside(mesh.first_vertex, mesh.vertex_count, scene.vertices.size()) ||
            !rangeInside(mesh.first_index, mesh.index_count, scene.indices.size()))
            failInput("{}: mesh {} lies outside the geometry arrays", source, m);
        for (uint64_t i = 0; i < mesh.index_count; ++i) {
            uint32_t index = scene.indices[mesh.first_index + i];
            if (index >= mesh.vertex_count)
                failInput("{}: mesh {} index {} is {} but the mesh has {} vertices", source, m, i, index, mesh.vertex_count);
        }
        for (uint64_t v = 0; v < mesh.vertex_count; ++v) {
            if (!finite(scene.vertices[mesh.first_vertex + v].position))
                failInput("{}: mesh {} vertex {} has a NaN or infinite position", source, m, v);
        }
    }
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const Object& object = scene.objects[o];
        if (object.mesh >= scene.meshes.size()) failInput("{}: object {} references missing mesh {}", source, o, object.mesh);
        for (int c = 0; c < 4; ++c) {
            if (!finite(glm::vec3(object.transform[c])) || !std::isfinite(object.transform[c].w))
                failInput("{}: object {} has a NaN or infinite transform", source, o);
        }
    }
}

void computeNormals(std::span<Vertex> vertices, std::span<const uint32_t> indices)
{
    for (Vertex& v : vertices) v.normal = glm::vec3(0.0f);
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        Vertex& a = vertices[indices[t]];
        Vertex& b = vertices[indices[t + 1]];
        Vertex& c = vertices[indices[t + 2]];
        // The cross product's length is twice the area: an area-weighted sum.
        glm::vec3 n = glm::cross(b.position - a.position, c.position - a.position);
        a.normal += n;
        b.normal += n;
        c.normal += n;
    }
    for (Vertex& v : vertices) {
        float len = glm::length(v.normal);
        v.normal = len > 0.0f && std::isfinite(len) ? v.normal / len : glm::vec3(0.0f, 1.0f, 0.0f);
    }
}

}  // namespace tessera
