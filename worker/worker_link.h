#pragma once
// How a wall worker reaches the rest of its run: the blocks it reads and writes, the
// transport it exchanges pixels and meets the others through, and the coordinator's decisions.
// On one machine (shm_worker_link.h) the blocks are the coordinator's shared-memory segments
// and a decision is waited for in the control segment. Across machines (mpi_worker_link.h)
// they are this machine's copies, and the decisions and reports travel as MPI messages.
// The frame loop itself (wall_worker.h) is the same for both.

#include <cstddef>
#include <cstdint>
#include <span>

#include "transport/transport.h"
#include "wall/run_control.h"

namespace tessera {

class WorkerLink {
public:
    virtual ~WorkerLink() = default;

    // The run's control block: its description (checked by the worker before use), the
    // published state and every worker's reports (this worker's own it writes; its peers' it
    // reads through peerReport-like checks).
    virtual RunControl& control() = 0;
    // Where the block came from, for messages ("segment tessera-...", "rank 0's broadcast").
    virtual const char* controlSource() const = 0;
    virtual std::span<const std::byte> sceneBlock() = 0;
    virtual std::span<const std::byte> crowdBlock() = 0;  // empty: no crowd
    virtual std::span<std::byte> selectionBlock() = 0;
    virtual std::span<std::byte> displayBlock() = 0;
    virtual std::span<std::byte> traceBlock() = 0;  // empty: the run is not traced

    virtual Transport& transport() = 0;
    // A sign of life between the long steps of a frame or of the start.
    virtual void beat() = 0;
    // Whether someone else ended the run (a wait that failed because of it is not this
    // worker's fault).
    virtual bool aborted() = 0;

    // The state published before the worker was ready, if any (a restarted worker warms up on
    // its camera); `sequence` is where the next wait starts.
    virtual bool currentState(PublishedState& state, uint64_t& sequence) = 0;
    // Waits for the coordinator's next decision after `sequence` and returns it.
    virtual PublishedState nextState(uint64_t& sequence) = 0;
    // After frame f's render barrier, with this worker's report of f written: every live
    // peer's report of f is readable in control() from now on (its region, its render time).
    virtual void shareReports(const Membership& membership, uint64_t frame) = 0;
    // Before frame f's display barrier, with the report and the tiles' display buffers
    // written: whatever the coordinator needs of them that it cannot map.
    virtual void frameShown(const PublishedState& state, std::span<const uint32_t> tiles) = 0;
};

}  // namespace tessera
