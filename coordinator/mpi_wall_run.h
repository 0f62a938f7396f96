#pragma once
// A wall run whose workers are MPI ranks, on one machine or several: the coordinator's side of
// `mpirun -np K+1 ... tessera render --transport mpi` (world rank 0; ranks 1..K are
// `tessera-worker --mpi`). It shares the scene with every machine once, drives the frames
// (the same camera, render and display barriers and the same exchange, over MPI), and gathers
// every worker's frame reports, its saved tiles and its trace (wall/mpi_wall_channel.h).
//
// Faults: Open MPI 4.1 ends the whole job when a rank dies, and mpirun names the rank and its
// node; there is no surviving a worker's death here. A worker that fails tells the coordinator,
// which ends the run with one line naming the worker, its rank and its machine; a wait on a rank
// that neither answers nor dies ends at the run's timeout (--sync-timeout).

#include <cstdint>

#include "scene/camera_path.h"
#include "source/cached_scene.h"
#include "wall_run.h"

namespace tessera {

// MPI_Init for a coordinator under mpirun, before the scene is loaded (the workers wait for
// its broadcast meanwhile); throws InputError when the job's size is not K + 1 ranks.
void startMpiWall(uint32_t workers);

// Runs the wall over MPI (startMpiWall first). Throws as runWall does, and std::runtime_error
// naming the worker, its rank and its machine when a worker failed.
WallRunResult runMpiWall(const WallRunOptions& options, PreparedScene&& scene, const CameraPath& path);

// How a process of an MPI job ends: MPI_Finalize after a clean run, MPI_Abort with the exit
// code otherwise, so that every other rank ends too. Nothing when MPI was not started.
void endMpiJob(int exit_code);

}  // namespace tessera
