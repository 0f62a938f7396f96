// A block of rank 0's reaching every machine of an MPI wall once (transport/mpi_segment_share.h),
// run as real mpirun ranks over TCP. The machines are simulated by splitting the ranks by
// parity (a "node" of even ranks with rank 0, one of odd ranks), as well as taken from MPI
// itself (one machine here): every rank must see rank 0's bytes exactly, the ranks of a node
// one segment between them, and nothing must be left in /dev/shm afterwards.
#include <mpi.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mpi_gtest.h"

#include "transport/mpi_segment_share.h"

namespace tessera {
namespace {

int g_rank = 0, g_size = 0;

std::byte patternByte(size_t i) { return std::byte((i * 2654435761u) >> 11); }

std::vector<std::string> namesOfEveryRank(const std::string& mine)
{
    char name[256] = {};
    std::snprintf(name, sizeof name, "%s", mine.c_str());
    std::vector<char> all(size_t(g_size) * sizeof name);
    MPI_Allgather(name, int(sizeof name), MPI_CHAR, all.data(), int(sizeof name), MPI_CHAR, MPI_COMM_WORLD);
    std::vector<std::string> out;
    for (int r = 0; r < g_size; ++r) out.emplace_back(all.data() + size_t(r) * sizeof name);
    return out;
}

void shareAndCheck(MPI_Comm node, bool parity_nodes)
{
    constexpr size_t kBytes = (size_t(10) << 20) + 123;  // eleven 1 MiB chunks, the last one short
    std::vector<std::string> names;
    std::string source_name;
    {
        SegmentOwner owner;
        std::optional<SharedSegment> source;
        if (g_rank == 0) {
            source.emplace(owner.create(uniqueSegmentName("share-test"), kBytes));
            auto* bytes = static_cast<std::byte*>(source->data());
            for (size_t i = 0; i < kBytes; ++i) bytes[i] = patternByte(i);
            source_name = source->name();
        }
        SharedSegment mine = shareSegment(MPI_COMM_WORLD, node, source ? &*source : nullptr, "share-test", owner, size_t(1) << 20);
        ASSERT_EQ(mine.size() >= kBytes, true);
        const auto* bytes = static_cast<const std::byte*>(mine.data());
        size_t wrong = 0;
        for (size_t i = 0; i < kBytes; ++i) wrong += bytes[i] != patternByte(i);
        EXPECT_EQ(wrong, 0u) << "rank " << g_rank;
        names = namesOfEveryRank(mine.name());
        MPI_Barrier(MPI_COMM_WORLD);  // everyone has read before the owners remove their segments
    }
    for (int r = 0; r < g_size; ++r) {
        int same_node_as_0 = parity_nodes ? (r % 2 == 0) : 1;
        if (same_node_as_0) {
            EXPECT_EQ(names[size_t(r)], names[0]) << "rank " << r << " should map rank 0's own segment";
        } else {
            EXPECT_EQ(names[size_t(r)], names[1]) << "rank " << r << " should map its node leader's segment";
            EXPECT_NE(names[size_t(r)], names[0]);
        }
    }
    MPI_Barrier(MPI_COMM_WORLD);  // every owner is gone
    for (const std::string& name : names) EXPECT_FALSE(std::filesystem::exists("/dev/shm/" + name)) << name;
}

TEST(MpiSegmentShare, EveryNodeOfTwoGetsTheBlockOnceAndWhole)
{
    ASSERT_GE(g_size, 3);
    MPI_Comm node = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, g_rank % 2, g_rank, &node);
    shareAndCheck(node, true);
    MPI_Comm_free(&node);
}

TEST(MpiSegmentShare, OneMachineMapsRankZerosSegment)
{
    MPI_Comm node = nodeCommunicator(MPI_COMM_WORLD);
    int node_size = 0;
    MPI_Comm_size(node, &node_size);
    EXPECT_EQ(node_size, g_size) << "mpirun on one machine: one node";
    shareAndCheck(node, false);
    MPI_Comm_free(&node);
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv)
{
    MPI_Init(&argc, &argv);
    MPI_Comm_rank(MPI_COMM_WORLD, &tessera::g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &tessera::g_size);
    ::testing::InitGoogleTest(&argc, argv);
    int result = tessera::runTestsOfRank(tessera::g_rank);
    MPI_Finalize();
    return result;
}
