#pragma once
// The Transport between machines: the participants are the ranks of an MPI communicator,
// MPI rank 0 the coordinator and MPI rank r + 1 worker r.
//
// Barriers are flat, as in shared memory (shm_transport.h): each participant sends its ticket
// ticketOf(epoch, frame) to every other participant and waits until every live one's latest
// ticket has reached its own. MPI's own barrier cannot time out, and a dead rank would hang it;
// these waits are non-blocking calls polled in a loop that checks the timeout, an abort from
// anybody, the published epoch and the poll callback, and sleeps a little when nothing moves.
// The frame exchange is one message per ordered pair of live workers per frame (the piece
// stream's header and rows, piece_stream.h), all sends and receives posted at once
// (MPI_Isend, MPI_Improbe + MPI_Imrecv), so they overlap; between workers of one machine,
// with useMachineRings, the same messages stream through shared-memory rings instead, pumped
// in the same loop. Messages of an abandoned epoch that
// arrive late are recognised by their ticket and dropped.
//
// Threads: one thread of each process calls the transport (MPI_THREAD_FUNNELED is enough).

#include <mpi.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "transport/byte_ring.h"
#include "transport/exchange_segment.h"
#include "transport/transport.h"

namespace tessera {

class MpiTransport final : public Transport {
public:
    // `comm` holds the coordinator (MPI rank 0) and `ranks` workers (MPI ranks 1..ranks); this
    // process is worker `rank` (< ranks) or the coordinator (rank == ranks). `published_epoch`
    // (optional) says the epoch the coordinator last published; a wait that sees it differ from
    // the joined one ends with MembershipChanged. `poll` runs between the sleeps of every wait.
    // `node` groups the processes of each machine (MPI_COMM_NULL: MPI's own split,
    // MPI_COMM_TYPE_SHARED), for telling the bytes sent between machines from those within one.
    // Throws TransportError when the communicator's size is not ranks + 1. Collective over `comm`.
    MpiTransport(MPI_Comm comm, uint32_t ranks, uint32_t rank, std::chrono::milliseconds timeout,
                 std::function<uint64_t()> published_epoch = {}, std::function<void()> poll = {}, MPI_Comm node = MPI_COMM_NULL);
    ~MpiTransport() override;
    MpiTransport(const MpiTransport&) = delete;
    MpiTransport& operator=(const MpiTransport&) = delete;

    uint32_t ranks() const { return ranks_; }
    uint32_t rank() const { return rank_; }
    bool isCoordinator() const { return rank_ == ranks_; }
    // Whether worker `worker` runs on this process's machine.
    bool sameMachine(uint32_t worker) const { return machine_of_[size_t(mpiRankOf(worker))] == machine_of_[size_t(mpiRankOf(rank_))]; }
    const Membership& membership() const { return membership_; }

    void join(const Membership& membership) override;
    void barrier(SyncPoint point, uint64_t frame) override;
    ExchangeStats exchange(uint64_t frame, std::span<const PiecesTo> outgoing, const ImageRgba8& source,
                           const PixelRect& source_rect, TileTargets targets) override;
    void abort() override;

    // Whether anybody aborted the run (checked, without waiting, for an abort message).
    bool aborted();

    // The fast path within a machine: pieces for workers on this process's machine stream
    // through byte rings in the machine's exchange block (exchange_segment.h, made for all K
    // workers with every slot prepared for incarnation 0) instead of MPI messages; between
    // machines they stay MPI messages. A worker calls it before join(), with every other
    // worker of its machine doing the same.
    void useMachineRings(void* memory, size_t bytes);
    bool ringPeer(uint32_t worker) const { return rings_.has_value() && sameMachine(worker); }

private:
    struct Send;
    struct Receive;
    int mpiRankOf(uint32_t participant) const { return participant == ranks_ ? 0 : int(participant) + 1; }
    uint32_t participantOf(int mpi_rank) const { return mpi_rank == 0 ? ranks_ : uint32_t(mpi_rank - 1); }
    void post(int to, int tag, std::vector<std::byte> bytes, uint64_t ticket = 0);
    void testSends();
    // One turn of every wait: sends moved on, abort, epoch, poll, timeout; sleeps when `idle`.
    void waitTurn(const std::chrono::steady_clock::time_point& deadline, const std::string& what, bool& idle);
    std::string who() const;

    MPI_Comm comm_;
    uint32_t ranks_;
    uint32_t rank_;
    std::chrono::milliseconds timeout_;
    std::function<uint64_t()> published_epoch_;
    std::function<void()> poll_;
    Membership membership_{};
    bool aborted_ = false;
    uint32_t idle_turns_ = 0;
    // The latest ticket each participant sent for each sync point.
    std::vector<uint64_t> arrived_[3];
    std::vector<int> machine_of_;  // by MPI rank: the lowest world rank of its machine
    std::vector<std::unique_ptr<Send>> sends_;        // posted and not yet complete
    std::vector<std::unique_ptr<Receive>> receives_;  // exchange messages posted and not yet complete
    // The machine's rings (useMachineRings), by peer: ring this -> p and ring p -> this.
    std::optional<ExchangeSegment> rings_;
    std::vector<ByteRingWriter> writers_;
    std::vector<ByteRingReader> readers_;
    std::vector<PieceEncoder> encoders_;
    std::vector<PieceDecoder> decoders_;
};

}  // namespace tessera
