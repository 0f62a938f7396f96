#pragma once
// The Transport over one shared-memory block (exchange_segment.h), for a worker or the
// coordinator.
//
// Barriers are flat: each participant stores its ticket ticketOf(epoch, frame) in its own
// arrival word (its slot's, or the coordinator's in the header) and waits until every other
// participant's word has reached it. Nobody writes anybody else's word, so a dead process
// cannot break a barrier for the survivors: the next membership simply stops waiting for it.
// The frame exchange streams each message through its pair's byte ring (byte_ring.h), every
// ring of the process pumped in one loop that sleeps on the process's wake word when no ring
// moves. Every wait sleeps in slices (futex_wait.h), bumps this process's heartbeat, checks
// the abort flag, the published epoch and the poll callback, and has a timeout.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "transport/byte_ring.h"
#include "transport/exchange_segment.h"
#include "transport/futex_wait.h"
#include "transport/transport.h"

namespace tessera {

class ShmTransport final : public Transport {
public:
    // Attaches to a block made by ExchangeSegment::initialize; throws TransportError if it is
    // not one. rank < K is a worker in incarnation `incarnation` (its slot prepared by the
    // coordinator); rank == K is the coordinator, which takes part in the Camera and Display
    // barriers only. `published_epoch` (the coordinator's word in shared memory; null for the
    // coordinator itself) is compared with the joined epoch during every wait. `poll` runs
    // between the sleeps of every wait and may throw to end it.
    ShmTransport(void* memory, size_t bytes, uint32_t rank, uint32_t incarnation,
                 const std::atomic<uint64_t>* published_epoch, std::function<void()> poll = {});
    ShmTransport(const ShmTransport&) = delete;
    ShmTransport& operator=(const ShmTransport&) = delete;

    uint32_t ranks() const { return segment_.ranks(); }
    uint32_t rank() const { return rank_; }
    bool isCoordinator() const { return rank_ == segment_.ranks(); }
    const Membership& membership() const { return membership_; }
    std::chrono::milliseconds timeout() const { return timeout_; }
    const ExchangeSegment& segment() const { return segment_; }

    void join(const Membership& membership) override;
    void barrier(SyncPoint point, uint64_t frame) override;
    ExchangeStats exchange(uint64_t frame, std::span<const PiecesTo> outgoing, const ImageRgba8& source,
                           const PixelRect& source_rect, TileTargets targets) override;
    void abort() override;

    // Whether anybody aborted the run: tells a wait that ended because of someone else's
    // failure from one that timed out on a hung partner.
    bool aborted() const { return segment_.header().abort_flag.load(std::memory_order_acquire) != 0; }
    // Says "still running" to the coordinator's hang detection (every wait does it too).
    void beat();
    // Waits, as every wait here does (slices, heartbeat, abort flag, poll, timeout), until
    // ready() holds; sleeps on this process's wake word, which the coordinator rings whenever
    // it publishes. Throws SyncError on timeout or abort.
    void waitFor(const std::function<bool()>& ready, const std::string& what);
    // Coordinator: wakes every sleeping process, so that it notices a new epoch or the abort
    // flag now rather than at the end of its sleep slice.
    void wakeEveryone();
    // The coordinator's view of a member's heartbeat; throws StaleView for a slot that does
    // not hold `incarnation`.
    uint64_t heartbeatOf(uint32_t rank, uint32_t incarnation) const;

private:
    std::atomic<uint64_t>& arrivalOf(uint32_t rank, SyncPoint point) const;
    void checkEpoch() const;
    [[noreturn]] void failWait(WaitResult result, const std::string& what) const;
    std::string who() const;

    ExchangeSegment segment_;
    uint32_t rank_;
    uint32_t incarnation_;
    const std::atomic<uint64_t>* published_epoch_;
    std::chrono::milliseconds timeout_;
    WaitContext context_;
    Membership membership_;
    bool joined_ = false;
    SlotHeader* own_ = nullptr;  // a worker's own slot
    // Per peer, this epoch's ring ends (workers only).
    std::vector<ByteRingWriter> writers_;
    std::vector<ByteRingReader> readers_;
    std::vector<PieceEncoder> encoders_;
    std::vector<PieceDecoder> decoders_;
};

}  // namespace tessera
