#include "wall/published_selection.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

#include "util/align.h"
#include "lod/lod_prefix.h"
#include "transport/transport_error.h"

namespace tessera {

namespace {

// What a slot says about its selection, after its sequence word.
struct SelectionSlotHeader {
    uint64_t frame;
    uint64_t budget;
    double error_limit;
    uint64_t selected_triangles;
    uint64_t visible_objects;
    uint64_t dropped_objects;
    uint64_t drawn_proxies;
    double threshold_pixels;
    double max_error_pixels;
    double mean_error_pixels;
    uint64_t drawn;  // records that follow
    uint64_t hash;   // selectionHash of it
};
static_assert(std::is_standard_layout_v<SelectionSlotHeader> && std::is_trivially_copyable_v<SelectionSlotHeader>);
static_assert(sizeof(SelectionSlotHeader) % 8 == 0);

constexpr uint64_t kAlign = 64;
constexpr uint64_t kHeaderWords = sizeof(SelectionSlotHeader) / 8;
constexpr uint64_t kRecordWords = sizeof(SelectedObject) / 8;
uint64_t blockHeaderBytes() { return alignUp(sizeof(PublishedSelectionHeader), kAlign); }
uint64_t slotBytesFor(uint64_t capacity) { return alignUp(8 + sizeof(SelectionSlotHeader) + capacity * sizeof(SelectedObject), kAlign); }
uint64_t sequenceFor(uint64_t frame) { return 2 * (frame + 1); }

std::atomic_ref<uint64_t> wordAt(std::byte* slot, uint64_t index) { return std::atomic_ref<uint64_t>(reinterpret_cast<uint64_t*>(slot)[index]); }

[[noreturn]] void fail(uint64_t frame, const std::string& why)
{
    throw TransportError(fmt::format("the published selection of frame {}: {}", frame, why));
}

}  // namespace

uint64_t PublishedSelection::capacityFor(uint64_t objects, uint64_t budget) { return std::max<uint64_t>(1, std::min(objects, budget)); }

size_t PublishedSelection::bytesFor(uint64_t capacity)
{
    if (capacity == 0 || capacity > (uint64_t(1) << 36)) throw std::invalid_argument("published selection: bad capacity");
    return size_t(blockHeaderBytes() + 2 * slotBytesFor(capacity));
}

void PublishedSelection::initialize(void* memory, size_t bytes, uint64_t objects, uint64_t capacity)
{
    if (bytes < bytesFor(capacity)) throw std::invalid_argument("published selection: block too small");
    PublishedSelectionHeader header{kPublishedSelectionMagic, objects, capacity, slotBytesFor(capacity)};
    std::memcpy(memory, &header, sizeof header);
    // Both slots empty: sequence 0 stands for no frame.
    for (uint64_t s = 0; s < 2; ++s) std::memset(static_cast<std::byte*>(memory) + blockHeaderBytes() + s * slotBytesFor(capacity), 0, 8);
}

PublishedSelection::PublishedSelection(void* memory, size_t bytes, uint64_t objects) : base_(static_cast<std::byte*>(memory))
{
    PublishedSelectionHeader header;
    if (bytes < sizeof header) throw TransportError("published selection: block smaller than its header");
    std::memcpy(&header, memory, sizeof header);
    if (header.magic != kPublishedSelectionMagic || header.objects != objects || header.capacity == 0 ||
        header.capacity > (uint64_t(1) << 36) || header.slot_bytes != slotBytesFor(header.capacity) || bytes < bytesFor(header.capacity))
        throw TransportError(fmt::format("published selection: not a block for {} objects in {} bytes", objects, bytes));
    capacity_ = header.capacity;
    slot_bytes_ = header.slot_bytes;
}

std::byte* PublishedSelection::slot(uint64_t frame) const { return base_ + blockHeaderBytes() + (frame % 2) * slot_bytes_; }

void PublishedSelection::publish(uint64_t frame, const LodSelection& lod)
{
    const std::vector<uint32_t>& drawn = lod.scratch.written;
    if (drawn.size() > capacity_)
        throw std::runtime_error(fmt::format("frame {}: the selection draws {} objects, more than the {} its shared block holds",
                                             frame, drawn.size(), capacity_));
    if (drawn.size() != lod.footprints.size())
        throw std::logic_error("published selection: the drawn objects and their footprints disagree");
    SelectionSlotHeader header{frame,
                               lod.budget,
                               lod.error_limit,
                               lod.selected_triangles,
                               lod.visible_objects,
                               lod.dropped_objects,
                               lod.drawn_proxies,
                               lod.threshold_pixels,
                               lod.max_error_pixels,
                               lod.mean_error_pixels,
                               drawn.size(),
                               selectionHash(lod)};
    std::byte* s = slot(frame);
    std::atomic_ref<uint64_t> sequence = wordAt(s, 0);
    sequence.store(sequence.load(std::memory_order_relaxed) | 1, std::memory_order_relaxed);
    // release fence: a reader that sees any word below also sees the odd sequence above.
    std::atomic_thread_fence(std::memory_order_release);
    uint64_t words[std::max(kRecordWords, kHeaderWords)];
    std::memcpy(words, &header, sizeof header);
    for (uint64_t w = 0; w < kHeaderWords; ++w) wordAt(s, 1 + w).store(words[w], std::memory_order_relaxed);
    for (size_t i = 0; i < drawn.size(); ++i) {
        const ObjectFootprint& f = lod.footprints[i];
        SelectedObject record{f.x0, f.y0, f.x1, f.y1, f.triangles, f.object, lod.vertices[f.object], 0};
        std::memcpy(words, &record, sizeof record);
        for (uint64_t w = 0; w < kRecordWords; ++w) wordAt(s, 1 + kHeaderWords + i * kRecordWords + w).store(words[w], std::memory_order_relaxed);
    }
    // SYNC POINT release: pairs with the acquire load of the sequence in read().
    sequence.store(sequenceFor(frame), std::memory_order_release);
}

std::span<const std::byte> PublishedSelection::slotBytes(uint64_t frame) const
{
    const std::byte* s = slot(frame);
    SelectionSlotHeader header;
    std::memcpy(&header, s + 8, sizeof header);
    const uint64_t drawn = std::min(header.drawn, capacity_);
    return {s, 8 + sizeof header + drawn * sizeof(SelectedObject)};
}

void PublishedSelection::copySlot(uint64_t frame, std::span<const std::byte> bytes)
{
    if (bytes.size() > slot_bytes_ || bytes.size() < 8 + sizeof(SelectionSlotHeader))
        throw TransportError(fmt::format("frame {}'s selection: {} bytes for a slot of {}", frame, bytes.size(), slot_bytes_));
    std::memcpy(slot(frame), bytes.data(), bytes.size());
}

void PublishedSelection::read(uint64_t frame, const SceneView& scene, uint32_t screen_width, uint32_t screen_height, LodSelection& out)
{
    std::byte* s = slot(frame);
    std::atomic_ref<uint64_t> sequence = wordAt(s, 0);
    // SYNC POINT acquire: pairs with the release store of the sequence in publish().
    const uint64_t before = sequence.load(std::memory_order_acquire);
    if (before != sequenceFor(frame)) {
        if (before % 2 == 1 || before > sequenceFor(frame)) throw MembershipChanged(fmt::format("frame {}'s selection was replaced", frame));
        fail(frame, fmt::format("its slot holds sequence {}", before));
    }
    uint64_t words[std::max(kRecordWords, kHeaderWords)];
    for (uint64_t w = 0; w < kHeaderWords; ++w) words[w] = wordAt(s, 1 + w).load(std::memory_order_relaxed);
    SelectionSlotHeader header;
    std::memcpy(&header, words, sizeof header);
    const uint64_t drawn = std::min(header.drawn, capacity_);  // checked below, once the words are known to be whole
    records_.resize(drawn);
    for (uint64_t i = 0; i < drawn; ++i) {
        for (uint64_t w = 0; w < kRecordWords; ++w)
            words[w] = wordAt(s, 1 + kHeaderWords + i * kRecordWords + w).load(std::memory_order_relaxed);
        std::memcpy(&records_[i], words, sizeof(SelectedObject));
    }
    // acquire fence: the sequence below is read after the words, and has moved if any of them
    // came from a write in progress.
    std::atomic_thread_fence(std::memory_order_acquire);
    if (sequence.load(std::memory_order_relaxed) != before)
        throw MembershipChanged(fmt::format("frame {}'s selection was replaced while read", frame));

    // Checked whole before `out` changes.
    if (header.frame != frame) fail(frame, fmt::format("its slot holds frame {}", header.frame));
    if (header.drawn > capacity_) fail(frame, fmt::format("{} records in a slot of {}", header.drawn, capacity_));
    const size_t objects = scene.objects.size();
    const float w = float(screen_width), h = float(screen_height);
    uint64_t triangles = 0;
    for (uint64_t i = 0; i < drawn; ++i) {
        const SelectedObject& r = records_[i];
        if (r.object >= objects || (i > 0 && r.object <= records_[i - 1].object))
            fail(frame, fmt::format("record {} names object {} (of {}, after {})", i, r.object, objects, i > 0 ? records_[i - 1].object : 0));
        const Mesh& mesh = scene.meshes[scene.objects[r.object].mesh];
        uint32_t expected = 0;
        if (mesh.hasLod() && r.vertices >= mesh.min_vertex_count && r.vertices <= mesh.vertex_count)
            expected = lodStepOf(scene, mesh, r.vertices).triangles;
        else if (!mesh.hasLod() && r.vertices == mesh.vertex_count)
            expected = fullDetailOf(scene, mesh).triangles;
        if (expected == 0 || r.triangles != expected)
            fail(frame, fmt::format("object {} at vNum {} with {} triangles, not one of its LOD steps", r.object, r.vertices, r.triangles));
        if (!(r.x0 >= 0.0f && r.x0 <= r.x1 && r.x1 <= w && r.y0 >= 0.0f && r.y0 <= r.y1 && r.y1 <= h))
            fail(frame, fmt::format("object {} has a footprint off the {}x{} screen", r.object, screen_width, screen_height));
        triangles += r.triangles;
    }
    if (triangles != header.selected_triangles)
        fail(frame, fmt::format("{} triangles in its records, {} in its header", triangles, header.selected_triangles));

    clearDrawn(out, objects);
    for (const SelectedObject& r : records_) {
        out.vertices[r.object] = r.vertices;
        out.triangles[r.object] = r.triangles;
        out.scratch.written.push_back(r.object);
        out.footprints.push_back(ObjectFootprint{r.x0, r.y0, r.x1, r.y1, r.triangles, r.object});
    }
    out.budget = header.budget;
    out.error_limit = header.error_limit;
    out.selected_triangles = header.selected_triangles;
    out.visible_objects = header.visible_objects;
    out.dropped_objects = header.dropped_objects;
    out.drawn_proxies = header.drawn_proxies;
    out.threshold_pixels = header.threshold_pixels;
    out.max_error_pixels = header.max_error_pixels;
    out.mean_error_pixels = header.mean_error_pixels;
    if (selectionHash(out) != header.hash) fail(frame, "its records do not hash to the coordinator's hash");
}

}  // namespace tessera
