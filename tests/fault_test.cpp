// A wall that survives its workers, tried with real processes: workers killed (SIGKILL,
// SIGSEGV), stopped (SIGSTOP) and continued, failing inside (a lost device, abort, a hang),
// two at once, the same one again after its restart. Every run must complete, exit 0, leave
// nothing in /dev/shm, and every saved frame must equal the single worker's render.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tessera_process.h"
#include "wall_runs.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

constexpr const char* kScene = "plant:300K";
constexpr uint32_t kTileWidth = 64, kTileHeight = 48;
constexpr uint64_t kFrames = 240;

struct Wall {
    uint32_t rows, columns;
    uint32_t workers() const { return rows * columns; }
    std::string name() const { return fmt::format("{}x{}", rows, columns); }
};

std::vector<std::string> wallRun(const Wall& wall, const ScopedTempDir& out, const std::vector<std::string>& extra = {})
{
    std::vector<std::string> args{"--log-level", "info", "render", "--scene", kScene, "--wall", wall.name(), "--tile",
                                  fmt::format("{}x{}", kTileWidth, kTileHeight), "--frames", std::to_string(kFrames),
                                  "--save-frames", "all", "--out", out.string(), "--stats", (out / "stats.csv").string(),
                                  "--hang-timeout", "0.5"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
}

// Waits until the run renders frames (its first progress line), so that faults land mid-run.
void waitUntilRendering(const TesseraProcess& run)
{
    ASSERT_TRUE(waitForLog(run, "workers live)", 120s)) << run.err();
}

// Sends `signal` to the current process of worker `rank`.
void hit(const TesseraProcess& run, uint32_t rank, int signal)
{
    pid_t victim = workerOfRank(run.pid(), rank);
    ASSERT_GT(victim, 0) << "no worker " << rank;
    ASSERT_EQ(kill(victim, signal), 0);
}

// What every fault test asserts at the end.
void expectSurvived(TesseraProcess& run, const Wall& wall, const ScopedTempDir& out, size_t faults_at_least)
{
    const pid_t coordinator = run.pid();
    ProcessResult result = run.wait(5min);
    ASSERT_EQ(result.exit_code, 0) << result.err;
    EXPECT_NE(result.out.find("faults:"), std::string::npos) << result.out;
    auto faults = readCsv(out / "stats-faults.csv");
    EXPECT_GE(faults.size(), faults_at_least) << result.out;
    for (const auto& fault : faults) {
        EXPECT_NE(fault.at("recovered_unix_ms"), "0") << fault.at("what");
        EXPECT_GE(std::stol(fault.at("detection_ms")), 0) << fault.at("what");
    }
    fs::path reference = singleWorkerFrames(kScene, wall.columns * kTileWidth, wall.rows * kTileHeight, kFrames);
    EXPECT_EQ(differingFrames(reference, out.path(), kFrames), 0u) << "frames differ from the single worker's";
    EXPECT_TRUE(segmentsOf(coordinator).empty());
}

class RandomFaults : public ::testing::TestWithParam<Wall> {};

// SIGKILL, SIGSEGV and SIGSTOP of random workers at random moments, one after another.
TEST_P(RandomFaults, KilledCrashedAndStoppedWorkersAreSurvivedAndEveryFrameIsExact)
{
    const Wall wall = GetParam();
    std::mt19937 rng(std::random_device{}());
    ScopedTempDir out("fault-random-" + wall.name());
    TesseraProcess run(wallRun(wall, out));
    waitUntilRendering(run);
    for (int signal : {SIGKILL, SIGSEGV, SIGSTOP}) {
        std::this_thread::sleep_for(std::chrono::milliseconds(200 + rng() % 600));
        // A random worker among those rendering now: one may be between restarts, or starting
        // (a worker stopped while it starts is declared hung only after the start-up limit).
        std::vector<pid_t> victims;
        for (uint32_t r = 0; r < wall.workers(); ++r) {
            pid_t p = workerOfRank(run.pid(), r);
            long incarnation = p > 0 ? incarnationOf(p) : -1;
            if (incarnation == 0 || (incarnation > 0 && run.err().find(fmt::format("worker {}: incarnation {} rejoins", r, incarnation)) !=
                                                            std::string::npos))
                victims.push_back(p);
        }
        ASSERT_FALSE(victims.empty());
        pid_t victim = victims[rng() % victims.size()];
        SCOPED_TRACE(fmt::format("signal {} to pid {}", signal, victim));
        ASSERT_EQ(kill(victim, signal), 0);
    }
    expectSurvived(run, wall, out, 3);
}

std::string wallName(const ::testing::TestParamInfo<Wall>& wall) { return wall.param.name(); }
INSTANTIATE_TEST_SUITE_P(Walls, RandomFaults, ::testing::Values(Wall{2, 2}, Wall{2, 3}), wallName);

TEST(Faults, TwoWorkersKilledAtOnce)
{
    const Wall wall{2, 3};
    ScopedTempDir out("fault-two");
    TesseraProcess run(wallRun(wall, out));
    waitUntilRendering(run);
    pid_t a = workerOfRank(run.pid(), 1), b = workerOfRank(run.pid(), 4);
    ASSERT_GT(a, 0);
    ASSERT_GT(b, 0);
    kill(a, SIGKILL);
    kill(b, SIGKILL);
    expectSurvived(run, wall, out, 2);
}

TEST(Faults, TheSameWorkerKilledAgainAfterItsRestart)
{
    const Wall wall{2, 2};
    ScopedTempDir out("fault-again");
    TesseraProcess run(wallRun(wall, out));
    waitUntilRendering(run);
    hit(run, 2, SIGKILL);
    ASSERT_TRUE(waitForLog(run, "worker 2: incarnation 1 rejoins", 60s)) << run.err();
    hit(run, 2, SIGKILL);
    ASSERT_TRUE(waitForLog(run, "worker 2: incarnation 2 rejoins", 60s)) << run.err();
    expectSurvived(run, wall, out, 2);
}

// The fence alone: with TESSERA_TEST_SPARE_HUNG=1 a worker declared hung is not killed. It is
// continued once the others have moved on; it must step aside (exit code 5) and disturb nothing.
TEST(Faults, AStoppedWorkerContinuedAfterItWasDeclaredDeadStepsAside)
{
    const Wall wall{2, 2};
    ScopedTempDir out("fault-continued");
    TesseraProcess run(wallRun(wall, out), {"TESSERA_TEST_SPARE_HUNG=1"});
    waitUntilRendering(run);
    pid_t victim = workerOfRank(run.pid(), 3);
    ASSERT_GT(victim, 0);
    ASSERT_EQ(kill(victim, SIGSTOP), 0);
    ASSERT_TRUE(waitForLog(run, "worker 3 (pid " + std::to_string(victim) + ") hung", 60s)) << run.err();
    std::this_thread::sleep_for(300ms);  // the others carry on meanwhile
    ASSERT_EQ(kill(victim, SIGCONT), 0);
    ASSERT_TRUE(waitForLog(run, "stepping aside", 30s)) << run.err();
    expectSurvived(run, wall, out, 1);
}

// What cannot be caused from outside: a lost device, abort() and a hung device inside.
TEST(Faults, ALostDeviceAnAbortAndAHungDeviceAreSurvived)
{
    const Wall wall{2, 2};
    ScopedTempDir out("fault-inside");
    TesseraProcess run(wallRun(wall, out), {"TESSERA_TEST_FAULT=1:30:device-lost,2:60:abort,0:90:hang"});
    expectSurvived(run, wall, out, 3);
    std::string faults = slurp(out / "stats-faults.csv");
    EXPECT_NE(faults.find("VK_ERROR_DEVICE_LOST"), std::string::npos) << faults;
    EXPECT_NE(faults.find("signal 6"), std::string::npos) << faults;
    EXPECT_NE(faults.find("hung"), std::string::npos) << faults;
}

// A crowd keeps its fault handling: a worker aborted and one whose device is lost come back,
// the survivors carry their tiles meanwhile, and every frame equals the single worker's.
TEST(Faults, AWallWithACrowdSurvivesItsWorkers)
{
    const Wall wall{2, 2};
    const std::vector<std::string> crowd{"--scene", "ground:120", "--crowd", "800", "--budget", "150K", "--frames", "60"};
    ScopedTempDir single("fault-crowd-single");
    std::vector<std::string> reference = wallRun(Wall{1, 1}, single, crowd);
    reference[std::find(reference.begin(), reference.end(), "--tile") - reference.begin() + 1] =
        fmt::format("{}x{}", wall.columns * kTileWidth, wall.rows * kTileHeight);
    ProcessResult alone = runTessera(reference);
    ASSERT_EQ(alone.exit_code, 0) << alone.err;

    ScopedTempDir out("fault-crowd");
    TesseraProcess run(wallRun(wall, out, crowd), {"TESSERA_TEST_FAULT=1:15:abort,2:30:device-lost"});
    const pid_t coordinator = run.pid();
    ProcessResult result = run.wait(5min);
    ASSERT_EQ(result.exit_code, 0) << result.err;
    EXPECT_GE(readCsv(out / "stats-faults.csv").size(), 2u) << result.out;
    EXPECT_EQ(differingFrames(single.path(), out.path(), 60), 0u) << "frames differ from the single worker's";
    EXPECT_TRUE(segmentsOf(coordinator).empty());
}

TEST(Faults, EveryWorkerGoneWithNoRestartLeftEndsWithOneLine)
{
    const Wall wall{1, 2};
    ScopedTempDir out("fault-all-gone");
    TesseraProcess run(wallRun(wall, out, {"--restarts", "0", "--frames", "100000"}));
    waitUntilRendering(run);
    std::vector<pid_t> workers{workerOfRank(run.pid(), 0), workerOfRank(run.pid(), 1)};
    for (pid_t w : workers) kill(w, SIGKILL);
    const pid_t coordinator = run.pid();
    ProcessResult result = run.wait(30s);
    EXPECT_EQ(result.exit_code, 1) << result.err;
    EXPECT_NE(lastLine(result.err).find("tessera: error: every worker is gone and no restart is left"), std::string::npos) << result.err;
    EXPECT_TRUE(segmentsOf(coordinator).empty());
}

TEST(Faults, TheCoordinatorDyingEndsEveryWorkerWithinASecond)
{
    const Wall wall{2, 2};
    ScopedTempDir out("fault-coordinator");
    TesseraProcess run(wallRun(wall, out, {"--frames", "100000"}));
    waitUntilRendering(run);
    std::vector<pid_t> workers = childProcesses(run.pid());
    ASSERT_EQ(workers.size(), 4u);
    pid_t coordinator = run.pid();
    std::vector<std::string> left = segmentsOf(coordinator);
    EXPECT_FALSE(left.empty());
    kill(coordinator, SIGKILL);
    run.wait(10s);
    auto deadline = std::chrono::steady_clock::now() + 1s;
    auto alive = [&] {
        for (pid_t w : workers)
            if (processRunning(w)) return true;
        return false;
    };
    while (alive() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(10ms);
    EXPECT_FALSE(alive()) << "a worker outlived its coordinator by a second";
    // The next run removes what the killed one left.
    ScopedTempDir next("fault-next");
    ProcessResult again = runTessera({"--log-level", "warn", "render", "--scene", "plant:10K", "--tile", "32x32", "--out", next.string()});
    EXPECT_EQ(again.exit_code, 0) << again.err;
    for (const std::string& name : left) EXPECT_FALSE(fs::exists("/dev/shm/" + name)) << name;
}

}  // namespace
}  // namespace tessera
