#pragma once
// A single-producer single-consumer ring of fixed-size slots in shared memory: one per
// (sender, receiver) pair of workers carries the frame-exchange pieces (ALGORITHMS.md
// section 2). Two slots or more, so that frame f+1 can be written while f is read.
//
// Layout at `memory` (64-byte aligned), fixed by initialize():
//   RingHeader                       the indices and futex words below
//   slot_count x [SlotHeader | slot_bytes of payload], each 64-byte aligned
// head and tail count messages since initialize() and never wrap (64 bits); the slot of
// message n is n % slot_count. A slot is the producer's from beginWrite() to commitWrite()
// and the consumer's from beginRead() to endRead(); nobody else touches it meanwhile.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <type_traits>

#include "transport/futex_wait.h"
#include "transport/transport_error.h"

namespace tessera {

inline constexpr size_t kCacheLine = 64;

struct RingHeader {
    // Written once by initialize(), before either side attaches; read-only afterwards.
    uint64_t magic;
    uint32_t slot_count;
    uint32_t reserved;
    uint64_t slot_bytes;   // payload capacity of one slot
    uint64_t slot_stride;  // distance between slots, SlotHeader included

    // Producer's line. head: messages published; written by the producer only.
    alignas(kCacheLine) std::atomic<uint64_t> head;
    std::atomic<uint32_t> data_available;  // futex word: the producer bumps it after each commit

    // Consumer's line. tail: messages released; written by the consumer only.
    alignas(kCacheLine) std::atomic<uint64_t> tail;
    std::atomic<uint32_t> space_available;  // futex word: the consumer bumps it after each read
};

// At the start of every slot; written by the producer before it publishes head.
struct alignas(kCacheLine) SlotHeader {
    uint64_t bytes;  // committed payload size
};

static_assert(std::is_standard_layout_v<RingHeader> && std::atomic<uint64_t>::is_always_lock_free);

// A process's handle on a ring; the ring itself is the shared memory. One process is the
// producer, one the consumer; each calls only its own side's functions.
class RingBuffer {
public:
    // Bytes a ring of `slots` slots of `slot_bytes` payload takes (a multiple of 64).
    static size_t bytesFor(uint32_t slots, size_t slot_bytes);
    // Lays out an empty ring in bytesFor(slots, slot_bytes) bytes at `memory` (64-byte
    // aligned). Once, before producer or consumer attach. slots >= 2, slot_bytes >= 1.
    static void initialize(void* memory, uint32_t slots, size_t slot_bytes);

    // Attaches to a ring made by initialize(); throws TransportError if `memory` does not
    // hold one (magic, slot count, sizes). `label` names it in errors ("ring 0->2").
    explicit RingBuffer(void* memory, std::string label = "ring buffer");

    uint32_t slotCount() const { return header_->slot_count; }
    size_t slotBytes() const { return size_t(header_->slot_bytes); }

    // Producer: waits while the ring is full and returns the free slot (slotBytes() long).
    // Throws SyncError when `timeout` passes or the run is aborted; poll exceptions propagate.
    std::span<std::byte> beginWrite(std::chrono::milliseconds timeout, const WaitContext& context);
    // Producer: publishes the slot from beginWrite() with its first `bytes` bytes (<= slotBytes()).
    void commitWrite(size_t bytes);

    // Consumer: waits while the ring is empty and returns the oldest message. Throws
    // SyncError as beginWrite() does, TransportError if the message's size is corrupt.
    std::span<const std::byte> beginRead(std::chrono::milliseconds timeout, const WaitContext& context);
    // Consumer: gives the slot from beginRead() back to the producer.
    void endRead();

    // Wakes both sides' sleeps so that they look at their abort flag now (see abort()).
    void wakeWaiters();

private:
    std::byte* slot(uint64_t index) const;
    [[noreturn]] void failWait(WaitResult result, std::chrono::milliseconds timeout, const char* what) const;

    RingHeader* header_;
    std::string label_;
    bool writing_ = false;  // this process holds the producer's slot
    bool reading_ = false;  // this process holds the consumer's slot
};

}  // namespace tessera
