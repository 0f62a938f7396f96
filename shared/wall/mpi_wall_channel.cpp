#include "wall/mpi_wall_channel.h"

#include <algorithm>
#include <climits>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include <fmt/format.h>

#include "transport/mpi_check.h"
#include "transport/mpi_segment_share.h"
#include "transport/transport_error.h"

namespace tessera {

namespace {

// A collective's pieces stay below MPI's int counts.
constexpr size_t kLargestPiece = size_t(1) << 30;

// Spin this many turns before sleeping between polls, as the transport's waits do.
constexpr uint32_t kSpinTurns = 64;
constexpr std::chrono::microseconds kIdleSleep{200};

int countOf(size_t bytes, const char* what)
{
    if (bytes > size_t(INT_MAX)) throw TransportError(fmt::format("{}: {} bytes is more than one MPI message carries", what, bytes));
    return int(bytes);
}

}  // namespace

MPI_Comm wallNodeCommunicator(MPI_Comm world, uint32_t ranks_per_node)
{
    if (ranks_per_node == 0) return nodeCommunicator(world);
    int rank = 0;
    checkMpi(MPI_Comm_rank(world, &rank), "MPI_Comm_rank");
    MPI_Comm node = MPI_COMM_NULL;
    checkMpi(MPI_Comm_split(world, rank / int(ranks_per_node), rank, &node), "MPI_Comm_split");
    return node;
}

void copyProcessorName(char (&out)[64])
{
    char name[MPI_MAX_PROCESSOR_NAME] = {};
    int length = 0;
    checkMpi(MPI_Get_processor_name(name, &length), "MPI_Get_processor_name");
    const size_t n = std::min<size_t>(size_t(std::max(length, 0)), sizeof out - 1);
    std::memcpy(out, name, n);
    out[n] = '\0';
}

MpiWallChannel::MpiWallChannel(MPI_Comm world, std::chrono::milliseconds timeout, std::function<void()> poll)
    : timeout_(timeout), poll_(std::move(poll))
{
    checkMpi(MPI_Comm_dup(world, &comm_), "MPI_Comm_dup");
    checkMpi(MPI_Comm_set_errhandler(comm_, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
    checkMpi(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
    checkMpi(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
    checkMpi(MPI_Comm_split(comm_, rank_ == 0 ? MPI_UNDEFINED : 1, rank_, &workers_), "MPI_Comm_split");
    if (workers_ != MPI_COMM_NULL) checkMpi(MPI_Comm_set_errhandler(workers_, MPI_ERRORS_RETURN), "MPI_Comm_set_errhandler");
}

// The communicators are not freed: a wall abandoned after a failure may leave messages
// unmatched on them, and MPI may give a freed communicator's context to a later one (the next
// wall of a study), whose receives would then match those messages.
MpiWallChannel::~MpiWallChannel() = default;

void MpiWallChannel::wait(MPI_Request& request, const char* what)
{
    const auto deadline = std::chrono::steady_clock::now() + timeout_;
    for (uint32_t turn = 0;; ++turn) {
        int done = 0;
        checkMpi(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
        if (done) return;
        if (poll_) poll_();
        if (std::chrono::steady_clock::now() > deadline) {
            // The request stays posted: the run ends with this error and MPI_Abort.
            throw SyncError(fmt::format("world rank {}: timed out after {:.1f} s waiting for {}", rank_, double(timeout_.count()) / 1e3, what));
        }
        if (turn >= kSpinTurns) std::this_thread::sleep_for(kIdleSleep);
    }
}

void MpiWallChannel::broadcast(std::span<std::byte> bytes, const char* what)
{
    for (size_t at = 0; at < bytes.size(); at += kLargestPiece) {
        const size_t piece = std::min(kLargestPiece, bytes.size() - at);
        MPI_Request request = MPI_REQUEST_NULL;
        checkMpi(MPI_Ibcast(bytes.data() + at, int(piece), MPI_BYTE, 0, comm_, &request), "MPI_Ibcast");
        wait(request, what);
    }
}

void MpiWallChannel::allgatherWorkers(std::span<const std::byte> mine, std::span<std::byte> all, const char* what)
{
    if (workers_ == MPI_COMM_NULL) throw std::logic_error("MpiWallChannel::allgatherWorkers: not a worker");
    if (all.size() != mine.size() * size_t(size_ - 1)) throw std::invalid_argument("MpiWallChannel::allgatherWorkers: sizes");
    MPI_Request request = MPI_REQUEST_NULL;
    const int count = countOf(mine.size(), what);
    checkMpi(MPI_Iallgather(mine.data(), count, MPI_BYTE, all.data(), count, MPI_BYTE, workers_, &request), "MPI_Iallgather");
    wait(request, what);
}

void MpiWallChannel::send(int to, MpiWallTag tag, std::span<const std::byte> bytes, const char* what)
{
    MPI_Request request = MPI_REQUEST_NULL;
    checkMpi(MPI_Isend(bytes.data(), countOf(bytes.size(), what), MPI_BYTE, to, int(tag), comm_, &request), "MPI_Isend");
    wait(request, what);
}

void MpiWallChannel::receive(int from, MpiWallTag tag, std::span<std::byte> into, const char* what)
{
    const size_t count = probe(from, tag, what);
    if (count != into.size())
        throw TransportError(fmt::format("{}: a message of {} bytes from world rank {} instead of {}", what, count, from, into.size()));
    checkMpi(MPI_Recv(into.data(), int(count), MPI_BYTE, from, int(tag), comm_, MPI_STATUS_IGNORE), "MPI_Recv");
}

std::vector<std::byte> MpiWallChannel::receiveAny(int from, MpiWallTag tag, size_t limit, const char* what)
{
    const size_t count = probe(from, tag, what);
    if (count > limit)
        throw TransportError(fmt::format("{}: a message of {} bytes from world rank {}, more than {}", what, count, from, limit));
    std::vector<std::byte> bytes(count);
    checkMpi(MPI_Recv(bytes.data(), int(count), MPI_BYTE, from, int(tag), comm_, MPI_STATUS_IGNORE), "MPI_Recv");
    return bytes;
}

// Probed first, so that a message of the wrong size is an error and not a truncation.
size_t MpiWallChannel::probe(int from, MpiWallTag tag, const char* what)
{
    const auto deadline = std::chrono::steady_clock::now() + timeout_;
    MPI_Status status{};
    for (uint32_t turn = 0;; ++turn) {
        int arrived = 0;
        checkMpi(MPI_Iprobe(from, int(tag), comm_, &arrived, &status), "MPI_Iprobe");
        if (arrived) break;
        if (poll_) poll_();
        if (std::chrono::steady_clock::now() > deadline)
            throw SyncError(fmt::format("world rank {}: timed out after {:.1f} s waiting for {} from world rank {}", rank_,
                                        double(timeout_.count()) / 1e3, what, from));
        if (turn >= kSpinTurns) std::this_thread::sleep_for(kIdleSleep);
    }
    int count = 0;
    checkMpi(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
    if (count < 0) throw TransportError(fmt::format("{}: a message of unknown size from world rank {}", what, from));
    return size_t(count);
}

bool MpiWallChannel::failureArrived(MpiWorkerFailure& failure)
{
    int arrived = 0;
    MPI_Status status{};
    checkMpi(MPI_Iprobe(MPI_ANY_SOURCE, int(MpiWallTag::Failure), comm_, &arrived, &status), "MPI_Iprobe");
    if (!arrived) return false;
    int count = 0;
    checkMpi(MPI_Get_count(&status, MPI_BYTE, &count), "MPI_Get_count");
    std::vector<std::byte> bytes(size_t(std::max(count, 0)));
    checkMpi(MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, int(MpiWallTag::Failure), comm_, MPI_STATUS_IGNORE), "MPI_Recv");
    failure = {};
    if (bytes.size() == sizeof failure) std::memcpy(&failure, bytes.data(), sizeof failure);
    // A malformed failure is still a failure: of the rank that sent it.
    if (bytes.size() != sizeof failure || failure.magic != kMpiFailureMagic || failure.worker + 1 != uint32_t(status.MPI_SOURCE)) {
        failure = {};
        failure.worker = uint32_t(status.MPI_SOURCE - 1);
        failure.exit_code = kWorkerExitFailed;
        std::snprintf(failure.message, sizeof failure.message, "a malformed failure message of %d bytes", count);
    }
    failure.host[sizeof failure.host - 1] = '\0';
    failure.message[sizeof failure.message - 1] = '\0';
    return true;
}

}  // namespace tessera
