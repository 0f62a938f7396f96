#include "lod/proxy_mesh.h"

#include <algorithm>

#include <glm/gtc/matrix_inverse.hpp>

#include "lod/cluster_mesh.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"

namespace tessera {

namespace {

// Appends triangles (`lod`: indices into `source`, each through `place`) to `out`, each vertex
// once, and their area-weighted colour.
template <typename Place>
void appendPart(std::span<const Vertex> source, std::span<const uint32_t> lod, uint32_t color, Place&& place,
                std::vector<uint32_t>& remap, ProxyMesh& out)
{
    remap.assign(source.size(), UINT32_MAX);
    const size_t first = out.indices.size();
    for (uint32_t i : lod) {
        if (remap[i] == UINT32_MAX) {
            remap[i] = uint32_t(out.vertices.size());
            out.vertices.push_back(place(source[i]));
        }
        out.indices.push_back(remap[i]);
    }
    double area = 0.0;
    for (size_t t = first; t + 2 < out.indices.size(); t += 3) {
        const glm::dvec3 a(out.vertices[out.indices[t]].position), b(out.vertices[out.indices[t + 1]].position),
            c(out.vertices[out.indices[t + 2]].position);
        area += 0.5 * glm::length(glm::cross(b - a, c - a));
    }
    out.area += area;
    out.area_color += area * glm::dvec3(double(color & 0xff), double((color >> 8) & 0xff), double((color >> 16) & 0xff));
}

void mergeObject(const SceneView& scene, uint32_t o, float detail, std::vector<uint32_t>& remap, ProxyMesh& out)
{
    const Object& object = scene.objects[o];
    const Mesh& mesh = scene.meshes[object.mesh];
    const double scale = largestScale(object);
    std::vector<uint32_t> lod;
    if (mesh.hasLod() && scene.hasLod()) {
        uint32_t vnum = detail > 0.0f ? vertexCountWithin(scene.lod_steps.data() + mesh.first_vertex, mesh.min_vertex_count,
                                                          mesh.vertex_count, double(detail) / scale)
                                      : mesh.vertex_count;
        lod = lodIndices(scene, mesh, vnum);
        out.parts_error = std::max(out.parts_error, float(double(lodStepOf(scene, mesh, vnum).error) * scale));
    } else {
        lod.assign(scene.indices.begin() + mesh.first_index, scene.indices.begin() + mesh.first_index + mesh.index_count);
    }
    const glm::mat3 normals = glm::inverseTranspose(glm::mat3(object.transform));
    appendPart(scene.vertices.subspan(mesh.first_vertex, mesh.vertex_count), lod, object.color,
               [&](const Vertex& v) {
                   glm::vec3 n = normals * v.normal;
                   float length = glm::length(n);
                   return Vertex{glm::vec3(object.transform * glm::vec4(v.position, 1.0f)), length > 0.0f ? n / length : n};
               },
               remap, out);
}

void mergeProxy(const ProxyMesh& proxy, float detail, std::vector<uint32_t>& remap, ProxyMesh& out)
{
    const uint32_t n = uint32_t(proxy.vertices.size());
    uint32_t vnum = vertexCountWithin(proxy.lod_steps.data(), proxy.min_vertex_count, n, double(detail));
    std::vector<uint32_t> lod(size_t(proxy.lod_steps[vnum - 1].triangles) * 3);
    for (size_t i = 0; i < lod.size(); ++i) lod[i] = collapsedIndex(proxy.collapse_to, proxy.indices[i], vnum);
    out.parts_error = std::max(out.parts_error, proxy.lod_steps[vnum - 1].error);
    // Its colour as a whole, spread over the area it keeps.
    ProxyMesh part;
    appendPart(proxy.vertices, lod, 0, [](const Vertex& v) { return v; }, remap, part);
    const uint32_t base = uint32_t(out.vertices.size());
    out.vertices.insert(out.vertices.end(), part.vertices.begin(), part.vertices.end());
    for (uint32_t i : part.indices) out.indices.push_back(base + i);
    out.area += part.area;
    if (proxy.area > 0.0) out.area_color += part.area * (proxy.area_color / proxy.area);
}

// Keeps only the LODs with at most `vnum` vertices: the indices stored already remapped to
// them, the steps' `referenced` recounted. Every LOD kept is the same as before.
void keepUpTo(ProxyMesh& p, uint32_t vnum)
{
    const uint32_t triangles = p.lod_steps[vnum - 1].triangles;
    p.indices.resize(size_t(triangles) * 3);
    for (uint32_t& i : p.indices) i = collapsedIndex(p.collapse_to, i, vnum);
    p.vertices.resize(vnum);
    p.collapse_to.resize(vnum);
    p.lod_steps.resize(vnum);
    uint32_t referenced = 0;
    size_t counted = 0;
    for (LodStep& step : p.lod_steps) {
        for (; counted < size_t(step.triangles) * 3; ++counted) referenced = std::max(referenced, p.indices[counted] + 1);
        step.referenced = referenced;
    }
}

}  // namespace

void mergeParts(const SceneView& scene, uint32_t node, float detail, const std::function<const ProxyMesh*(uint32_t)>& proxy_of,
                ProxyMesh& out)
{
    const HierarchyView& h = scene.hierarchy;
    std::vector<uint32_t> remap, stack{node};
    while (!stack.empty()) {
        const uint32_t at = stack.back();
        stack.pop_back();
        const HierarchyNode& n = h.nodes[at];
        const ProxyMesh* proxy = at != node && proxy_of ? proxy_of(at) : nullptr;
        if (proxy) {
            mergeProxy(*proxy, detail, remap, out);
        } else if (n.leaf()) {
            for (uint32_t s = n.first; s < n.first + n.count; ++s) mergeObject(scene, h.slots[s], detail, remap, out);
        } else {
            stack.push_back(n.first + 1);
            stack.push_back(n.first);
        }
    }
}

ProxyMesh buildProxy(const SceneView& scene, uint32_t node, float detail, const std::function<const ProxyMesh*(uint32_t)>& proxy_of)
{
    ProxyMesh p;
    mergeParts(scene, node, detail, proxy_of, p);
    const uint32_t n = uint32_t(p.vertices.size());
    if (n == 0) return p;
    p.collapse_to.resize(n);
    p.lod_steps.resize(n);
    p.min_vertex_count = clusterMesh(p.vertices, p.indices, p.collapse_to, p.lod_steps, detail);
    // The finest LOD kept is the end of the first level that merges anything.
    if (n > p.min_vertex_count)
        keepUpTo(p, vertexCountWithin(p.lod_steps.data(), p.min_vertex_count, n, double(p.lod_steps[n - 2].error)));
    for (LodStep& step : p.lod_steps) step.error += p.parts_error;
    return p;
}

}  // namespace tessera
