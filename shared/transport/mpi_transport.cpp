#include "transport/mpi_transport.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>
#include <thread>

#include <fmt/format.h>

#include "transport/mpi_check.h"
#include "transport/mpi_segment_share.h"

#include "transport/piece_stream.h"

namespace tessera {

namespace {

// Message tags: one per sync point, the exchange, and an abort that any wait notices.
constexpr int kBarrierTag = 1;  // + SyncPoint
constexpr int kExchangeTag = 10;
constexpr int kAbortTag = 20;

int barrierTag(SyncPoint point) { return kBarrierTag + int(point); }

// Spin this many idle turns before sleeping, then sleep this long a turn: a partner is
// usually microseconds away, and a long spin would take the core it needs.
constexpr uint32_t kSpinTurns = 64;
constexpr std::chrono::microseconds kIdleSleep{200};

}  // namespace

struct MpiTransport::Send {
    int tag = 0;
    uint64_t ticket = 0;  // of the frame an exchange message belongs to
    std::vector<std::byte> bytes;  // alive until the send completes
    MPI_Request request = MPI_REQUEST_NULL;
};

struct MpiTransport::Receive {
    uint32_t sender = 0;
    std::vector<std::byte> bytes;  // alive until the receive completes, even past the call that posted it
    MPI_Request request = MPI_REQUEST_NULL;
};

MpiTransport::MpiTransport(MPI_Comm comm, uint32_t ranks, uint32_t rank, std::chrono::milliseconds timeout,
                           std::function<uint64_t()> published_epoch, std::function<void()> poll, MPI_Comm node)
    : comm_(comm), ranks_(ranks), rank_(rank), timeout_(timeout), published_epoch_(std::move(published_epoch)), poll_(std::move(poll))
{
    int size = 0;
    checkMpi(MPI_Comm_size(comm, &size), "MPI_Comm_size");
    if (ranks == 0 || ranks > kMaxRanks || uint64_t(size) != uint64_t(ranks) + 1)
        throw TransportError(fmt::format("MPI transport: {} processes for {} workers and a coordinator", size, ranks));
    if (rank > ranks) throw std::invalid_argument("MpiTransport: rank out of range");
    // Errors come back as codes, which checkMpi() turns into exceptions, instead of aborting the job.
    checkMpi(MPI_Comm_set_errhandler(comm, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
    for (auto& a : arrived_) a.assign(ranks + 1, 0);
    // Each process's machine, named by the lowest world rank on it, known to everyone.
    int world_rank = 0;
    checkMpi(MPI_Comm_rank(comm, &world_rank), "MPI_Comm_rank");
    MPI_Comm machine = node == MPI_COMM_NULL ? nodeCommunicator(comm) : node;
    int lowest = world_rank;
    checkMpi(MPI_Allreduce(&world_rank, &lowest, 1, MPI_INT, MPI_MIN, machine), "MPI_Allreduce");
    if (node == MPI_COMM_NULL) checkMpi(MPI_Comm_free(&machine), "MPI_Comm_free");
    machine_of_.assign(size_t(size), 0);
    checkMpi(MPI_Allgather(&lowest, 1, MPI_INT, machine_of_.data(), 1, MPI_INT, comm), "MPI_Allgather");
}

MpiTransport::~MpiTransport()
{
    // Sends still in flight (to a partner that left) are cancelled, not waited for.
    for (const std::unique_ptr<Send>& s : sends_) {
        if (s->request == MPI_REQUEST_NULL) continue;
        MPI_Cancel(&s->request);
        MPI_Request_free(&s->request);
    }
    for (const std::unique_ptr<Receive>& r : receives_) {
        if (r->request == MPI_REQUEST_NULL) continue;
        MPI_Cancel(&r->request);
        MPI_Request_free(&r->request);
    }
}

std::string MpiTransport::who() const { return isCoordinator() ? "the coordinator" : fmt::format("worker {}", rank_); }

void MpiTransport::useMachineRings(void* memory, size_t bytes)
{
    if (isCoordinator()) throw std::logic_error("MpiTransport::useMachineRings: the coordinator exchanges nothing");
    ExchangeSegment segment(memory, bytes);
    if (segment.ranks() != ranks_)
        throw TransportError(fmt::format("{}: a machine exchange block for {} workers, not {}", who(), segment.ranks(), ranks_));
    segment.slot(rank_, 0);  // throws when it was not prepared for this worker
    rings_ = segment;
}

void MpiTransport::join(const Membership& membership)
{
    if (membership.ranks != ranks_) throw std::invalid_argument("MpiTransport::join: a membership of another size");
    membership_ = membership;
    if (!rings_ || isCoordinator()) return;
    // This worker's ends of its rings, reset: nobody touches them until the epoch's first
    // barrier (its messages order these stores, and the fence makes them visible first).
    PaddedCounter* produced = rings_->produced(rank_, 0);
    PaddedCounter* consumed = rings_->consumed(rank_, 0);
    for (uint32_t r = 0; r < ranks_; ++r) {
        produced[r].value.store(0, std::memory_order_relaxed);
        consumed[r].value.store(0, std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_seq_cst);
    writers_.assign(ranks_, {});
    readers_.assign(ranks_, {});
    encoders_.assign(ranks_, {});
    decoders_.assign(ranks_, {});
    for (uint32_t p = 0; p < ranks_; ++p) {
        if (p == rank_ || !membership.isLive(p) || !ringPeer(p)) continue;
        writers_[p] = ByteRingWriter(rings_->ringData(rank_, 0, p), rings_->ringBytes(), &produced[p].value,
                                     &rings_->consumed(p, 0)[rank_].value);
        readers_[p] = ByteRingReader(rings_->ringData(p, 0, rank_), rings_->ringBytes(), &rings_->produced(p, 0)[rank_].value,
                                     &consumed[p].value);
    }
}

void MpiTransport::post(int to, int tag, std::vector<std::byte> bytes, uint64_t ticket)
{
    if (bytes.size() > size_t(std::numeric_limits<int>::max()))
        throw TransportError(fmt::format("{}: a message of {} bytes is over MPI's 2 GiB", who(), bytes.size()));
    auto send = std::make_unique<Send>();
    send->tag = tag;
    send->ticket = ticket;
    send->bytes = std::move(bytes);
    checkMpi(MPI_Isend(send->bytes.data(), int(send->bytes.size()), MPI_BYTE, to, tag, comm_, &send->request), "MPI_Isend");
    sends_.push_back(std::move(send));
}

void MpiTransport::testSends()
{
    for (std::unique_ptr<Send>& s : sends_) {
        int done = 0;
        checkMpi(MPI_Test(&s->request, &done, MPI_STATUS_IGNORE), "MPI_Test");
    }
    std::erase_if(sends_, [](const std::unique_ptr<Send>& s) { return s->request == MPI_REQUEST_NULL; });
}

bool MpiTransport::aborted()
{
    if (aborted_) return true;
    int flag = 0;
    MPI_Status status;
    checkMpi(MPI_Iprobe(MPI_ANY_SOURCE, kAbortTag, comm_, &flag, &status), "MPI_Iprobe");
    if (flag) aborted_ = true;  // left unreceived: every later wait sees it too
    return aborted_;
}

void MpiTransport::waitTurn(const std::chrono::steady_clock::time_point& deadline, const std::string& what, bool& idle)
{
    testSends();
    if (aborted()) throw SyncError(fmt::format("{}: {}: the run was aborted", who(), what));
    if (published_epoch_ && published_epoch_() != membership_.epoch)
        throw MembershipChanged(fmt::format("{}: {}: the membership changed", who(), what));
    if (poll_) poll_();
    if (!idle) {
        idle_turns_ = 0;
        return;
    }
    if (std::chrono::steady_clock::now() >= deadline)
        throw SyncError(fmt::format("{}: timed out after {} ms {}", who(), timeout_.count(), what));
    if (++idle_turns_ < kSpinTurns) std::this_thread::yield();
    else std::this_thread::sleep_for(kIdleSleep);
}

void MpiTransport::barrier(SyncPoint point, uint64_t frame)
{
    if (point == SyncPoint::Render && isCoordinator()) throw std::invalid_argument("the coordinator has no render barrier");
    if (!isCoordinator() && !membership_.isLive(rank_)) throw std::invalid_argument("MpiTransport::barrier: not a member");
    const uint64_t ticket = ticketOf(membership_.epoch, frame);
    const bool with_coordinator = point != SyncPoint::Render;
    auto takes_part = [&](uint32_t p) { return p == ranks_ ? with_coordinator : membership_.isLive(p); };
    const int tag = barrierTag(point);
    for (uint32_t p = 0; p <= ranks_; ++p) {
        if (p == rank_ || !takes_part(p)) continue;
        std::vector<std::byte> bytes(sizeof ticket);
        std::memcpy(bytes.data(), &ticket, sizeof ticket);
        post(mpiRankOf(p), tag, std::move(bytes));
    }
    std::vector<uint64_t>& arrived = arrived_[size_t(point)];
    auto everyone = [&] {
        for (uint32_t p = 0; p <= ranks_; ++p)
            if (p != rank_ && takes_part(p) && arrived[p] < ticket) return false;
        return true;
    };
    const std::string what = fmt::format("at the {} barrier of frame {}", syncPointName(point), frame);
    const auto deadline = std::chrono::steady_clock::now() + timeout_;
    while (!everyone()) {
        int flag = 0;
        MPI_Status status;
        checkMpi(MPI_Iprobe(MPI_ANY_SOURCE, tag, comm_, &flag, &status), "MPI_Iprobe");
        if (flag) {
            uint64_t got = 0;
            int count = 0;
            checkMpi(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
            if (count != int(sizeof got)) throw TransportError(fmt::format("{}: a barrier message of {} bytes", who(), count));
            checkMpi(MPI_Recv(&got, int(sizeof got), MPI_BYTE, status.MPI_SOURCE, tag, comm_, MPI_STATUS_IGNORE), "MPI_Recv");
            // Tickets only grow; an older one is from an abandoned frame.
            uint64_t& latest = arrived[participantOf(status.MPI_SOURCE)];
            latest = std::max(latest, got);
        }
        bool idle = !flag;
        waitTurn(deadline, what, idle);
    }
}

ExchangeStats MpiTransport::exchange(uint64_t frame, std::span<const PiecesTo> outgoing, const ImageRgba8& source,
                                     const PixelRect& source_rect, TileTargets targets)
{
    if (isCoordinator()) throw std::invalid_argument("the coordinator takes no part in the exchange");
    const uint64_t ticket = ticketOf(membership_.epoch, frame);
    ExchangeStats stats;
    // Every other live worker gets exactly one message, as the interface promises.
    std::vector<bool> sent(ranks_, false);
    for (const PiecesTo& to : outgoing) {
        if (to.receiver >= ranks_ || to.receiver == rank_ || !membership_.isLive(to.receiver) || sent[to.receiver])
            throw std::invalid_argument(fmt::format("MpiTransport::exchange: a message to worker {}", to.receiver));
        sent[to.receiver] = true;
        if (ringPeer(to.receiver)) {
            encoders_[to.receiver].start(ticket, rank_, to.rects, source, source_rect);
            stats.bytes_sent += encoders_[to.receiver].pixelBytes();
            continue;
        }
        PieceEncoder encoder;
        encoder.start(ticket, rank_, to.rects, source, source_rect);
        std::vector<std::byte> bytes(size_t(encoder.totalBytes()));
        encoder.fill(bytes);
        stats.bytes_sent += encoder.pixelBytes();
        if (!sameMachine(to.receiver)) stats.bytes_sent_between_nodes += encoder.pixelBytes();
        post(mpiRankOf(to.receiver), kExchangeTag, std::move(bytes), ticket);
    }
    std::vector<uint32_t> expected, ring_peers;
    for (uint32_t p = 0; p < ranks_; ++p) {
        if (p == rank_ || !membership_.isLive(p)) continue;
        if (!sent[p]) throw std::invalid_argument(fmt::format("MpiTransport::exchange: no message to worker {}", p));
        if (ringPeer(p)) {
            decoders_[p].start(ticket, p, targets);
            ring_peers.push_back(p);
        } else {
            expected.push_back(p);
        }
    }
    // One turn of the rings: every ring peer's message out and in as far as the rings allow.
    auto pumpRings = [&](bool& moved) {
        bool all_done = true;
        for (uint32_t p : ring_peers) {
            const bool was_done = decoders_[p].done();
            size_t n = encoders_[p].done() ? 0 : encoders_[p].pump(writers_[p]);
            n += was_done ? 0 : decoders_[p].pump(readers_[p]);
            moved |= n > 0;
            if (!was_done && decoders_[p].done()) stats.bytes_received += decoders_[p].pixelBytes();
            all_done &= encoders_[p].done() && decoders_[p].done();
        }
        return all_done;
    };

    std::vector<bool> received(ranks_, false);
    size_t done = 0;
    const std::string what = fmt::format("in the exchange of frame {}", frame);
    const auto deadline = std::chrono::steady_clock::now() + timeout_;
    // This frame's sends only: one of an abandoned frame to a worker that died never completes.
    auto sending = [&] {
        return std::any_of(sends_.begin(), sends_.end(),
                           [&](const std::unique_ptr<Send>& s) { return s->tag == kExchangeTag && s->ticket == ticket; });
    };
    bool rings_done = ring_peers.empty();
    while (done < expected.size() || sending() || !rings_done) {
        bool moved = false;
        if (!rings_done) rings_done = pumpRings(moved);
        int flag = 0;
        MPI_Message message;
        MPI_Status status;
        checkMpi(MPI_Improbe(MPI_ANY_SOURCE, kExchangeTag, comm_, &flag, &message, &status), "MPI_Improbe");
        if (flag) {
            moved = true;
            int count = 0;
            checkMpi(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
            auto r = std::make_unique<Receive>();
            r->sender = participantOf(status.MPI_SOURCE);
            r->bytes.resize(size_t(std::max(count, 0)));
            checkMpi(MPI_Imrecv(r->bytes.data(), count, MPI_BYTE, &message, &r->request), "MPI_Imrecv");
            receives_.push_back(std::move(r));
        }
        for (std::unique_ptr<Receive>& pending : receives_) {
            Receive& r = *pending;
            if (r.request == MPI_REQUEST_NULL) continue;
            int complete = 0;
            checkMpi(MPI_Test(&r.request, &complete, MPI_STATUS_IGNORE), "MPI_Test");
            if (!complete) continue;
            moved = true;
            PieceHeader header;
            if (r.bytes.size() < sizeof header)
                throw TransportError(fmt::format("{}: a message of {} bytes from worker {}", who(), r.bytes.size(), r.sender));
            std::memcpy(&header, r.bytes.data(), sizeof header);
            if (header.ticket < ticket) {  // from a frame abandoned when the membership changed
                r.bytes.clear();
                continue;
            }
            if (r.sender >= ranks_ || !membership_.isLive(r.sender) || r.sender == rank_ || received[r.sender])
                throw TransportError(fmt::format("{}: an unexpected message from worker {} in frame {}", who(), r.sender, frame));
            PieceDecoder decoder;
            decoder.start(ticket, r.sender, targets);
            if (decoder.drain(r.bytes) != r.bytes.size() || !decoder.done())
                throw TransportError(fmt::format("{}: the message from worker {} is not one whole piece message", who(), r.sender));
            stats.bytes_received += decoder.pixelBytes();
            received[r.sender] = true;
            ++done;
            r.bytes.clear();
        }
        std::erase_if(receives_, [](const std::unique_ptr<Receive>& r) { return r->request == MPI_REQUEST_NULL; });
        bool idle = !moved;
        waitTurn(deadline, what, idle);
    }
    return stats;
}

void MpiTransport::abort()
{
    aborted_ = true;
    int size = 0;
    checkMpi(MPI_Comm_size(comm_, &size), "MPI_Comm_size");
    const int self = mpiRankOf(rank_);
    for (int to = 0; to < size; ++to)
        if (to != self) post(to, kAbortTag, std::vector<std::byte>(1));
}

}  // namespace tessera
