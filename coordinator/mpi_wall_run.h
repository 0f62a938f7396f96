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
#include "wall/scene_segment.h"
#include "source/cached_scene.h"
#include "wall_run.h"

namespace tessera {

// MPI_Init for a coordinator under mpirun (world rank 0), first thing, so that bad input found
// after it ends the whole job (endMpiJob) and the workers wait for the scene meanwhile.
void startMpiJob();
// Throws InputError unless the job has `workers` worker ranks (with `at_least`, that many or
// more: a study's walls of different sizes each take the first ones).
void requireMpiWorkers(uint32_t workers, bool at_least = false);

// Runs one wall over MPI on the job's first options.layout.workers() worker ranks
// (startMpiJob first); the others sit it out. Throws as runWall does, and std::runtime_error
// naming the worker, its rank and its machine when a worker failed. A failure ends the job
// (main's endMpiJob), unless `survive_failures` (a study): then this wall's workers leave it
// and the job can run the next.
WallRunResult runMpiWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path,
                         bool survive_failures = false, const CopiedPiece& copied = {});
// The same, taking the scene: its mapped pages go as they are copied into shared memory.
WallRunResult runMpiWall(const WallRunOptions& options, PreparedScene&& scene, const CameraPath& path);

// How a process of an MPI job ends: after a clean run the workers are told the job is over and
// every rank calls MPI_Finalize; otherwise MPI_Abort with the exit code, so that every other
// rank ends too. Nothing when MPI was not started.
void endMpiJob(int exit_code);

}  // namespace tessera
