// The MPI transport, run as real MPI ranks by mpirun (tests/CMakeLists.txt starts it with
// `--mca btl tcp,self`, so every message crosses TCP): MPI rank 0 is the coordinator, ranks
// 1..K the workers of a rows x columns wall given on the command line. Each frame the screen
// is cut into random regions and every worker must assemble its tiles exactly, as the
// shared-memory transport's tests check; a rank that misses a barrier makes the others time
// out with one line, and an abort reaches every rank.
#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "mpi_gtest.h"

#include "transport/exchange_segment.h"
#include "transport/mpi_segment_share.h"
#include "transport/mpi_transport.h"
#include "transport/piece_stream.h"
#include "transport/shared_segment.h"
#include "transport_scenarios.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;

TestWall g_wall;
int g_mpi_rank = 0;

uint32_t participant() { return g_mpi_rank == 0 ? g_wall.workers() : uint32_t(g_mpi_rank - 1); }

Membership everyone() { return everyoneLive(g_wall.workers()); }

// The coordinator's part of frame f: it meets the workers at the camera and display barriers.
void coordinatorFrame(MpiTransport& t, uint64_t f)
{
    t.barrier(SyncPoint::Camera, f);
    t.barrier(SyncPoint::Display, f);
}

TEST(MpiTransport, WorkersAssembleEveryTileFromRandomRegions)
{
    MpiTransport t(MPI_COMM_WORLD, g_wall.workers(), participant(), 20s);
    t.join(everyone());
    constexpr uint64_t kFrames = 60;
    for (uint64_t f = 0; f < kFrames; ++f) {
        if (t.isCoordinator()) {
            coordinatorFrame(t, f);
        } else {
            ASSERT_NO_THROW(runScenarioFrame(t, g_wall, everyone(), t.rank(), f)) << "frame " << f;
        }
    }
}

// The bytes sent to another machine are told apart from those within one: with MPI's own
// split (one machine here) there are none; with the ranks split by parity into two simulated
// machines, exactly the pieces for the workers of the other parity.
TEST(MpiTransport, BytesBetweenMachinesAreCountedApart)
{
    MPI_Comm parity = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, g_mpi_rank % 2, g_mpi_rank, &parity);
    for (bool simulated : {false, true}) {
        MpiTransport t(MPI_COMM_WORLD, g_wall.workers(), participant(), 20s, {}, {}, simulated ? parity : MPI_COMM_NULL);
        t.join(everyone());
        for (uint64_t f = 0; f < 8; ++f) {
            if (t.isCoordinator()) {
                coordinatorFrame(t, f);
                continue;
            }
            ExchangeStats stats = runScenarioFrame(t, g_wall, everyone(), t.rank(), f);
            uint64_t expected = 0;
            const PixelRect region = scenarioRegion(g_wall, everyone(), t.rank(), f);
            for (uint32_t tile = 0; tile < g_wall.workers(); ++tile)  // tile t is worker t's; MPI rank t + 1
                if (tile != t.rank() && simulated && (tile + 1) % 2 != uint32_t(g_mpi_rank) % 2)
                    expected += intersect(region, g_wall.tile(tile)).area() * 4;
            EXPECT_EQ(stats.bytes_sent_between_nodes, expected) << "frame " << f << (simulated ? ", two machines" : ", one machine");
            EXPECT_LE(stats.bytes_sent_between_nodes, stats.bytes_sent);
        }
    }
    MPI_Comm_free(&parity);
}

// The fast path within a machine: with the ranks split by parity into two simulated machines,
// each with its exchange block (made by its first rank, the coordinator for the even one),
// every tile is still assembled exactly, the pieces for the workers of one's own machine
// went through the rings (their counters moved) and those for the other machine did not.
TEST(MpiTransport, WorkersOfOneMachineExchangeThroughItsRings)
{
    MPI_Comm parity = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, g_mpi_rank % 2, g_mpi_rank, &parity);
    const uint32_t k = g_wall.workers();
    const uint64_t ring = ringBytesFor(k, uint64_t(g_wall.tile_width) * g_wall.tile_height * 4);
    SegmentOwner owner;
    SharedSegment block = shareWithinMachine(
        parity,
        [&] {
            SharedSegment made = owner.create(uniqueSegmentName("rings-test"), ExchangeSegment::bytesFor(k, ring));
            ExchangeSegment::initialize(made.data(), made.size(), k, ring, 20s);
            ExchangeSegment segment(made.data(), made.size());
            for (uint32_t w = 0; w < k; ++w) segment.prepareSlot(w, 0);
            return made;
        },
        SharedSegment::Access::ReadWrite);
    MpiTransport t(MPI_COMM_WORLD, k, participant(), 20s, {}, {}, parity);
    if (!t.isCoordinator()) t.useMachineRings(block.data(), block.size());
    t.join(everyone());
    for (uint64_t f = 0; f < 20; ++f) {
        if (t.isCoordinator()) {
            coordinatorFrame(t, f);
            continue;
        }
        ExchangeStats stats;
        ASSERT_NO_THROW(stats = runScenarioFrame(t, g_wall, everyone(), t.rank(), f)) << "frame " << f;
        EXPECT_LE(stats.bytes_sent_between_nodes, stats.bytes_sent);
    }
    if (!t.isCoordinator()) {
        ExchangeSegment segment(block.data(), block.size());
        const PaddedCounter* produced = segment.produced(t.rank(), 0);
        uint64_t local = 0;
        for (uint32_t p = 0; p < k; ++p) {
            if (p == t.rank()) continue;
            const uint64_t bytes = produced[p].value.load(std::memory_order_acquire);
            if (t.sameMachine(p)) {
                local += bytes;
            } else {
                EXPECT_EQ(bytes, 0u) << "worker " << p << " is on the other machine";
            }
        }
        // Every message, empty or not, has a header: each local peer's ring carried at least that.
        bool has_local_peer = false;
        for (uint32_t p = 0; p < k; ++p) has_local_peer |= p != t.rank() && t.sameMachine(p);
        if (has_local_peer) {
            EXPECT_GE(local, 20u * sizeof(PieceHeader));
        }
    }
    MPI_Barrier(MPI_COMM_WORLD);
    MPI_Comm_free(&parity);
}

// A later epoch (a changed membership, as the coordinator publishes it) starts frames again;
// what was sent in the old one and arrives late is dropped by its ticket.
TEST(MpiTransport, ANewEpochRunsTheSameFramesAgain)
{
    MpiTransport t(MPI_COMM_WORLD, g_wall.workers(), participant(), 20s);
    Membership m = everyone();
    for (uint64_t epoch = 1; epoch <= 3; ++epoch) {
        m.epoch = epoch;
        t.join(m);
        for (uint64_t f = 0; f < 5; ++f) {
            if (t.isCoordinator()) {
                coordinatorFrame(t, f);
            } else {
                ASSERT_NO_THROW(runScenarioFrame(t, g_wall, m, t.rank(), f)) << "epoch " << epoch << " frame " << f;
            }
        }
    }
}

// Worker 0 stays away from a barrier: everybody else times out naming the barrier; then it
// aborts, and the next wait of every rank, its own included, says the run was aborted.
TEST(MpiTransport, AMissingRankTimesOutTheOthersAndAnAbortReachesEveryone)
{
    MpiTransport t(MPI_COMM_WORLD, g_wall.workers(), participant(), 400ms);
    Membership m = everyone();
    m.epoch = 10;
    t.join(m);
    t.barrier(SyncPoint::Camera, 0);
    if (t.rank() == 0) {
        std::this_thread::sleep_for(1500ms);
        t.abort();
    } else {
        try {
            t.barrier(SyncPoint::Display, 0);
            ADD_FAILURE() << "the barrier passed without worker 0";
        } catch (const SyncError& e) {
            EXPECT_NE(std::string(e.what()).find("timed out after 400 ms at the display barrier of frame 0"), std::string::npos)
                << e.what();
        }
    }
    // The others' waits time out until the abort arrives (1.5 s in), then say it.
    std::string last;
    for (int attempt = 0; attempt < 20 && last.find("aborted") == std::string::npos; ++attempt) {
        try {
            t.barrier(SyncPoint::Camera, 1);
            ADD_FAILURE() << "a barrier passed without worker 0";
            break;
        } catch (const SyncError& e) {
            last = e.what();
        }
    }
    EXPECT_NE(last.find("the run was aborted"), std::string::npos) << last;
    EXPECT_TRUE(t.aborted());
    // Nobody leaves while an abort may still be on its way to it.
    MPI_Barrier(MPI_COMM_WORLD);
}

}  // namespace
}  // namespace tessera

int main(int argc, char** argv)
{
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_rank(MPI_COMM_WORLD, &tessera::g_mpi_rank);
    ::testing::InitGoogleTest(&argc, argv);
    int size = 0;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (argc != 3) {
        std::fprintf(stderr, "usage: mpirun -np K+1 mpi_transport_test ROWS COLUMNS\n");
        MPI_Finalize();
        return 2;
    }
    tessera::g_wall = tessera::TestWall{uint32_t(std::atoi(argv[1])), uint32_t(std::atoi(argv[2])), 96, 64};
    if (uint64_t(size) != uint64_t(tessera::g_wall.workers()) + 1) {
        std::fprintf(stderr, "a %sx%s wall needs %u ranks, not %d\n", argv[1], argv[2], tessera::g_wall.workers() + 1, size);
        MPI_Finalize();
        return 2;
    }
    // Only rank 0 prints gtest's report; every rank's failures still fail the run.
    int result = tessera::runTestsOfRank(tessera::g_mpi_rank);
    MPI_Finalize();
    return result;
}
