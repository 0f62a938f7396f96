#pragma once
// The control plane of a wall whose workers are MPI ranks (`tessera render --transport mpi`):
// what the coordinator (world rank 0) and its workers (world rank w + 1) tell each other
// besides the exchange and the barriers, which stay the transport's (mpi_transport.h).
//
//   announce  on the world's channel: the next wall's workers (or the end of the job); they
//             split off a communicator of their own with the coordinator, for the rest
//   start     the coordinator broadcasts the run description; the scene and the crowd reach
//             every machine once (mpi_segment_share.h: by broadcast, or the scene from a cache
//             file every machine reads); each worker sends a MpiWorkerHello
//             when its device and scene are set up (or a MpiWorkerFailure)
//   frame f   the coordinator broadcasts a MpiFrameOrder (the published state) and the
//             frame's selection slot; after the render barrier the workers all-gather their
//             frame reports (time-mode balancing, region outlines); before the display barrier
//             each worker sends its report, and its tiles when the frame is saved, to the
//             coordinator
//   end       an order with stop set; when traced, the coordinator pings each worker's clock
//             and the worker answers with its clock and its trace events
//
// Every message is on a communicator of the channel's own (a duplicate of the wall's), so its
// tags never meet the transport's. Every wait is non-blocking calls polled against the run's
// timeout and a poll callback (MPI's own waits cannot time out). Everything received is
// checked by its reader before use, as a block in shared memory would be.

#include <mpi.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "wall/run_control.h"

namespace tessera {

enum class MpiWallTag : int { Hello = 1, Report = 2, Tile = 3, Failure = 4, Trace = 5, ClockPing = 6 };

inline constexpr uint64_t kMpiHelloMagic = 0x314c4548'53455454ull;  // "TTESHEL1"
inline constexpr uint64_t kMpiFailureMagic = 0x314c4941'53455454ull;  // "TTESAIL1"

// A worker to the coordinator, once it is ready to draw.
struct MpiWorkerHello {
    uint64_t magic;
    uint32_t worker;
    uint32_t pid;
    char device_name[128];  // terminated
    char host[64];          // terminated: the machine it runs on (MPI_Get_processor_name)
};

// A worker to the coordinator when it cannot go on: the coordinator ends the run with it.
struct MpiWorkerFailure {
    uint64_t magic;
    uint32_t worker;
    int32_t exit_code;   // kWorkerExit*
    char host[64];       // terminated
    char message[512];   // terminated, one line
};

inline constexpr uint64_t kMpiAnnouncementMagic = 0x314e4e41'53455454ull;  // "TTESANN1"

// Before each wall of the job (a study runs several, one after another), on the world's own
// channel: how many workers take part (world ranks 1..workers, on a communicator of their
// own with the coordinator; the others sit the wall out), or that the job is over.
struct MpiRunAnnouncement {
    uint64_t magic;
    uint32_t workers;
    uint32_t stop;              // 1: no more walls; every rank finalizes
    uint32_t survive_failures;  // 1: a worker's failure once the wall runs ends this wall alone (a study)
    uint32_t reserved;
};

inline constexpr uint64_t kMpiRunStartMagic = 0x31545253'53455454ull;  // "TTESSRT1"

// What the coordinator broadcasts first: the run, and the sizes of the blocks each worker
// makes its own copy of.
struct MpiRunStart {
    uint64_t magic;
    RunDescription run;        // its segment names empty: every machine makes its own
    uint64_t scene_objects;    // the selection's: the scene's objects with the crowd placed
    uint64_t selection_capacity;  // records per selection slot
    uint64_t trace_capacity;   // events per worker; 0: the run is not traced
    uint32_t crowd;            // 1: a crowd segment is shared after the scene's
    uint32_t ranks_per_node;   // 0: MPI's own machines; n: tests' simulated machines of n world ranks
    // The scene from a file instead of a broadcast (--scene-share file): each machine's leader
    // reads this cache file (terminated; the same path on every machine), writes its segment
    // with the crowd's characters (broadcast first, when there is a crowd) after the scene's,
    // and checks it against the coordinator's size and hash before anyone uses it.
    uint32_t scene_from_file;
    uint32_t machine_rings;    // 1: workers of one machine exchange through its shared-memory rings (the fast path)
    char scene_file[1024];
    char scene_name[256];      // terminated: the name the coordinator's segment holds
    uint64_t scene_bytes;
    uint64_t scene_hash;       // sceneSegmentHash of the coordinator's segment
};

// The coordinator's decision for the next frame; its selection slot follows in a broadcast of
// `selection_bytes` (0 with stop).
struct MpiFrameOrder {
    PublishedState state;
    uint64_t selection_bytes;
};
// A worker's answer to the coordinator's clock ping at the end of a traced run; its events
// follow in a message of their own (tag Trace).
struct MpiTraceHead {
    int64_t now_ns;    // the worker's steady clock as it answers
    uint64_t dropped;  // events that did not fit its buffer
    uint64_t events;
    uint32_t pid;
    uint32_t reserved;
};

static_assert(std::is_trivially_copyable_v<MpiWorkerHello> && std::is_trivially_copyable_v<MpiWorkerFailure> &&
              std::is_trivially_copyable_v<MpiFrameOrder>);

// The processes of `world` on one machine (world rank 0 first on its own): MPI's split, or
// with `ranks_per_node` machines simulated on one, consecutive world ranks that many at a time.
MPI_Comm wallNodeCommunicator(MPI_Comm world, uint32_t ranks_per_node);

// This machine's name as MPI knows it, terminated into `out`.
void copyProcessorName(char (&out)[64]);

class MpiWallChannel {
public:
    // Collective over `world` (the coordinator world rank 0, worker w world rank w + 1). `poll`
    // runs between the turns of every wait (it may throw to end it).
    MpiWallChannel(MPI_Comm world, std::chrono::milliseconds timeout, std::function<void()> poll = {});
    ~MpiWallChannel();
    MpiWallChannel(const MpiWallChannel&) = delete;
    MpiWallChannel& operator=(const MpiWallChannel&) = delete;

    MPI_Comm comm() const { return comm_; }  // the channel's own communicator
    MPI_Comm workersComm() const { return workers_; }  // its workers alone (MPI_COMM_NULL on the coordinator)
    int worldRank() const { return rank_; }
    int worldSize() const { return size_; }
    void setTimeout(std::chrono::milliseconds timeout) { timeout_ = timeout; }

    // World rank 0's `bytes` into everybody's (all call it, in the same order).
    void broadcast(std::span<std::byte> bytes, const char* what);
    // The workers' `mine` into `all` (worker w's at w * mine.size()); workers only.
    void allgatherWorkers(std::span<const std::byte> mine, std::span<std::byte> all, const char* what);
    // To world rank `to`, waited for until MPI has the bytes.
    void send(int to, MpiWallTag tag, std::span<const std::byte> bytes, const char* what);
    // From world rank `from`: a message of exactly `into.size()` bytes (TransportError otherwise).
    void receive(int from, MpiWallTag tag, std::span<std::byte> into, const char* what);
    // From world rank `from`: a message of at most `limit` bytes, whatever its size.
    std::vector<std::byte> receiveAny(int from, MpiWallTag tag, size_t limit, const char* what);
    // A MpiWorkerFailure that has arrived from any worker, without waiting.
    bool failureArrived(MpiWorkerFailure& failure);

private:
    void wait(MPI_Request& request, const char* what);
    // Waits for a message from `from` with `tag` to arrive; returns its size.
    size_t probe(int from, MpiWallTag tag, const char* what);

    MPI_Comm comm_ = MPI_COMM_NULL;
    MPI_Comm workers_ = MPI_COMM_NULL;  // world ranks 1.. (MPI_COMM_NULL on the coordinator)
    int rank_ = 0;
    int size_ = 0;
    std::chrono::milliseconds timeout_;
    std::function<void()> poll_;
};

template <typename T>
std::span<std::byte> bytesOf(T& value)
{
    return {reinterpret_cast<std::byte*>(&value), sizeof value};
}
template <typename T>
std::span<const std::byte> bytesOf(const T& value)
{
    return {reinterpret_cast<const std::byte*>(&value), sizeof value};
}

}  // namespace tessera
