#pragma once
// A wall worker that is an MPI rank (`tessera-worker --mpi`, started by mpirun beside
// `tessera render --transport mpi`): world rank w + 1 is worker w. Its link makes this
// process's own copies of what a worker on the coordinator's machine maps (the control block,
// the selection, the display buffers, the trace buffer), fills them from the coordinator's
// messages (wall/mpi_wall_channel.h), maps its machine's one copy of the scene and the crowd
// (transport/mpi_segment_share.h), and exchanges pixels over the MPI transport.

#include <string>

namespace tessera {

// The whole life of the rank: MPI_Init to MPI_Finalize. Returns its exit code. A worker that
// fails tells the coordinator, which ends the run with one line naming it; should the
// coordinator not do so within seconds, the worker ends the job itself (MPI_Abort).
int runMpiWallWorker(const std::string& log_level);

}  // namespace tessera
