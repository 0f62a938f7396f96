#pragma once
// A wall worker's link on the coordinator's machine: the run's shared-memory segments, named
// in the control segment, and the shared-memory transport. The coordinator is this process's
// parent; a worker whose parent is gone stops waiting for it.

#include <cstdint>
#include <string>

namespace tessera {

// Runs incarnation `incarnation` of worker `rank` of the run whose control segment is
// `control_segment`; returns the process exit code (kWorkerExit*). Never throws.
int runShmWallWorker(const std::string& control_segment, uint32_t rank, uint32_t incarnation, uint32_t coordinator_pid);

}  // namespace tessera
