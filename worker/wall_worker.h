#pragma once
// One worker process of a wall run: maps the run's shared memory, renders its balanced
// region of every frame, exchanges pixel pieces with the other workers and shows its tile.

#include <cstdint>
#include <string>

#include "wall/run_control.h"

namespace tessera {

// Runs incarnation `incarnation` of worker `rank` of the run whose control segment is
// `control_segment`; returns the process exit code (kWorkerExit*). Never throws.
int runWallWorker(const std::string& control_segment, uint32_t rank, uint32_t incarnation, uint32_t coordinator_pid);

}  // namespace tessera
