#pragma once
// The run's trace in shared memory (--trace): each worker process records the start and end of
// every step of the frames it traces into a fixed-size buffer of its own; the coordinator reads
// the buffers when the run ends (and before it reuses a slot for a restarted worker) and writes
// the Chrome trace (coordinator/chrome_trace.h). Recording is a few stores into memory mapped
// and touched at start-up: nothing is allocated or written to a file on the frame's path.
//
// Layout: TraceSegmentHeader, then per rank and slot parity (incarnation % 2, as WorkerReport)
// a TraceSlotHeader followed by `capacity` TraceEvents; slot (r, p) at index 2 r + p.
// One writer per slot: the coordinator zeroes it and writes its magic, rank and incarnation
// before it starts the slot's process; afterwards only that process writes it. A full buffer
// counts what it drops, so that a trace that lost events says so.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>
#include <span>
#include <string_view>

namespace tessera {

inline constexpr uint64_t kTraceSegmentMagic = 0x31435254'53455454ull;  // "TTESTRC1"
inline constexpr uint64_t kTraceSlotMagic = 0x31534c53'53455454ull;     // "TTESSLS1"

// What a trace event measured. Workers record Frame to DisplaySync on their frame loop's
// track and the Device* steps, from the device's timestamps, on a track of their own; the
// coordinator records the Coordinator* steps in its own memory.
enum class TraceStep : uint32_t {
    Frame,
    CameraSync,
    Lod,
    LodFit,
    Balance,
    Render,
    Cull,
    Upload,
    Draw,
    RenderSync,
    Exchange,
    Display,
    DisplaySync,
    DeviceFrame,
    DeviceReform,
    DeviceRaster,
    CoordinatorFrame,
    CoordinatorSelect,
    CoordinatorCameraWait,
    CoordinatorDisplayWait,
    CoordinatorSave,
    Count,
};
std::string_view traceStepName(TraceStep step);

enum class TraceTrack : uint32_t { FrameLoop = 0, Device = 1 };

struct TraceEvent {
    int64_t begin_ns;  // steady clock (util/time.h: one clock for every process of the machine)
    int64_t end_ns;
    uint64_t frame;
    uint32_t step;   // TraceStep
    uint32_t track;  // TraceTrack
};
static_assert(sizeof(TraceEvent) == 32);

struct TraceSegmentHeader {
    uint64_t magic;
    uint32_t ranks;
    uint32_t reserved;
    uint64_t capacity;  // events per slot
    uint64_t slot_stride;
    uint64_t total_bytes;
};
static_assert(std::is_standard_layout_v<TraceSegmentHeader> && std::is_trivially_copyable_v<TraceSegmentHeader>);

struct alignas(64) TraceSlotHeader {
    uint64_t magic;  // kTraceSlotMagic once prepared
    uint32_t rank;
    uint32_t incarnation;
    // Events written. The slot's process stores an event's fields, then count + 1 (release);
    // the coordinator loads it (acquire) and reads that many events.
    std::atomic<uint64_t> count;
    std::atomic<uint64_t> dropped;  // events that found the buffer full (relaxed: a tally read at the end)
};
static_assert(std::atomic<uint64_t>::is_always_lock_free);
static_assert(std::is_standard_layout_v<TraceSlotHeader> && std::is_trivially_destructible_v<TraceSlotHeader>);

class TraceSegment {
public:
    static size_t bytesFor(uint32_t ranks, uint64_t capacity);
    // Lays out the segment with every slot unprepared (the coordinator, once). Throws
    // std::invalid_argument on bad sizes.
    static void initialize(void* memory, size_t bytes, uint32_t ranks, uint64_t capacity);
    // Attaches to a segment made by initialize() for `ranks`; throws TransportError otherwise.
    TraceSegment(void* memory, size_t bytes, uint32_t ranks);

    uint64_t capacity() const { return capacity_; }
    // The coordinator, before starting the process of (rank, incarnation): empties its slot.
    void prepareSlot(uint32_t rank, uint32_t incarnation);
    // The slot of (rank, incarnation); nullptr when it was not prepared for that incarnation.
    TraceSlotHeader* slot(uint32_t rank, uint32_t incarnation) const;
    // The events a slot holds, as far as its writer has published them.
    std::span<const TraceEvent> events(const TraceSlotHeader& slot) const;

private:
    TraceEvent* eventsOf(const TraceSlotHeader& slot) const;
    friend class TraceRecorder;

    std::byte* base_;
    uint32_t ranks_;
    uint64_t capacity_;
    uint64_t stride_;
};

// A worker's side: appends to its own slot (or to nothing, when the run is not traced).
class TraceRecorder {
public:
    TraceRecorder() = default;
    TraceRecorder(const TraceSegment& segment, uint32_t rank, uint32_t incarnation);

    bool enabled() const { return slot_ != nullptr; }
    void record(TraceStep step, TraceTrack track, uint64_t frame, int64_t begin_ns, int64_t end_ns);

private:
    TraceSlotHeader* slot_ = nullptr;
    TraceEvent* events_ = nullptr;
    uint64_t capacity_ = 0;
};

}  // namespace tessera
