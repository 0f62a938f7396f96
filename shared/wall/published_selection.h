#pragma once
// The wall's LOD selection in shared memory. The selection depends only on the scene, the
// camera, the screen, N and the error limit (lod/lod_selection.h), so the coordinator computes
// it once a frame and every worker reads it, instead of K workers each computing the same
// answer on the same cores. The coordinator selects frame f + 1 while the workers draw frame f.
//
// Layout: PublishedSelectionHeader, then two slots, frame f in slot f % 2. A slot is a
// SelectionSlotHeader and `capacity` SelectedObject records, the drawn objects in object
// order. Both are read and written a 64-bit word at a time (std::atomic_ref).
//
// Orders: the coordinator is the only writer. It stores the slot's sequence odd, then the
// words (relaxed, after a release fence), then the sequence even: 2 (f + 1) once it holds frame
// f (release), before it publishes frame f's state. A worker reads frame f's slot after it read
// the state of frame f (acquire): sequence (acquire), words (relaxed), an acquire fence, then
// the sequence again, which must not have moved. The coordinator rewrites slot f % 2 only after
// every live worker has passed frame f + 1's camera barrier, so a live worker never sees it
// move; one declared dead that still runs may, and then leaves the frame (MembershipChanged).

#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>
#include <vector>

#include "lod/lod_selection.h"
#include "scene/scene.h"

namespace tessera {

inline constexpr uint64_t kPublishedSelectionMagic = 0x31534c53'53455454ull;  // "TTESSLS1"

struct PublishedSelectionHeader {
    uint64_t magic;
    uint64_t objects;   // of the scene it was made for (placed objects and far-field proxies)
    uint64_t capacity;  // records per slot
    uint64_t slot_bytes;
};
static_assert(std::is_standard_layout_v<PublishedSelectionHeader> && std::is_trivially_copyable_v<PublishedSelectionHeader>);

// One drawn object: its footprint (triangles = tNum) and its vNum.
struct SelectedObject {
    float x0, y0, x1, y1;
    uint32_t triangles;
    uint32_t object;
    uint32_t vertices;
    uint32_t reserved;
};
static_assert(sizeof(SelectedObject) % 8 == 0);

class PublishedSelection {
public:
    // The records a slot needs for `objects` objects under budget N: no more than either, since
    // every drawn object draws at least one triangle.
    static uint64_t capacityFor(uint64_t objects, uint64_t budget);
    static size_t bytesFor(uint64_t capacity);
    // Lays out the block (the coordinator, once). Throws std::invalid_argument on bad sizes.
    static void initialize(void* memory, size_t bytes, uint64_t objects, uint64_t capacity);
    // Attaches to a block made by initialize() for a scene of `objects` objects; throws
    // TransportError otherwise.
    PublishedSelection(void* memory, size_t bytes, uint64_t objects);

    // The coordinator: frame `frame`'s selection into slot frame % 2. Throws std::runtime_error
    // when it draws more objects than a slot holds.
    void publish(uint64_t frame, const LodSelection& lod);
    // A worker: frame `frame`'s selection into `out` (its per-object arrays as long as the
    // scene's objects, reusing their capacity), checked against the scene and the W x H screen
    // before anything in `out` changes. Throws MembershipChanged when the slot moved on while
    // it was read, TransportError when it does not hold the frame or breaks an invariant
    // (objects in order and in range, vNum and tNum one of the mesh's LOD steps, footprints on
    // the screen, the triangle total) or, once read into `out`, does not hash to what the
    // coordinator wrote (and then `out` is not to be used).
    void read(uint64_t frame, const SceneView& scene, uint32_t screen_width, uint32_t screen_height, LodSelection& out);

    uint64_t capacity() const { return capacity_; }

    // Slot frame % 2 as publish() left it, its used part (the sequence word, the header and the
    // drawn records): what a copy of the block on another machine needs. The writer only.
    std::span<const std::byte> slotBytes(uint64_t frame) const;
    // Another block's slotBytes(frame) into slot frame % 2 of this one, a worker's private copy
    // that read() then checks as it checks everything. Throws TransportError when the bytes
    // are more than a slot or less than its header.
    void copySlot(uint64_t frame, std::span<const std::byte> bytes);

private:
    std::byte* slot(uint64_t frame) const;

    std::byte* base_;
    uint64_t capacity_;
    uint64_t slot_bytes_;
    std::vector<SelectedObject> records_;  // a worker's copy of a slot's records, checked before use
};

}  // namespace tessera
