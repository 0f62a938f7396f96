#pragma once
// What of the scene's geometry one worker's device holds (docs/algorithms.md 5): for each mesh a
// prefix of its vertices, of its collapse_to entries and of its triangles — the LOD-selected
// portion its region needs — kept in whole pages of one fixed pool, so that the resident set
// can grow and shrink every frame without fragmenting and without exceeding the pool.
//
// Because a LOD is a prefix, a mesh that grows needs only the elements [resident, needed) and
// one that shrinks needs nothing: update() frees the pages past the new prefix and asks for
// exactly the missing elements to be written. It only does the bookkeeping: the page table
// (mesh -> pages, what the reformation shader reads) and the list of page writes, which the
// renderer carries out with memcpy or a staging copy. No Vulkan here, so it is unit-tested
// without a device.

#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "config.h"
#include "mesh_prefix.h"
#include "scene/scene.h"

namespace tessera {

inline constexpr uint32_t kPageBytes = TESSERA_PAGE_BYTES;

// Pages that a prefix occupies.
uint64_t pagesFor(const MeshPrefix& prefix);

// One copy into the pool: `bytes` from `source` to byte `offset` of page `page`.
struct PageWrite {
    uint32_t page;
    uint32_t offset;
    uint32_t bytes;
    const void* source;
};

class GeometryResidency {
public:
    // Lays out the page table for every mesh of `scene` (each mesh's entries sized for its full
    // detail) over a pool of `pool_pages` pages, with nothing resident. `scene`'s arrays must
    // outlive the residency (writes point into them).
    void reset(const SceneView& scene, uint32_t pool_pages);

    // Page-table entries of the layout (what the device's page table holds).
    uint32_t tableEntries() const { return uint32_t(table_.size()); }
    std::span<const uint32_t> pageTable() const { return table_; }
    // First entry of mesh m's vertex, collapse and triangle pages.
    uint32_t vertexTable(uint32_t mesh) const { return layout_[mesh].vertices; }
    uint32_t collapseTable(uint32_t mesh) const { return layout_[mesh].collapse; }
    uint32_t triangleTable(uint32_t mesh) const { return layout_[mesh].triangles; }

    // Makes the resident prefixes equal `needed` (one per mesh, each within its mesh's full
    // detail), appending to `writes` what must be copied into the pool; returns the bytes those
    // writes carry. Table entries it changes are marked dirty. Requires
    // sum(pagesFor(needed)) + transientPages() <= poolPages().
    uint64_t update(std::span<const MeshPrefix> needed, std::vector<PageWrite>& writes);

    // Pages for one frame's output (reformed indices); all released by releaseTransient().
    std::span<const uint32_t> allocateTransient(uint32_t count);
    void releaseTransient();
    uint32_t transientPages() const { return uint32_t(transient_.size()); }

    const MeshPrefix& resident(uint32_t mesh) const { return resident_[mesh]; }
    std::span<const MeshPrefix> residentSet() const { return resident_; }
    uint32_t poolPages() const { return pool_pages_; }
    uint32_t usedPages() const { return pool_pages_ - uint32_t(free_.size()); }
    uint64_t residentBytes() const { return uint64_t(usedPages() - transientPages()) * kPageBytes; }

    // The range of table entries changed since the last takeDirtyRange() ([begin, end), empty
    // when nothing changed).
    std::pair<uint32_t, uint32_t> takeDirtyRange();

private:
    struct Layout {
        uint32_t vertices, collapse, triangles;  // first table entry of each
    };
    // One prefix, kept `per_page` elements to a page, whose table entries start at first_entry.
    void shrink(uint32_t first_entry, uint32_t& count, uint32_t new_count, uint32_t per_page);
    void grow(uint32_t first_entry, uint32_t& count, uint32_t new_count, uint32_t per_page, uint32_t element_bytes,
              const std::byte* source, std::vector<PageWrite>& writes, uint64_t& bytes);
    uint32_t allocatePage();
    void markDirty(uint32_t entry);

    SceneView scene_;
    uint32_t pool_pages_ = 0;
    std::vector<Layout> layout_;
    std::vector<uint32_t> table_;
    std::vector<MeshPrefix> resident_;
    std::vector<uint32_t> free_;       // a stack: the lowest pages are handed out first
    std::vector<uint32_t> transient_;
    uint32_t dirty_begin_ = UINT32_MAX, dirty_end_ = 0;
};

}  // namespace tessera
