#pragma once
// The shared-memory block of the transport: barriers and the frame exchange's byte rings.
// A small, fixed, versioned layout of plain structs addressed by offsets (kExchangeVersion).
//
// Layout, every part 64-byte aligned:
//   ExchangeHeader                 sizes, the abort flag, the coordinator's barrier arrivals,
//                                  the futex words sleepers wait on
//   2 K slots                      slot (rank r, parity p) at slotOffset(r, p)
// A slot belongs to one incarnation of one rank (membership.h: incarnation i uses parity i % 2):
//   SlotHeader                     identity, barrier arrivals, heartbeat
//   consumed[K]                    bytes this process has read from ring s -> it, per sender s
//   produced[K]                    bytes this process has published into ring it -> r, per receiver r
//   ring data[K - 1]               ring_bytes each: ring it -> r's bytes, per receiver r != it
//                                  (r's index skips the slot's own rank)
// Ring s -> r is thus the data and `produced` of s's slot with the `consumed` of r's slot:
// each counter has exactly one writer, its own slot's process.
//
// Who writes what:
//   header sizes, slot identity    the coordinator: initialize(), and prepareSlot() before it
//                                  starts the slot's process (nobody reads the slot then)
//   abort_flag                     anybody, 0 -> 1 only (the run is over)
//   coordinator_arrival            the coordinator
//   wake words                     anybody (futex_wait.h): they only say "look again", so a
//                                  stale writer costs a spurious wake-up, never a wrong result
//   everything else in a slot      the slot's own process
// Every field read from the block is checked before use: another process wrote it.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "transport/membership.h"
#include "transport/transport_error.h"

namespace tessera {

inline constexpr size_t kCacheLine = 64;
inline constexpr uint64_t kExchangeMagic = 0x32474843584554ull;  // "TEXCHG2"
inline constexpr uint32_t kExchangeVersion = 2;
inline constexpr uint64_t kSlotMagic = 0x31544f4c53534554ull;    // "TESSLOT1"
inline constexpr uint32_t kSyncPoints = 3;                        // camera, render, display

struct alignas(kCacheLine) PaddedCounter {
    std::atomic<uint64_t> value;
};
struct alignas(kCacheLine) PaddedWord {
    std::atomic<uint32_t> value;
};
static_assert(std::atomic<uint64_t>::is_always_lock_free && sizeof(PaddedCounter) == kCacheLine);

struct ExchangeHeader {
    uint64_t magic;  // kExchangeMagic, stored last by initialize()
    uint32_t version;
    uint32_t ranks;        // K
    uint64_t ring_bytes;   // capacity of one ring
    uint64_t slot_bytes;   // distance between slots
    uint64_t total_bytes;  // bytesFor(K, ring_bytes)
    uint32_t timeout_ms;   // every wait's limit
    uint32_t reserved;

    alignas(kCacheLine) std::atomic<uint32_t> abort_flag;  // non-zero: the run is over
    PaddedCounter coordinator_arrival[kSyncPoints];         // the coordinator's last ticket per point
    PaddedWord barrier_wake[kSyncPoints];                   // bumped after every arrival at the point
    PaddedWord worker_wake[kMaxRanks];                      // bumped after progress on a ring of rank r's
};

struct SlotHeader {
    uint64_t magic;  // kSlotMagic once prepared
    uint32_t rank;
    uint32_t incarnation;
    PaddedCounter arrival[kSyncPoints];  // this process's last ticket per point
    PaddedCounter heartbeat;             // bumped while the process runs (the coordinator's hang detection)
};

static_assert(std::is_standard_layout_v<ExchangeHeader> && std::is_standard_layout_v<SlotHeader>);

// A process's view of the block. Cheap to copy; the block itself is the shared memory.
// Ring capacity per ordered pair for K = `workers` and tiles of `tile_bytes`: what regions
// actually send is a small part of a tile, and messages stream through rings smaller than
// themselves, so the rings stay small whatever the tiles (8 MiB a sender in all, 256 KiB to
// 2 MiB a ring, never more than a whole tile's message).
uint64_t ringBytesFor(uint32_t workers, uint64_t tile_bytes);

class ExchangeSegment {
public:
    // Bytes of the block for `ranks` workers with rings of `ring_bytes` (a multiple of 64).
    static size_t bytesFor(uint32_t ranks, uint64_t ring_bytes);
    // Lays out the block at `memory` (64-byte aligned, `bytes` >= bytesFor). The coordinator,
    // once, before any worker starts. Throws std::invalid_argument on bad sizes.
    static void initialize(void* memory, size_t bytes, uint32_t ranks, uint64_t ring_bytes,
                           std::chrono::milliseconds timeout);
    // Attaches to a block made by initialize(); throws TransportError if it is not one.
    ExchangeSegment(void* memory, size_t bytes);

    // Coordinator: zeroes slot (rank, incarnation % 2) and writes its identity, before the
    // incarnation's process starts and after the slot's previous process was reaped.
    void prepareSlot(uint32_t rank, uint32_t incarnation);

    ExchangeHeader& header() const { return *header_; }
    uint32_t ranks() const { return ranks_; }
    uint64_t ringBytes() const { return ring_bytes_; }
    std::chrono::milliseconds timeout() const { return std::chrono::milliseconds(header_->timeout_ms); }

    // The slot of `rank`'s incarnation; throws TransportError when the slot does not hold
    // that incarnation (not prepared, or another one's).
    SlotHeader& slot(uint32_t rank, uint32_t incarnation) const;
    PaddedCounter* consumed(uint32_t rank, uint32_t incarnation) const;  // [K]
    PaddedCounter* produced(uint32_t rank, uint32_t incarnation) const;  // [K]
    std::byte* ringData(uint32_t rank, uint32_t incarnation, uint32_t receiver) const;

private:
    std::byte* slotBase(uint32_t rank, uint32_t parity) const;

    ExchangeHeader* header_ = nullptr;
    uint32_t ranks_ = 0;
    uint64_t ring_bytes_ = 0;
    uint64_t slot_bytes_ = 0;
};

}  // namespace tessera
