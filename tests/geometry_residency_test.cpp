// The resident set of a worker's device geometry over long random sequences of needs: it always
// equals the need, never outgrows the pool, uploads exactly what grew, and the pool's pages hold
// the scene's bytes where the page table says (checked on a CPU image of the pool).
#include <cstring>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "geometry_residency.h"
#include "lod/lod_prefix.h"
#include "synthetic_lod.h"
#include "test_scenes.h"

namespace tessera {
namespace {

struct CpuPool {
    std::vector<std::byte> bytes;
    void apply(const std::vector<PageWrite>& writes)
    {
        for (const PageWrite& w : writes) {
            ASSERT_LE(w.offset + w.bytes, kPageBytes);
            std::memcpy(bytes.data() + uint64_t(w.page) * kPageBytes + w.offset, w.source, w.bytes);
        }
    }
};

// Every resident element, read back through the page table, equals the scene's.
void expectPoolHoldsResidentSet(const GeometryResidency& r, const CpuPool& pool, const SceneView& scene)
{
    auto table = r.pageTable();
    auto at = [&](uint32_t entry, uint32_t element, uint32_t per_page, uint32_t size) {
        return pool.bytes.data() + uint64_t(table[entry + element / per_page]) * kPageBytes + (element % per_page) * size;
    };
    for (uint32_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        const MeshPrefix& p = r.resident(m);
        for (uint32_t v = 0; v < p.vertices; ++v)
            ASSERT_EQ(std::memcmp(at(r.vertexTable(m), v, TESSERA_PAGE_VERTICES, 24), &scene.vertices[mesh.first_vertex + v], 24), 0);
        for (uint32_t v = 0; v < p.collapse; ++v)
            ASSERT_EQ(std::memcmp(at(r.collapseTable(m), v, TESSERA_PAGE_WORDS, 4), &scene.collapse_to[mesh.first_vertex + v], 4), 0);
        for (uint32_t t = 0; t < p.triangles; ++t)
            ASSERT_EQ(std::memcmp(at(r.triangleTable(m), t, TESSERA_PAGE_TRIANGLES, 12), &scene.indices[mesh.first_index + 3 * t], 12), 0);
    }
}

TEST(GeometryResidency, ResidentSetFollowsRandomNeedsWithinThePool)
{
    Scene scene = test::randomScene(60, 5);
    test::prepareSyntheticLod(scene, 3);
    SceneView view = scene.view();
    std::mt19937 rng(21);
    uint64_t full_pages = 0;
    for (const Mesh& m : view.meshes) full_pages += pagesFor({m.vertex_count, m.vertex_count, m.triangleCount()});
    const uint32_t pool_pages = uint32_t(full_pages / 2 + 8);

    GeometryResidency residency;
    residency.reset(view, pool_pages);
    CpuPool pool{std::vector<std::byte>(uint64_t(pool_pages) * kPageBytes)};
    std::vector<MeshPrefix> previous(view.meshes.size());
    std::vector<PageWrite> writes;
    for (int frame = 0; frame < 400; ++frame) {
        // A random need that fits: meshes drawn or not, prefixes of random length.
        std::vector<MeshPrefix> need(view.meshes.size());
        uint64_t pages = 0;
        for (uint32_t m = 0; m < view.meshes.size(); ++m) {
            const Mesh& mesh = view.meshes[m];
            if (rng() % 3 == 0) continue;
            uint32_t v = std::uniform_int_distribution<uint32_t>(mesh.min_vertex_count, mesh.vertex_count)(rng);
            MeshPrefix p{v, rng() % 2 ? std::min(mesh.vertex_count, v + uint32_t(rng() % 50)) : 0u, lodStepOf(view, mesh, v).triangles};
            if (pages + pagesFor(p) > pool_pages - 4) continue;
            pages += pagesFor(p);
            need[m] = p;
        }
        writes.clear();
        uint64_t bytes = residency.update(need, writes);
        pool.apply(writes);
        uint64_t grown = 0;
        for (uint32_t m = 0; m < need.size(); ++m) {
            ASSERT_EQ(residency.resident(m), need[m]) << "frame " << frame << " mesh " << m;
            const MeshPrefix& a = previous[m];
            const MeshPrefix& b = need[m];
            grown += uint64_t(std::max(a.vertices, b.vertices) - a.vertices) * 24 +
                     uint64_t(std::max(a.collapse, b.collapse) - a.collapse) * 4 +
                     uint64_t(std::max(a.triangles, b.triangles) - a.triangles) * 12;
        }
        ASSERT_EQ(bytes, grown) << "only what grew is uploaded";
        ASSERT_EQ(residency.usedPages(), pages);
        ASSERT_LE(residency.usedPages(), pool_pages);
        // A frame's output pages come from what is left, and go back.
        auto output = residency.allocateTransient(4);
        std::set<uint32_t> distinct(output.begin(), output.end());
        ASSERT_EQ(distinct.size(), 4u);
        residency.releaseTransient();
        expectPoolHoldsResidentSet(residency, pool, view);
        previous = need;
    }
}

TEST(GeometryResidency, AllocatedPagesAreNeverShared)
{
    Scene scene = test::randomScene(30, 8);
    test::prepareSyntheticLod(scene, 4);
    SceneView view = scene.view();
    GeometryResidency residency;
    residency.reset(view, 100'000);
    std::vector<MeshPrefix> need(view.meshes.size());
    for (uint32_t m = 0; m < view.meshes.size(); ++m) {
        const Mesh& mesh = view.meshes[m];
        need[m] = {mesh.vertex_count, mesh.vertex_count, mesh.triangleCount()};
    }
    std::vector<PageWrite> writes;
    residency.update(need, writes);
    std::set<uint32_t> pages;
    uint64_t owned = 0;
    for (uint32_t m = 0; m < view.meshes.size(); ++m) {
        auto table = residency.pageTable();
        const MeshPrefix& p = residency.resident(m);
        auto add = [&](uint32_t first, uint32_t count, uint32_t per_page) {
            for (uint32_t i = 0; i < (count + per_page - 1) / per_page; ++i, ++owned) pages.insert(table[first + i]);
        };
        add(residency.vertexTable(m), p.vertices, TESSERA_PAGE_VERTICES);
        add(residency.collapseTable(m), p.collapse, TESSERA_PAGE_WORDS);
        add(residency.triangleTable(m), p.triangles, TESSERA_PAGE_TRIANGLES);
    }
    EXPECT_EQ(pages.size(), owned);
    EXPECT_EQ(residency.usedPages(), owned);
}

}  // namespace
}  // namespace tessera
