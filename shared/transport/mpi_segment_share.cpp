#include "transport/mpi_segment_share.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

#include <fmt/format.h>

#include "transport/mpi_check.h"

namespace tessera {

namespace {

constexpr size_t kNameBytes = 256;

}  // namespace

MPI_Comm nodeCommunicator(MPI_Comm world)
{
    int rank = 0;
    checkMpi(MPI_Comm_rank(world, &rank), "MPI_Comm_rank");
    MPI_Comm node = MPI_COMM_NULL;
    checkMpi(MPI_Comm_split_type(world, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &node), "MPI_Comm_split_type");
    return node;
}

SharedSegment shareSegment(MPI_Comm world, MPI_Comm node, const SharedSegment* source, std::string_view role, SegmentOwner& owner,
                           size_t chunk_bytes)
{
    int world_rank = 0, node_rank = 0;
    checkMpi(MPI_Comm_rank(world, &world_rank), "MPI_Comm_rank");
    checkMpi(MPI_Comm_rank(node, &node_rank), "MPI_Comm_rank");
    if ((world_rank == 0) != (source != nullptr)) throw std::invalid_argument("shareSegment: the source is world rank 0's alone");
    chunk_bytes = std::clamp<size_t>(chunk_bytes, 1, size_t(std::numeric_limits<int>::max()));
    const bool leader = node_rank == 0;
    MPI_Comm leaders = MPI_COMM_NULL;
    checkMpi(MPI_Comm_split(world, leader ? 0 : MPI_UNDEFINED, world_rank, &leaders), "MPI_Comm_split");

    return shareWithinMachine(node, [&] {
        // Leaders' rank 0 is world rank 0 (split by world rank), which holds the block.
        uint64_t bytes = source ? source->size() : 0;
        checkMpi(MPI_Bcast(&bytes, 1, MPI_UINT64_T, 0, leaders), "MPI_Bcast");
        if (bytes == 0) throw TransportError("shareSegment: an empty block");
        std::optional<SharedSegment> mine;
        std::byte* to = nullptr;
        if (source) {
            to = static_cast<std::byte*>(const_cast<void*>(source->data()));
        } else {
            mine.emplace(owner.create(uniqueSegmentName(role), size_t(bytes)));
            to = static_cast<std::byte*>(mine->data());
        }
        for (uint64_t at = 0; at < bytes; at += chunk_bytes) {
            int n = int(std::min<uint64_t>(chunk_bytes, bytes - at));
            checkMpi(MPI_Bcast(to + at, n, MPI_BYTE, 0, leaders), "MPI_Bcast");
        }
        checkMpi(MPI_Comm_free(&leaders), "MPI_Comm_free");
        // World rank 0's own segment, mapped once more under its name.
        return mine ? std::move(*mine) : SharedSegment::open(source->name(), SharedSegment::Access::ReadWrite);
    });
}

SharedSegment shareWithinMachine(MPI_Comm node, const std::function<SharedSegment()>& make, SharedSegment::Access access)
{
    int node_rank = 0;
    checkMpi(MPI_Comm_rank(node, &node_rank), "MPI_Comm_rank");
    std::optional<SharedSegment> mine;
    char name[kNameBytes] = {};
    if (node_rank == 0) {
        mine.emplace(make());
        std::snprintf(name, sizeof name, "%s", mine->name().c_str());
    }
    // The machine's other processes map the leader's copy once it is whole.
    checkMpi(MPI_Bcast(name, int(sizeof name), MPI_CHAR, 0, node), "MPI_Bcast");
    if (name[sizeof name - 1] != '\0') throw TransportError("shareWithinMachine: a segment name that is not terminated");
    if (mine) return std::move(*mine);
    return SharedSegment::open(name, access);
}

}  // namespace tessera
