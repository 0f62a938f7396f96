#pragma once
// How a block written once by the coordinator (the scene, a crowd) reaches every machine of an
// MPI wall once. The coordinator's block travels in chunks to one process per machine, its
// node leader (MPI_Bcast over the leaders), which copies it into a shared-memory segment of
// its own; the other processes of that machine map the leader's segment, so every machine
// holds the block once however many workers it runs. On the coordinator's machine its own
// segment serves.

#include <mpi.h>

#include <cstddef>
#include <functional>
#include <string_view>

#include "transport/shared_segment.h"

namespace tessera {

// The processes of `world` that share memory with this one: MPI_COMM_TYPE_SHARED, ordered by
// world rank, so that world rank 0 leads its node. The caller frees it.
MPI_Comm nodeCommunicator(MPI_Comm world);

// Collective over `world`. World rank 0 passes its block as `source` (others nullptr); `node`
// groups the processes of each machine (nodeCommunicator, or any split that keeps world rank
// 0 first in its group). Returns this process's mapping of its machine's copy, read-only except
// for the leader that made it; a leader other than rank 0 creates its segment (named after
// `role`) in `owner`, which removes it with the run. Chunks are at most `chunk_bytes`.
// Throws TransportError when the block does not arrive whole.
SharedSegment shareSegment(MPI_Comm world, MPI_Comm node, const SharedSegment* source, std::string_view role, SegmentOwner& owner,
                           size_t chunk_bytes = size_t(64) << 20);

// Collective over `node`: its leader (node rank 0) holds its machine's copy of a block, which
// `make` returns (it runs on the leader alone: world rank 0 returns its own segment, another
// leader makes one, in a SegmentOwner of its own); the machine's other processes map it
// with `access`. Returns this process's mapping.
SharedSegment shareWithinMachine(MPI_Comm node, const std::function<SharedSegment()>& make,
                                 SharedSegment::Access access = SharedSegment::Access::ReadOnly);

}  // namespace tessera
