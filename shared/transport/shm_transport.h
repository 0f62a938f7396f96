#pragma once
// The Transport over one shared-memory block (a SharedSegment the coordinator creates).
//
// Layout, protocol version kShmTransportVersion; every part 64-byte aligned:
//   ShmTransportHeader              sizes, the abort flag, the three barriers
//   K*(K-1) rings                   ring s*(K-1) + (r < s ? r : r-1) carries s -> r
// Each ring is a RingBuffer of 2 slots; a slot holds one PieceHeader and up to
// max_piece_width * max_piece_height RGBA8 pixels, rows packed, top row first.
//
// Who writes what:
//   header sizes, barrier set-up, ring set-up   initialize(), by the coordinator, once,
//                                               before any worker attaches; read-only after
//   abort_flag                                  abort(), by anybody, any time (0 -> 1 only)
//   barriers                                    their participants, through wait()
//   ring s -> r                                 worker s produces, worker r consumes
// Everything read from the block is checked before use: another process wrote it.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <type_traits>
#include <vector>

#include "transport/ring_buffer.h"
#include "transport/shared_barrier.h"
#include "transport/transport.h"

namespace tessera {

inline constexpr uint64_t kShmTransportMagic = 0x31544d4853534554;  // "TESSHMT1"
inline constexpr uint32_t kShmTransportVersion = 1;
inline constexpr uint32_t kShmMaxWorkers = 64;

struct alignas(kCacheLine) PaddedBarrier {
    SharedBarrier barrier;  // one cache line each: they are hit at different times
};

struct ShmTransportHeader {
    uint64_t magic;  // kShmTransportMagic, stored last by initialize()
    uint32_t version;
    uint32_t workers;  // K
    uint32_t max_piece_width;
    uint32_t max_piece_height;
    uint64_t total_bytes;  // bytesFor(K, max_piece_width, max_piece_height)
    uint64_t slot_bytes;   // sizeof(PieceHeader) + max_piece_width * max_piece_height * 4
    uint32_t timeout_ms;   // every wait's limit
    uint32_t reserved;

    alignas(kCacheLine) std::atomic<uint32_t> abort_flag;  // non-zero: the run is over
    PaddedBarrier barriers[3];                              // indexed by SyncPoint
};

// At the start of every message, then width * height * 4 bytes of pixels.
struct alignas(kCacheLine) PieceHeader {
    uint64_t frame;
    uint32_t sender;
    uint32_t x, y, width, height;  // full-screen pixels; all 0 for an empty piece
    uint64_t pixel_bytes;          // width * height * 4
};

static_assert(std::is_standard_layout_v<ShmTransportHeader> && sizeof(ShmTransportHeader) % kCacheLine == 0);
static_assert(sizeof(PieceHeader) == kCacheLine);

// One process's end; used by one thread at a time.
class ShmTransport final : public Transport {
public:
    // Bytes of the block for `workers` workers exchanging pieces of at most
    // max_piece_width x max_piece_height pixels (a tile).
    static size_t bytesFor(uint32_t workers, uint32_t max_piece_width, uint32_t max_piece_height);
    // Lays the block out at `memory` (64-byte aligned, `bytes` >= bytesFor(...)): barriers for
    // K+1 (camera, display) and K (render) participants, empty rings. The coordinator calls
    // it once before starting the workers. Throws std::invalid_argument on bad sizes.
    static void initialize(void* memory, size_t bytes, uint32_t workers, uint32_t max_piece_width,
                           uint32_t max_piece_height, std::chrono::milliseconds timeout);

    // Attaches to a block made by initialize(); throws TransportError if it is not one
    // (magic, version, sizes). rank < K is a worker; rank == K is the coordinator, which may
    // only call barrier(Camera / Display) and abort(). `poll` runs between the sleeps of
    // every wait and may throw to end it (the coordinator checks its workers are alive,
    // a worker its coordinator).
    ShmTransport(void* memory, size_t bytes, uint32_t rank, std::function<void()> poll = {});
    ShmTransport(const ShmTransport&) = delete;
    ShmTransport& operator=(const ShmTransport&) = delete;

    uint32_t workerCount() const override { return workers_; }
    uint32_t rank() const { return rank_; }
    bool isCoordinator() const { return rank_ == workers_; }
    std::chrono::milliseconds timeout() const { return timeout_; }

    void barrier(SyncPoint point) override;
    // Copies the rect's rows from `source` straight into the ring's slot.
    void sendPiece(uint32_t receiver, uint64_t frame, const PixelRect& rect, const ImageRgba8& source,
                   const PixelRect& source_rect) override;
    // Pastes the rows straight from the slot into `target`. A piece of the wrong frame is
    // left in the ring (the run is over anyway).
    PixelRect receivePiece(uint32_t sender, uint64_t frame, ImageRgba8& target, const PixelRect& target_rect) override;
    void abort() override;
    // Whether anybody aborted the run: tells a wait that ended because of someone else's
    // failure from one that timed out on a hung partner.
    bool aborted() const { return header_->abort_flag.load(std::memory_order_acquire) != 0; }

private:
    RingBuffer& ring(uint32_t sender, uint32_t receiver);
    std::string who() const;

    ShmTransportHeader* header_;
    uint32_t rank_;
    uint32_t workers_;
    std::chrono::milliseconds timeout_;
    size_t max_piece_pixels_;
    WaitContext context_;
    std::vector<RingBuffer> rings_;  // all K*(K-1), so that abort() can wake every one
};

}  // namespace tessera
