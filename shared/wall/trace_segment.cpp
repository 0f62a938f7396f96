#include "wall/trace_segment.h"

#include <cstring>
#include <new>
#include <stdexcept>

#include <fmt/format.h>

#include "util/align.h"
#include "transport/transport_error.h"

namespace tessera {

namespace {

constexpr uint64_t kAlign = 64;
uint64_t headerBytes() { return alignUp(sizeof(TraceSegmentHeader), kAlign); }
uint64_t strideFor(uint64_t capacity) { return alignUp(sizeof(TraceSlotHeader) + capacity * sizeof(TraceEvent), kAlign); }

constexpr std::string_view kStepNames[] = {
    "frame", "camera sync", "LOD selection", "LOD: fit device memory", "load balancing", "render", "culling", "out-of-core streaming",
    "draw and read back", "render sync", "frame exchange", "display", "display sync", "device frame",
    "mesh reformation", "rasterisation and readback", "frame", "LOD selection", "camera barrier",
    "display barrier", "save images",
};
static_assert(std::size(kStepNames) == size_t(TraceStep::Count));

}  // namespace

std::string_view traceStepName(TraceStep step)
{
    return uint32_t(step) < uint32_t(TraceStep::Count) ? kStepNames[uint32_t(step)] : std::string_view("?");
}

size_t TraceSegment::bytesFor(uint32_t ranks, uint64_t capacity)
{
    if (ranks == 0 || capacity == 0 || capacity > (uint64_t(1) << 32)) throw std::invalid_argument("trace segment: bad sizes");
    return size_t(headerBytes() + 2 * uint64_t(ranks) * strideFor(capacity));
}

void TraceSegment::initialize(void* memory, size_t bytes, uint32_t ranks, uint64_t capacity)
{
    if (bytes < bytesFor(ranks, capacity)) throw std::invalid_argument("trace segment: block too small");
    TraceSegmentHeader header{kTraceSegmentMagic, ranks, 0, capacity, strideFor(capacity), bytesFor(ranks, capacity)};
    std::memcpy(memory, &header, sizeof header);
    auto* base = static_cast<std::byte*>(memory);
    for (uint64_t s = 0; s < 2 * uint64_t(ranks); ++s) new (base + headerBytes() + s * header.slot_stride) TraceSlotHeader{};
}

TraceSegment::TraceSegment(void* memory, size_t bytes, uint32_t ranks) : base_(static_cast<std::byte*>(memory)), ranks_(ranks)
{
    TraceSegmentHeader header;
    if (bytes < sizeof header) throw TransportError("trace segment: block smaller than its header");
    std::memcpy(&header, memory, sizeof header);
    if (header.magic != kTraceSegmentMagic || header.ranks != ranks || header.capacity == 0 ||
        header.capacity > (uint64_t(1) << 32) || header.slot_stride != strideFor(header.capacity) ||
        header.total_bytes != bytesFor(ranks, header.capacity) || bytes < header.total_bytes)
        throw TransportError(fmt::format("trace segment: not one of {} ranks in {} bytes", ranks, bytes));
    capacity_ = header.capacity;
    stride_ = header.slot_stride;
}

TraceSlotHeader* TraceSegment::slot(uint32_t rank, uint32_t incarnation) const
{
    if (rank >= ranks_) return nullptr;
    auto* slot = reinterpret_cast<TraceSlotHeader*>(base_ + headerBytes() + (uint64_t(rank) * 2 + incarnation % 2) * stride_);
    if (slot->magic != kTraceSlotMagic || slot->rank != rank || slot->incarnation != incarnation) return nullptr;
    return slot;
}

void TraceSegment::prepareSlot(uint32_t rank, uint32_t incarnation)
{
    if (rank >= ranks_) throw std::out_of_range(fmt::format("trace segment: no rank {}", rank));
    auto* slot = reinterpret_cast<TraceSlotHeader*>(base_ + headerBytes() + (uint64_t(rank) * 2 + incarnation % 2) * stride_);
    slot->magic = 0;
    slot->rank = rank;
    slot->incarnation = incarnation;
    slot->count.store(0, std::memory_order_relaxed);
    slot->dropped.store(0, std::memory_order_relaxed);
    // release: the fields before the magic. Its reader is the slot's process, which starts
    // afterwards (fork and exec order everything before it), so this is belt and braces.
    std::atomic_ref<uint64_t>(slot->magic).store(kTraceSlotMagic, std::memory_order_release);
}

TraceEvent* TraceSegment::eventsOf(const TraceSlotHeader& slot) const
{
    return reinterpret_cast<TraceEvent*>(const_cast<std::byte*>(reinterpret_cast<const std::byte*>(&slot)) + sizeof(TraceSlotHeader));
}

std::span<const TraceEvent> TraceSegment::events(const TraceSlotHeader& slot) const
{
    uint64_t count = slot.count.load(std::memory_order_acquire);  // pairs with the recorder's release
    return {eventsOf(slot), size_t(std::min(count, capacity_))};
}

TraceRecorder::TraceRecorder(const TraceSegment& segment, uint32_t rank, uint32_t incarnation)
    : slot_(segment.slot(rank, incarnation)), capacity_(segment.capacity())
{
    if (!slot_) throw TransportError(fmt::format("trace segment: the slot of worker {} was not prepared for incarnation {}", rank, incarnation));
    events_ = segment.eventsOf(*slot_);
}

void TraceRecorder::record(TraceStep step, TraceTrack track, uint64_t frame, int64_t begin_ns, int64_t end_ns)
{
    if (!slot_) return;
    uint64_t n = slot_->count.load(std::memory_order_relaxed);  // only this process writes it
    if (n >= capacity_) {
        slot_->dropped.fetch_add(1, std::memory_order_relaxed);
        return;
    }
    events_[n] = TraceEvent{begin_ns, end_ns, frame, uint32_t(step), uint32_t(track)};
    slot_->count.store(n + 1, std::memory_order_release);  // pairs with events()'s acquire
}

}  // namespace tessera
