#pragma once
// One worker process of a wall run: renders its balanced region of every frame, exchanges
// pixel pieces with the other workers and shows its tile. How it reaches the coordinator and
// its peers (shared memory on one machine, MPI across machines) is its link's (worker_link.h).

#include <cstdint>

#include "worker_link.h"

namespace tessera {

// Runs incarnation `incarnation` of worker `rank` over `link`; returns the process exit code
// (kWorkerExit*), having written why it failed into its report. Never throws.
int runWallWorker(WorkerLink& link, uint32_t rank, uint32_t incarnation);

}  // namespace tessera
