#include "lod/proxy_mesh.h"

#include <algorithm>
#include <limits>

#include <glm/gtc/matrix_inverse.hpp>

#include "lod/cluster_mesh.h"
#include "lod/lod_prefix.h"
#include "lod/lod_selection.h"

namespace tessera {

namespace {

// Appends triangles (`lod`: indices into `source`, each through `place`) to `out`, each vertex
// once, all of them coloured `color`.
template <typename Place>
void appendPart(std::span<const Vertex> source, std::span<const uint32_t> lod, uint32_t color, Place&& place,
                std::vector<uint32_t>& remap, ProxyMesh& out)
{
    remap.assign(source.size(), UINT32_MAX);
    for (uint32_t i : lod) {
        if (remap[i] == UINT32_MAX) {
            remap[i] = uint32_t(out.vertices.size());
            out.vertices.push_back(place(source[i]));
        }
        out.indices.push_back(remap[i]);
    }
    out.triangle_colors.resize(out.indices.size() / 3, color);
}

void mergeObject(const SceneView& scene, uint32_t o, float detail, std::vector<uint32_t>& remap, ProxyMesh& out)
{
    const Object& object = scene.objects[o];
    const Mesh& mesh = scene.meshes[object.mesh];
    const double scale = largestScale(object);
    std::vector<uint32_t> lod;
    if (mesh.hasLod() && scene.hasLod()) {
        // Unfolded: a grating whose bars folded flat would show nothing to topDownColor.
        uint32_t vnum = detail > 0.0f ? vertexCountWithin(scene.lod_steps.data() + mesh.first_vertex, mesh.min_vertex_count,
                                                          mesh.vertex_count, double(detail) / scale, 0.0)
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
    appendPart(proxy.vertices, lod, proxy.color, [](const Vertex& v) { return v; }, remap, out);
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
    // A proxy is kept until every proxy is built: without this, each kept the room of all it merged.
    p.indices.shrink_to_fit();
    p.vertices.shrink_to_fit();
    p.collapse_to.shrink_to_fit();
    p.lod_steps.shrink_to_fit();
}

// Each vertex's normal: the mean of the faces of everything that collapses into it, each face
// turned to face up (or along the sum so far, when it stands upright). A vertex of a coarse LOD
// stands for its whole cluster, whose faces (the top and bottom of a thin pad, fused into one)
// would cancel with their own orientation; shading is two-sided, so only the line matters.
void clusterNormals(ProxyMesh& p)
{
    std::vector<glm::dvec3> sum(p.vertices.size(), glm::dvec3(0.0));
    for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
        const uint32_t corner[3] = {p.indices[t], p.indices[t + 1], p.indices[t + 2]};
        const glm::dvec3 a(p.vertices[corner[0]].position), b(p.vertices[corner[1]].position), c(p.vertices[corner[2]].position);
        glm::dvec3 n = glm::cross(b - a, c - a);  // twice the area long
        for (uint32_t v : corner) {
            const glm::dvec3& so_far = sum[v];
            double along = std::abs(n.y) > 1e-3 * glm::length(n) ? n.y : glm::dot(n, so_far);
            sum[v] += along < 0.0 ? -n : n;
        }
    }
    for (size_t v = p.vertices.size(); v-- > 1;)
        if (p.collapse_to[v] != v) {
            glm::dvec3& into = sum[p.collapse_to[v]];
            into += glm::dot(into, sum[v]) < 0.0 ? -sum[v] : sum[v];
        }
    for (size_t v = 0; v < p.vertices.size(); ++v) {
        double length = glm::length(sum[v]);
        p.vertices[v].normal = length > 0.0 ? glm::vec3(sum[v] / length) : glm::vec3(0.0f, 1.0f, 0.0f);
    }
}

}  // namespace

uint32_t topDownColor(std::span<const Vertex> vertices, std::span<const uint32_t> indices, std::span<const uint32_t> triangle_colors)
{
    constexpr int kCells = 48;
    Aabb box;
    for (const Vertex& v : vertices) box.extend(v.position);
    const glm::vec2 origin(box.min.x, box.min.z);
    const float cell = std::max({box.size().x, box.size().z, 1e-20f}) / float(kCells);
    std::vector<float> height(kCells * kCells, -std::numeric_limits<float>::infinity());
    std::vector<uint32_t> seen(kCells * kCells, 0);
    for (size_t t = 0; t + 2 < indices.size(); t += 3) {
        const glm::vec3 a = vertices[indices[t]].position, b = vertices[indices[t + 1]].position, c = vertices[indices[t + 2]].position;
        const glm::vec2 pa(a.x, a.z), pb(b.x, b.z), pc(c.x, c.z);
        const float area = (pb.x - pa.x) * (pc.y - pa.y) - (pc.x - pa.x) * (pb.y - pa.y);
        if (std::abs(area) <= 1e-30f) continue;  // seen edge-on from above
        const glm::vec2 lo = (glm::min(pa, glm::min(pb, pc)) - origin) / cell, hi = (glm::max(pa, glm::max(pb, pc)) - origin) / cell;
        for (int y = std::max(0, int(lo.y)); y <= std::min(kCells - 1, int(hi.y)); ++y)
            for (int x = std::max(0, int(lo.x)); x <= std::min(kCells - 1, int(hi.x)); ++x) {
                const glm::vec2 p = origin + (glm::vec2(float(x), float(y)) + 0.5f) * cell;
                const float u = ((pb.x - p.x) * (pc.y - p.y) - (pc.x - p.x) * (pb.y - p.y)) / area;
                const float v = ((pc.x - p.x) * (pa.y - p.y) - (pa.x - p.x) * (pc.y - p.y)) / area;
                const float w = 1.0f - u - v;
                if (u < 0.0f || v < 0.0f || w < 0.0f) continue;
                const float at = u * a.y + v * b.y + w * c.y;
                if (at > height[y * kCells + x]) {
                    height[y * kCells + x] = at;
                    seen[y * kCells + x] = triangle_colors[t / 3] | 0xff000000u;  // alpha marks the cell seen
                }
            }
    }
    glm::dvec3 sum(0.0);
    uint64_t cells = 0;
    for (uint32_t color : seen) {
        if (color == 0) continue;
        sum += glm::dvec3(double(color & 0xff), double((color >> 8) & 0xff), double((color >> 16) & 0xff));
        ++cells;
    }
    if (cells == 0) return triangle_colors.empty() ? packColor(0.8f, 0.8f, 0.8f) : triangle_colors[0];
    const glm::dvec3 mean = sum / double(cells) / 255.0;
    return packColor(float(mean.r), float(mean.g), float(mean.b));
}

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
    p.color = topDownColor(p.vertices, p.indices, p.triangle_colors);
    p.triangle_colors = {};
    p.collapse_to.resize(n);
    p.lod_steps.resize(n);
    p.min_vertex_count = clusterMesh(p.vertices, p.indices, p.collapse_to, p.lod_steps, detail);
    // The finest LOD kept is the end of the first level that merges anything.
    if (n > p.min_vertex_count)
        keepUpTo(p, vertexCountWithin(p.lod_steps.data(), p.min_vertex_count, n, double(p.lod_steps[n - 2].error)));
    for (LodStep& step : p.lod_steps) step.error += p.parts_error;
    clusterNormals(p);
    return p;
}

}  // namespace tessera
