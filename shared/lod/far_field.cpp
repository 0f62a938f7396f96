#include "lod/far_field.h"

#include <algorithm>
#include <chrono>

#include <spdlog/spdlog.h>

#include "lod/proxy_mesh.h"
#include "util/process_memory.h"
#include "util/thread_pool.h"
#include "util/time.h"

namespace tessera {

namespace {

// How many objects lie below each node, and each node's depth (children follow their parent).
struct TreeShape {
    std::vector<uint32_t> objects, depth;
};

TreeShape shapeOf(const ObjectHierarchy& h)
{
    TreeShape t{std::vector<uint32_t>(h.nodes.size(), 0), std::vector<uint32_t>(h.nodes.size(), 0)};
    for (size_t n = 0; n < h.nodes.size(); ++n)
        if (!h.nodes[n].leaf()) t.depth[h.nodes[n].first] = t.depth[h.nodes[n].first + 1] = t.depth[n] + 1;
    for (size_t n = h.nodes.size(); n-- > 0;) {
        const HierarchyNode& node = h.nodes[n];
        t.objects[n] = node.leaf() ? node.count : t.objects[node.first] + t.objects[node.first + 1];
    }
    return t;
}

}  // namespace

void addFarField(Scene& scene, uint32_t threads)
{
    ObjectHierarchy& h = scene.hierarchy;
    if (scene.collapse_to.empty() || h.nodes.empty() || h.copy_offsets.size() != 1 || h.block_proxies != 0 ||
        h.block_objects != scene.objects.size())
        return;
    auto start = SteadyClock::now();
    const TreeShape shape = shapeOf(h);
    // The proxied nodes, deepest first: each is built after every proxy below it.
    std::vector<uint32_t> proxied;
    for (uint32_t n = 0; n < h.nodes.size(); ++n)
        if (!h.nodes[n].leaf() && shape.objects[n] >= kProxyMinObjects) proxied.push_back(n);
    std::stable_sort(proxied.begin(), proxied.end(), [&](uint32_t a, uint32_t b) { return shape.depth[a] > shape.depth[b]; });
    std::vector<ProxyMesh> proxies(h.nodes.size());  // by node; empty where none
    const SceneView view = scene.view();
    auto proxy_of = [&](uint32_t n) -> const ProxyMesh* { return proxies[n].lod_steps.empty() ? nullptr : &proxies[n]; };
    ThreadPool pool(threads);
    auto last_log = start;
    for (size_t level = 0; level < proxied.size();) {
        size_t end = level;
        while (end < proxied.size() && shape.depth[proxied[end]] == shape.depth[proxied[level]]) ++end;
        pool.parallelFor(end - level, 1, [&](size_t begin, size_t stop, uint32_t) {
            for (size_t i = level + begin; i < level + stop; ++i) {
                uint32_t n = proxied[i];
                proxies[n] = buildProxy(view, n, h.nodes[n].bounds.diagonal() / kProxyResolution, proxy_of);
                if (proxies[n].lod_steps.empty() || proxies[n].lod_steps.back().triangles == 0) proxies[n] = ProxyMesh{};
            }
        });
        level = end;
        if (secondsSince(last_log) > 2.0) {
            spdlog::info("far field: {} of {} nodes", level, proxied.size());
            last_log = SteadyClock::now();
        }
    }
    // Room for all of them at once: grown proxy by proxy, arrays of GiBs would be copied to
    // twice their size, the peak of a large scene's preprocessing.
    size_t added_meshes = 0, added_vertices = 0, added_indices = 0;
    for (const ProxyMesh& p : proxies) {
        added_meshes += !p.lod_steps.empty();
        added_vertices += p.vertices.size();
        added_indices += p.indices.size();
    }
    scene.vertices.reserve(scene.vertices.size() + added_vertices);
    scene.collapse_to.reserve(scene.collapse_to.size() + added_vertices);
    scene.lod_steps.reserve(scene.lod_steps.size() + added_vertices);
    scene.indices.reserve(scene.indices.size() + added_indices);
    scene.meshes.reserve(scene.meshes.size() + added_meshes);
    scene.objects.reserve(scene.objects.size() + added_meshes);
    // Meshes and objects in node order, so that node.proxy counts up.
    uint64_t triangles = 0, vertices = 0;
    for (uint32_t n = 0; n < h.nodes.size(); ++n) {
        ProxyMesh& p = proxies[n];
        if (p.lod_steps.empty()) continue;
        uint32_t mesh = scene.addMesh(p.vertices, p.indices);
        Mesh& m = scene.meshes[mesh];
        m.min_vertex_count = p.min_vertex_count;
        m.bounds = h.nodes[n].bounds;  // contains the parts' LODs; the walk sizes the proxy by its node
        scene.collapse_to.insert(scene.collapse_to.end(), p.collapse_to.begin(), p.collapse_to.end());
        scene.lod_steps.insert(scene.lod_steps.end(), p.lod_steps.begin(), p.lod_steps.end());
        scene.addObject(mesh, glm::mat4(1.0f), p.color);
        scene.objects.back().world_bounds = h.nodes[n].bounds;
        h.nodes[n].proxy = ++h.block_proxies;
        triangles += p.indices.size() / 3;
        vertices += p.vertices.size();
        p = ProxyMesh{};
    }
    spdlog::info("far field: {} proxies for {} nodes, {} triangles, {} vertices, in {:.1f} s; {}", h.block_proxies,
                 proxied.size(), triangles, vertices, secondsSince(start), describeMemory(processMemory()));
}

}  // namespace tessera
