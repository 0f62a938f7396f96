#include "lod/proxy_mesh.h"

#include <algorithm>

#include <glm/gtc/matrix_inverse.hpp>

#include "lod/cluster_mesh.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"

namespace tessera {

namespace {

// The objects below `node`, block-relative, in the order the leaves list them.
std::vector<uint32_t> subtreeObjects(const HierarchyView& h, uint32_t node)
{
    std::vector<uint32_t> out, stack{node};
    while (!stack.empty()) {
        const HierarchyNode& n = h.nodes[stack.back()];
        stack.pop_back();
        if (n.leaf()) {
            out.insert(out.end(), h.slots.begin() + n.first, h.slots.begin() + n.first + n.count);
        } else {
            stack.push_back(n.first + 1);
            stack.push_back(n.first);
        }
    }
    return out;
}

// The vNum of `mesh`'s coarsest LOD whose error, stretched by `scale`, is within `detail`.
uint32_t vertexCountWithin(const SceneView& scene, const Mesh& mesh, double scale, float detail)
{
    if (!mesh.hasLod() || !scene.hasLod() || detail <= 0.0f) return mesh.vertex_count;
    const LodStep* steps = scene.lod_steps.data() + mesh.first_vertex;
    const LodStep* found = std::partition_point(steps + mesh.min_vertex_count - 1, steps + mesh.vertex_count,
                                                [&](const LodStep& s) { return double(s.error) * scale > double(detail); });
    return std::min(uint32_t(found - steps) + 1, mesh.vertex_count);
}

}  // namespace

void mergeSubtree(const SceneView& scene, uint32_t node, float detail, std::vector<Vertex>& vertices,
                  std::vector<uint32_t>& indices, float* parts_error)
{
    vertices.clear();
    indices.clear();
    float largest = 0.0f;
    std::vector<uint32_t> remap;
    for (uint32_t o : subtreeObjects(scene.hierarchy, node)) {
        const Object& object = scene.objects[o];
        const Mesh& mesh = scene.meshes[object.mesh];
        const double scale = largestScale(object);
        uint32_t vnum = vertexCountWithin(scene, mesh, scale, detail);
        std::vector<uint32_t> lod;
        if (mesh.hasLod() && scene.hasLod()) {
            lod = lodIndices(scene, mesh, vnum);
            largest = std::max(largest, float(double(lodStepOf(scene, mesh, vnum).error) * scale));
        } else {
            lod.assign(scene.indices.begin() + mesh.first_index, scene.indices.begin() + mesh.first_index + mesh.index_count);
        }
        const glm::mat3 normals = glm::inverseTranspose(glm::mat3(object.transform));
        remap.assign(mesh.vertex_count, UINT32_MAX);
        for (uint32_t i : lod) {
            if (remap[i] == UINT32_MAX) {
                const Vertex& v = scene.vertices[mesh.first_vertex + i];
                glm::vec3 n = normals * v.normal;
                float length = glm::length(n);
                remap[i] = uint32_t(vertices.size());
                vertices.push_back({glm::vec3(object.transform * glm::vec4(v.position, 1.0f)), length > 0.0f ? n / length : n});
            }
            indices.push_back(remap[i]);
        }
    }
    if (parts_error) *parts_error = largest;
}

ProxyMesh buildProxy(const SceneView& scene, uint32_t node, float detail)
{
    ProxyMesh p;
    p.node = node;
    mergeSubtree(scene, node, detail, p.vertices, p.indices, &p.parts_error);
    p.collapse_to.resize(p.vertices.size());
    p.lod_steps.resize(p.vertices.size());
    p.min_vertex_count = clusterMesh(p.vertices, p.indices, p.collapse_to, p.lod_steps, detail);
    for (LodStep& step : p.lod_steps) step.error += p.parts_error;
    return p;
}

}  // namespace tessera
