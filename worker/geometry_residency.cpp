#include "geometry_residency.h"

#include <algorithm>
#include <cassert>
#include <stdexcept>

namespace tessera {

static uint32_t pagesOf(uint32_t elements, uint32_t per_page)
{
    return (elements + per_page - 1) / per_page;
}

uint64_t pagesFor(const MeshPrefix& p)
{
    return uint64_t(pagesOf(p.vertices, TESSERA_PAGE_VERTICES)) + pagesOf(p.collapse, TESSERA_PAGE_WORDS) +
           pagesOf(p.triangles, TESSERA_PAGE_TRIANGLES);
}

void GeometryResidency::reset(const SceneView& scene, uint32_t pool_pages)
{
    scene_ = scene;
    pool_pages_ = pool_pages;
    layout_.resize(scene.meshes.size());
    uint64_t entries = 0;
    for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        Layout& l = layout_[m];
        l.vertices = uint32_t(entries);
        entries += pagesOf(mesh.vertex_count, TESSERA_PAGE_VERTICES);
        l.collapse = uint32_t(entries);
        entries += scene.hasLod() ? pagesOf(mesh.vertex_count, TESSERA_PAGE_WORDS) : 0;
        l.triangles = uint32_t(entries);
        entries += pagesOf(mesh.triangleCount(), TESSERA_PAGE_TRIANGLES);
        if (entries > UINT32_MAX) throw std::length_error("page table exceeds 2^32 entries");
    }
    table_.assign(entries, 0);
    resident_.assign(scene.meshes.size(), MeshPrefix{});
    free_.resize(pool_pages);
    for (uint32_t p = 0; p < pool_pages; ++p) free_[p] = pool_pages - 1 - p;
    transient_.clear();
    dirty_begin_ = 0;
    dirty_end_ = uint32_t(entries);
}

uint32_t GeometryResidency::allocatePage()
{
    if (free_.empty()) throw std::logic_error("geometry pool exhausted: the caller must check the need first");
    uint32_t page = free_.back();
    free_.pop_back();
    return page;
}

void GeometryResidency::markDirty(uint32_t entry)
{
    dirty_begin_ = std::min(dirty_begin_, entry);
    dirty_end_ = std::max(dirty_end_, entry + 1);
}

void GeometryResidency::shrink(uint32_t first_entry, uint32_t& count, uint32_t new_count, uint32_t per_page)
{
    if (new_count >= count) return;
    for (uint32_t p = pagesOf(new_count, per_page); p < pagesOf(count, per_page); ++p) free_.push_back(table_[first_entry + p]);
    count = new_count;
}

void GeometryResidency::grow(uint32_t first_entry, uint32_t& count, uint32_t new_count, uint32_t per_page,
                             uint32_t element_bytes, const std::byte* source, std::vector<PageWrite>& writes, uint64_t& bytes)
{
    if (new_count <= count) return;
    for (uint32_t p = pagesOf(count, per_page); p < pagesOf(new_count, per_page); ++p) {
        table_[first_entry + p] = allocatePage();
        markDirty(first_entry + p);
    }
    // The elements [count, new_count), page by page; the first may fill an existing page.
    for (uint32_t e = count; e < new_count;) {
        uint32_t p = e / per_page, in_page = e % per_page;
        uint32_t n = std::min(new_count - e, per_page - in_page);
        writes.push_back({table_[first_entry + p], in_page * element_bytes, n * element_bytes,
                          source + uint64_t(e) * element_bytes});
        bytes += uint64_t(n) * element_bytes;
        e += n;
    }
    count = new_count;
}

uint64_t GeometryResidency::update(std::span<const MeshPrefix> needed, std::vector<PageWrite>& writes)
{
    assert(needed.size() == resident_.size());
    // Shrink everything first, so that growing meshes can take the pages others give back.
    for (uint32_t m = 0; m < needed.size(); ++m) {
        MeshPrefix& r = resident_[m];
        const Layout& l = layout_[m];
        shrink(l.vertices, r.vertices, needed[m].vertices, TESSERA_PAGE_VERTICES);
        shrink(l.collapse, r.collapse, needed[m].collapse, TESSERA_PAGE_WORDS);
        shrink(l.triangles, r.triangles, needed[m].triangles, TESSERA_PAGE_TRIANGLES);
    }
    uint64_t bytes = 0;
    auto bytes_of = [](const auto* p) { return reinterpret_cast<const std::byte*>(p); };
    for (uint32_t m = 0; m < needed.size(); ++m) {
        MeshPrefix& r = resident_[m];
        const MeshPrefix& n = needed[m];
        if (n == r) continue;
        const Mesh& mesh = scene_.meshes[m];
        const Layout& l = layout_[m];
        assert(n.vertices <= mesh.vertex_count && n.triangles <= mesh.triangleCount());
        assert(n.collapse <= mesh.vertex_count && (n.collapse == 0 || scene_.hasLod()));
        grow(l.vertices, r.vertices, n.vertices, TESSERA_PAGE_VERTICES, sizeof(Vertex),
             bytes_of(scene_.vertices.data() + mesh.first_vertex), writes, bytes);
        if (n.collapse > r.collapse)
            grow(l.collapse, r.collapse, n.collapse, TESSERA_PAGE_WORDS, sizeof(uint32_t),
                 bytes_of(scene_.collapse_to.data() + mesh.first_vertex), writes, bytes);
        grow(l.triangles, r.triangles, n.triangles, TESSERA_PAGE_TRIANGLES, 3 * sizeof(uint32_t),
             bytes_of(scene_.indices.data() + mesh.first_index), writes, bytes);
    }
    return bytes;
}

std::span<const uint32_t> GeometryResidency::allocateTransient(uint32_t count)
{
    size_t first = transient_.size();
    for (uint32_t i = 0; i < count; ++i) transient_.push_back(allocatePage());
    return std::span<const uint32_t>(transient_).subspan(first);
}

void GeometryResidency::releaseTransient()
{
    free_.insert(free_.end(), transient_.rbegin(), transient_.rend());
    transient_.clear();
}

std::pair<uint32_t, uint32_t> GeometryResidency::takeDirtyRange()
{
    std::pair<uint32_t, uint32_t> range{0, 0};
    if (dirty_begin_ < dirty_end_) range = {dirty_begin_, dirty_end_};
    dirty_begin_ = UINT32_MAX;
    dirty_end_ = 0;
    return range;
}

}  // namespace tessera
