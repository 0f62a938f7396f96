#include "transport/shm_transport.h"

#include <cassert>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace tessera {

const char* syncPointName(SyncPoint point)
{
    switch (point) {
    case SyncPoint::Camera: return "camera";
    case SyncPoint::Render: return "render";
    case SyncPoint::Display: return "display";
    }
    return "?";
}

namespace {

// Bumps a futex word and wakes its sleepers. release: a sleeper that reads the new value
// (acquire, futex_wait.h) sees what was published before.
void ring(std::atomic<uint32_t>& word)
{
    word.fetch_add(1, std::memory_order_release);
    wakeAll(word);
}

}  // namespace

ShmTransport::ShmTransport(void* memory, size_t bytes, uint32_t rank, uint32_t incarnation,
                           const std::atomic<uint64_t>* published_epoch, std::function<void()> poll)
    : segment_(memory, bytes), rank_(rank), incarnation_(incarnation), published_epoch_(published_epoch),
      timeout_(segment_.timeout())
{
    if (rank > segment_.ranks())
        throw TransportError(fmt::format("shm transport: rank {} of {} workers and a coordinator", rank, segment_.ranks()));
    if (!isCoordinator()) own_ = &segment_.slot(rank, incarnation);
    context_.abort_flag = &segment_.header().abort_flag;
    context_.poll = [this, poll = std::move(poll)] {
        beat();
        if (poll) poll();
    };
    spdlog::debug("{}: attached to the exchange ({} workers, rings of {} KiB, timeout {} ms)", who(), segment_.ranks(),
                  segment_.ringBytes() >> 10, timeout_.count());
}

std::string ShmTransport::who() const
{
    return isCoordinator() ? std::string("coordinator") : fmt::format("worker {}", rank_);
}

void ShmTransport::beat()
{
    // relaxed: a counter the coordinator only compares with its last reading.
    if (own_) own_->heartbeat.value.fetch_add(1, std::memory_order_relaxed);
}

uint64_t ShmTransport::heartbeatOf(uint32_t rank, uint32_t incarnation) const
{
    return segment_.slot(rank, incarnation).heartbeat.value.load(std::memory_order_relaxed);
}

void ShmTransport::waitFor(const std::function<bool()>& ready, const std::string& what)
{
    uint32_t word = isCoordinator() ? 0 : rank_;
    WaitResult result = waitUntil(segment_.header().worker_wake[word].value, ready, timeout_, context_);
    if (result != WaitResult::Ok) failWait(result, what);
}

void ShmTransport::wakeEveryone()
{
    ExchangeHeader& h = segment_.header();
    for (PaddedWord& w : h.barrier_wake) ring(w.value);
    for (uint32_t r = 0; r < segment_.ranks(); ++r) ring(h.worker_wake[r].value);
}

void ShmTransport::checkEpoch() const
{
    if (!published_epoch_) return;
    // acquire: pairs with the coordinator's release when it publishes a membership.
    uint64_t epoch = published_epoch_->load(std::memory_order_acquire);
    if (epoch != membership_.epoch)
        throw MembershipChanged(fmt::format("{}: the membership moved from epoch {} to {}", who(), membership_.epoch, epoch));
}

void ShmTransport::join(const Membership& membership)
{
    if (membership.ranks != segment_.ranks())
        throw TransportError(fmt::format("{}: a membership of {} ranks for an exchange of {}", who(), membership.ranks,
                                         segment_.ranks()));
    if (!isCoordinator() && (!membership.isLive(rank_) || membership.incarnation[rank_] != incarnation_))
        throw StaleView(fmt::format("{}: incarnation {} is not a member of epoch {}", who(), incarnation_, membership.epoch));
    membership_ = membership;
    joined_ = true;
    writers_.clear();
    readers_.clear();
    if (isCoordinator()) return;
    const uint32_t k = segment_.ranks();
    PaddedCounter* produced = segment_.produced(rank_, incarnation_);
    PaddedCounter* consumed = segment_.consumed(rank_, incarnation_);
    // relaxed: nobody reads our ends until the epoch's first barrier, whose release orders these.
    for (uint32_t r = 0; r < k; ++r) {
        produced[r].value.store(0, std::memory_order_relaxed);
        consumed[r].value.store(0, std::memory_order_relaxed);
    }
    writers_.resize(k);
    readers_.resize(k);
    encoders_.resize(k);
    decoders_.resize(k);
    for (uint32_t p = 0; p < k; ++p) {
        if (p == rank_ || !membership.isLive(p)) continue;
        uint32_t peer = membership.incarnation[p];
        writers_[p] = ByteRingWriter(segment_.ringData(rank_, incarnation_, p), segment_.ringBytes(), &produced[p].value,
                                     &segment_.consumed(p, peer)[rank_].value);
        readers_[p] = ByteRingReader(segment_.ringData(p, peer, rank_), segment_.ringBytes(),
                                     &segment_.produced(p, peer)[rank_].value, &consumed[p].value);
    }
}

std::atomic<uint64_t>& ShmTransport::arrivalOf(uint32_t rank, SyncPoint point) const
{
    if (rank == segment_.ranks()) return segment_.header().coordinator_arrival[uint32_t(point)].value;
    return segment_.slot(rank, membership_.incarnation[rank]).arrival[uint32_t(point)].value;
}

void ShmTransport::failWait(WaitResult result, const std::string& what) const
{
    if (result == WaitResult::Aborted) throw SyncError(fmt::format("{}: aborted while waiting for {}", who(), what));
    throw SyncError(fmt::format("{}: timed out after {} ms waiting for {}", who(), timeout_.count(), what));
}

void ShmTransport::barrier(SyncPoint point, uint64_t frame)
{
    if (!joined_) throw std::logic_error("shm transport: barrier before join");
    if (isCoordinator() && point == SyncPoint::Render)
        throw std::invalid_argument("shm transport: the coordinator takes no part in the render barrier");
    if (frame > kMaxTicketFrame || membership_.epoch > kMaxTicketEpoch)
        throw std::invalid_argument(fmt::format("shm transport: frame {} of epoch {} has no ticket", frame, membership_.epoch));
    const uint64_t ticket = ticketOf(membership_.epoch, frame);
    checkEpoch();
    // SYNC POINT release on our arrival word: pairs with the acquire below in every other
    // participant; what we wrote before arriving is visible to them once they pass.
    arrivalOf(rank_, point).store(ticket, std::memory_order_release);
    std::atomic<uint32_t>& word = segment_.header().barrier_wake[uint32_t(point)].value;
    ring(word);
    const bool with_coordinator = point != SyncPoint::Render;
    auto everyone_arrived = [&] {
        for (uint32_t r = 0; r < membership_.ranks; ++r)
            // SYNC POINT acquire: pairs with the other participant's release above. A later
            // ticket counts too: a fast participant may already be at its next frame.
            if (r != rank_ && membership_.isLive(r) && arrivalOf(r, point).load(std::memory_order_acquire) < ticket)
                return false;
        return !with_coordinator || isCoordinator() ||
               arrivalOf(segment_.ranks(), point).load(std::memory_order_acquire) >= ticket;
    };
    // The epoch is checked after the arrivals: a participant already in the next epoch has a
    // larger ticket, so the arrivals alone could pass a barrier of an abandoned epoch.
    WaitResult result = waitUntil(word, [&] {
        bool ready = everyone_arrived();
        checkEpoch();
        return ready;
    }, timeout_, context_);
    if (result != WaitResult::Ok) failWait(result, fmt::format("the {} barrier of frame {}", syncPointName(point), frame));
}

ExchangeStats ShmTransport::exchange(uint64_t frame, std::span<const PiecesTo> outgoing, const ImageRgba8& source,
                                     const PixelRect& source_rect, TileTargets targets)
{
    if (!joined_ || isCoordinator()) throw std::logic_error("shm transport: exchange before join, or by the coordinator");
    const uint64_t ticket = ticketOf(membership_.epoch, frame);
    const uint32_t k = segment_.ranks();
    // Exactly one message to every other live worker.
    std::vector<uint8_t> sending(k, 0);
    for (const PiecesTo& to : outgoing) {
        if (to.receiver >= k || to.receiver == rank_ || !membership_.isLive(to.receiver) || sending[to.receiver])
            throw std::invalid_argument(fmt::format("{}: cannot send frame {}'s message to worker {}", who(), frame, to.receiver));
        sending[to.receiver] = 1;
        encoders_[to.receiver].start(ticket, rank_, to.rects, source, source_rect);
    }
    ExchangeStats stats;
    std::vector<uint32_t> peers;
    for (uint32_t p = 0; p < k; ++p) {
        if (p == rank_ || !membership_.isLive(p)) continue;
        if (!sending[p]) throw std::invalid_argument(fmt::format("{}: no message for worker {} in frame {}", who(), p, frame));
        peers.push_back(p);
        decoders_[p].start(ticket, p, targets);
        stats.bytes_sent += encoders_[p].pixelBytes();
    }

    std::atomic<uint32_t>& own_word = segment_.header().worker_wake[rank_].value;
    auto can_move = [&] {
        for (uint32_t p : peers)
            if ((!encoders_[p].done() && !writers_[p].writable().empty()) || (!decoders_[p].done() && !readers_[p].readable().empty()))
                return true;
        return false;
    };
    try {
        for (;;) {
            bool moved = false, done = true;
            for (uint32_t p : peers) {
                size_t n = encoders_[p].done() ? 0 : encoders_[p].pump(writers_[p]);
                n += decoders_[p].done() ? 0 : decoders_[p].pump(readers_[p]);
                // The peer may sleep on bytes we wrote or on room we made.
                if (n > 0) ring(segment_.header().worker_wake[p].value);
                moved |= n > 0;
                done &= encoders_[p].done() && decoders_[p].done();
            }
            if (done) break;
            if (moved) continue;
            WaitResult result = waitUntil(own_word, [&] {
                bool ready = can_move();
                checkEpoch();
                return ready;
            }, timeout_, context_);
            if (result != WaitResult::Ok) failWait(result, fmt::format("the pieces of frame {}", frame));
        }
    } catch (const MembershipChanged&) {
        throw;
    } catch (const TransportError&) {
        checkEpoch();  // what looked malformed may be a peer of an epoch that is over
        throw;
    }
    for (uint32_t p : peers) stats.bytes_received += decoders_[p].pixelBytes();
    return stats;
}

void ShmTransport::abort()
{
    // release: pairs with the acquire in isAborted() (futex_wait.h).
    segment_.header().abort_flag.store(1, std::memory_order_release);
    wakeEveryone();
}

}  // namespace tessera
