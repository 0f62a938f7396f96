// What Open MPI 4.1's default error handling does when a rank of a Tessera job dies, tried with
// real processes: `mpirun` runs `tessera bench exchange` as five ranks over TCP, one rank is
// killed with SIGKILL, and the whole job must end within seconds (not hang), with mpirun's line
// naming the rank and its node, and leave no rank running and nothing of its own in /dev/shm.
#include <signal.h>

#include <chrono>
#include <regex>
#include <set>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tessera_process.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;

TEST(MpiFaults, AKilledRankEndsTheJobWithinSecondsNamingTheRankAndNode)
{
    const std::set<std::string> before = shmEntries();
    TesseraProcess job({"--allow-run-as-root", "--oversubscribe", "--mca", "btl", "tcp,self", "-np", "5", TESSERA_EXECUTABLE,
                        "--log-level", "warn", "bench", "exchange", "--wall", "2x2", "--tile", "64x48", "--frames", "100000",
                        "--transport", "mpi"},
                       {}, TESSERA_MPIEXEC);
    const pid_t job_pid = job.pid();
    std::vector<pid_t> ranks = childrenWith(job_pid, "bench", 5, 60s);
    ASSERT_EQ(ranks.size(), 5u) << job.err();
    std::this_thread::sleep_for(500ms);  // exchanging by now
    ASSERT_EQ(kill(ranks[2], SIGKILL), 0);
    auto killed = std::chrono::steady_clock::now();
    ProcessResult result = job.wait(30s);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    EXPECT_NE(result.exit_code, 0);
    EXPECT_NE(result.exit_code, -1) << "mpirun was still running after 30 s";
    EXPECT_LT(seconds, 15.0) << "the job took " << seconds << " s to end";
    EXPECT_TRUE(std::regex_search(result.err, std::regex(R"(process rank [0-9]+ with PID [0-9]+ on node \S+ exited on signal 9)")))
        << result.err;
    for (pid_t r : ranks) EXPECT_FALSE(processRunning(r)) << "rank process " << r << " outlived the job";
    std::set<pid_t> processes(ranks.begin(), ranks.end());
    processes.insert(job_pid);
    EXPECT_TRUE(shmLeftBehind(before, processes).empty());
}

}  // namespace
}  // namespace tessera
