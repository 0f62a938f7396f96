// `tessera render --transport mpi` as a user runs it: mpirun starts the coordinator (world
// rank 0) and one `tessera-worker --mpi` per tile. The pieces between workers of one machine
// go through the machine's shared-memory rings (the fast path) or, with --machine-exchange mpi,
// as MPI messages over TCP (--mca btl tcp,self) or Open MPI's shared memory (vader); between
// machines always over TCP. The composite must equal the
// shared-memory run's and the single worker's bit for bit. Machines are simulated on this one
// (TESSERA_TEST_RANKS_PER_NODE): each simulated machine's leader then really receives the
// scene and makes the segment its workers map, and the bytes sent between them are counted.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tessera_process.h"
#include "util/image.h"
#include "wall/wall_layout.h"
#include "wall_runs.h"

namespace tessera {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

const std::string kScene = "plant:150K";
constexpr uint64_t kFrames = 3;

std::string workerExecutable() { return (fs::path(TESSERA_EXECUTABLE).parent_path() / "tessera-worker").string(); }

struct Wall {
    uint32_t rows, columns, tile_width, tile_height;
    uint32_t workers() const { return rows * columns; }
    std::string wall() const { return std::to_string(rows) + "x" + std::to_string(columns); }
    std::string tile() const { return std::to_string(tile_width) + "x" + std::to_string(tile_height); }
};

// The options of every run of `wall` (either transport), writing its frames and stats to `out`.
std::vector<std::string> renderOptions(const Wall& wall, const fs::path& out, const std::vector<std::string>& extra = {})
{
    std::vector<std::string> args{"--scene", kScene, "--wall", wall.wall(), "--tile", wall.tile(), "--frames", std::to_string(kFrames),
                                  "--save-frames", "all", "--out", out.string(), "--stats", (out / "stats.csv").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
}

// mpirun's argument list for a wall of `workers` ranks: rank 0 tessera render, then the workers.
std::vector<std::string> mpirunArgs(uint32_t workers, const std::vector<std::string>& mpirun_options,
                                    const std::vector<std::string>& render_args)
{
    std::vector<std::string> args{"--allow-run-as-root", "--oversubscribe"};
    args.insert(args.end(), mpirun_options.begin(), mpirun_options.end());
    args.insert(args.end(), {"-np", "1", TESSERA_EXECUTABLE, "--log-level", "warn", "render", "--transport", "mpi"});
    args.insert(args.end(), render_args.begin(), render_args.end());
    args.insert(args.end(), {":", "-np", std::to_string(workers), workerExecutable(), "--mpi", "--log-level", "warn"});
    return args;
}

ProcessResult runMpiWall(uint32_t workers, const std::vector<std::string>& mpirun_options, const std::vector<std::string>& render_args)
{
    TesseraProcess job(mpirunArgs(workers, mpirun_options, render_args), {}, TESSERA_MPIEXEC);
    return job.wait(5min);
}

struct Case {
    const char* name;
    Wall wall;
    std::vector<std::string> mpirun;  // mpirun options besides the root and oversubscription ones
    std::vector<std::string> render;  // render options besides the wall's
};

void PrintTo(const Case& c, std::ostream* out) { *out << c.name; }

class MpiComposite : public testing::TestWithParam<Case> {};

TEST_P(MpiComposite, EqualsTheSharedMemoryRunAndTheSingleWorkerRender)
{
    const Case& c = GetParam();
    ScopedTempDir dir(std::string("mpi-wall-") + c.name);
    ProcessResult mpi = runMpiWall(c.wall.workers(), c.mpirun, renderOptions(c.wall, dir / "mpi", c.render));
    ASSERT_EQ(mpi.exit_code, 0) << mpi.err;
    ProcessResult shm = runTessera([&] {
        std::vector<std::string> args{"--log-level", "warn", "render"};
        // The same run, less the options that only an MPI run takes.
        const std::vector<std::string> options = renderOptions(c.wall, dir / "shm", c.render);
        for (size_t i = 0; i < options.size(); ++i) {
            if (options[i] == "--scene-share" || options[i] == "--machine-exchange") {
                ++i;
                continue;
            }
            args.push_back(options[i]);
        }
        return args;
    }());
    ASSERT_EQ(shm.exit_code, 0) << shm.err;
    EXPECT_EQ(differingFrames(dir / "mpi", dir / "shm", kFrames), 0u) << "MPI and shared memory differ";

    // The single worker draws the whole screen (with the same crowd, when there is one).
    const uint32_t width = c.wall.tile_width * c.wall.columns, height = c.wall.tile_height * c.wall.rows;
    fs::path single = dir / "single";
    std::vector<std::string> one{"--log-level", "warn", "render", "--scene", kScene, "--workers", "1", "--tile",
                                 std::to_string(width) + "x" + std::to_string(height), "--frames", std::to_string(kFrames),
                                 "--save-frames", "all", "--out", single.string()};
    for (size_t i = 0; i + 1 < c.render.size(); ++i)
        if (c.render[i] == "--crowd") one.insert(one.end(), {"--crowd", c.render[i + 1]});
    ProcessResult reference = runTessera(one);
    ASSERT_EQ(reference.exit_code, 0) << reference.err;
    EXPECT_EQ(differingFrames(dir / "mpi", single, kFrames), 0u) << "MPI and the single worker differ";

    // The regions moved off the tiles (else the exchange moved nothing worth comparing), and
    // every worker of every frame reported.
    std::vector<std::map<std::string, double>> rows = readStatsColumns(dir / "mpi" / "stats.csv");
    ASSERT_EQ(rows.size(), kFrames * c.wall.workers());
    double sent = 0.0;
    for (const auto& row : rows) sent += row.at("bytes_sent");
    EXPECT_GT(sent, 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    Walls, MpiComposite,
    testing::Values(Case{"two_by_two_every_piece_over_tcp", {2, 2, 160, 120}, {"--mca", "btl", "tcp,self"}, {"--machine-exchange", "mpi"}},
                    Case{"two_by_two_through_the_machines_rings", {2, 2, 160, 120}, {"--mca", "btl", "tcp,self"}, {}},
                    Case{"two_by_three_rings_within_and_tcp_between_three_machines", {2, 3, 120, 100},
                         {"--mca", "btl", "tcp,self", "-x", "TESSERA_TEST_RANKS_PER_NODE=3"}, {"--crowd", "40"}},
                    Case{"two_by_two_over_open_mpis_shared_memory", {2, 2, 160, 120}, {"--mca", "btl", "vader,self"},
                         {"--machine-exchange", "mpi"}},
                    Case{"two_by_three_scene_from_its_cache_file_on_three_machines", {2, 3, 120, 100},
                         {"--mca", "btl", "tcp,self", "-x", "TESSERA_TEST_RANKS_PER_NODE=2"},
                         {"--scene-share", "file", "--crowd", "40"}}),
    [](const testing::TestParamInfo<Case>& param) { return std::string(param.param.name); });

// With machines simulated as pairs of world ranks (the coordinator and worker 0, workers 1
// and 2, workers 3 and 4, worker 5), each worker's bytes to other machines are exactly the
// pieces of its region that fall into the tiles of workers elsewhere; on one machine, none.
TEST(MpiWall, BytesSentBetweenMachinesAreTheRegionPiecesForOtherMachinesTiles)
{
    const Wall wall{2, 3, 120, 100};
    WallLayout layout;
    layout.rows = wall.rows;
    layout.columns = wall.columns;
    layout.tile_width = wall.tile_width;
    layout.tile_height = wall.tile_height;
    for (bool simulated : {false, true}) {
        SCOPED_TRACE(simulated ? "four simulated machines" : "one machine");
        ScopedTempDir dir(simulated ? "mpi-bytes-apart" : "mpi-bytes-one");
        std::vector<std::string> mpirun{"--mca", "btl", "tcp,self"};
        if (simulated) mpirun.insert(mpirun.end(), {"-x", "TESSERA_TEST_RANKS_PER_NODE=2"});
        ProcessResult run = runMpiWall(wall.workers(), mpirun, renderOptions(wall, dir.path()));
        ASSERT_EQ(run.exit_code, 0) << run.err;
        auto machine = [](uint32_t worker) { return (worker + 1) / 2; };  // world rank / 2
        double between = 0.0;
        for (const auto& row : readStatsColumns(dir / "stats.csv")) {
            const uint32_t w = uint32_t(row.at("worker"));
            const PixelRect region{uint32_t(row.at("region_x")), uint32_t(row.at("region_y")), uint32_t(row.at("region_width")),
                                   uint32_t(row.at("region_height"))};
            uint64_t expected = 0;
            for (uint32_t t = 0; t < wall.workers(); ++t)
                if (t != w && simulated && machine(t) != machine(w)) expected += intersect(region, layout.tile(t)).area() * 4;
            EXPECT_EQ(uint64_t(row.at("bytes_sent_between_nodes")), expected) << "frame " << row.at("frame") << ", worker " << w;
            EXPECT_LE(row.at("bytes_sent_between_nodes"), row.at("bytes_sent"));
            between += row.at("bytes_sent_between_nodes");
        }
        if (simulated) {
            EXPECT_GT(between, 0.0);
            EXPECT_NE(run.out.find("between machines"), std::string::npos) << run.out;
        }
    }
}

// The trace gathers every rank's events: the coordinator and one process per worker, named
// with its MPI rank and machine, each with its frame-loop steps.
TEST(MpiWall, TheTraceHoldsEveryRanksEvents)
{
    const Wall wall{2, 2, 160, 120};
    ScopedTempDir dir("mpi-trace");
    ProcessResult run = runMpiWall(wall.workers(), {"--mca", "btl", "tcp,self", "-x", "TESSERA_TEST_RANKS_PER_NODE=2"},
                                   renderOptions(wall, dir.path(), {"--trace", (dir / "trace.json").string()}));
    ASSERT_EQ(run.exit_code, 0) << run.err;
    const std::string trace = slurp(dir / "trace.json");
    EXPECT_NE(trace.find("\"coordinator\""), std::string::npos);
    for (uint32_t w = 0; w < wall.workers(); ++w)
        EXPECT_TRUE(std::regex_search(trace, std::regex("worker " + std::to_string(w) + " \\([^\"]*MPI rank " + std::to_string(w + 1) + " on ")))
            << "worker " << w;
    for (const char* step : {"camera sync", "render sync", "frame exchange", "display sync", "camera barrier"})
        EXPECT_NE(trace.find(std::string("\"") + step + "\""), std::string::npos) << step;
}

// A worker that cannot go on (here: a device that does not exist) ends the run with one line
// naming it, its MPI rank and its machine, exit code 2 for bad input, and nothing left behind.
TEST(MpiWall, AFailingWorkerEndsTheRunWithOneLineNamingItsRankAndMachine)
{
    const Wall wall{2, 2, 160, 120};
    ScopedTempDir dir("mpi-bad-device");
    const std::set<std::string> before = shmEntries();
    TesseraProcess job(mpirunArgs(wall.workers(), {"--mca", "btl", "tcp,self"}, renderOptions(wall, dir.path(), {"--device", "0,0,7,0"})),
                       {}, TESSERA_MPIEXEC);
    std::set<pid_t> pids{job.pid()};
    for (pid_t child : childProcesses(job.pid())) pids.insert(child);
    ProcessResult run = job.wait(60s);
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_TRUE(std::regex_search(run.err, std::regex(R"(tessera: error: worker 2 \(MPI rank 3 on \S+\): --device 7)"))) << run.err;
    EXPECT_TRUE(shmLeftBehind(before, pids).empty());
}

// Open MPI 4.1 ends the job when a rank dies: a worker killed mid-run ends the whole run within
// seconds, mpirun's line names its rank and node, no rank outlives it and no segment is left.
TEST(MpiWall, AKilledWorkerRankEndsTheRunWithinSecondsNamingItsRankAndNode)
{
    const Wall wall{2, 2, 160, 120};
    ScopedTempDir dir("mpi-killed");
    const std::set<std::string> before = shmEntries();
    std::vector<std::string> options = renderOptions(wall, dir.path(), {"--frames", "100000", "--save-frames", "none"});
    TesseraProcess job(mpirunArgs(wall.workers(), {"--mca", "btl", "tcp,self", "-x", "TESSERA_TEST_RANKS_PER_NODE=3"}, options), {},
                       TESSERA_MPIEXEC);
    std::vector<pid_t> ranks = childrenWith(job.pid(), "--mpi", wall.workers(), 60s);
    ASSERT_EQ(ranks.size(), size_t(wall.workers())) << job.err();
    std::set<pid_t> pids(ranks.begin(), ranks.end());
    pids.insert(job.pid());
    for (pid_t child : childProcesses(job.pid())) pids.insert(child);
    // Drawing frames by now: the stats file is written only at the end, so wait a little.
    std::this_thread::sleep_for(3s);
    ASSERT_EQ(kill(ranks[1], SIGKILL), 0);
    const auto killed = std::chrono::steady_clock::now();
    ProcessResult run = job.wait(60s);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
    EXPECT_NE(run.exit_code, 0);
    EXPECT_NE(run.exit_code, -1) << "mpirun was still running after 60 s";
    EXPECT_LT(seconds, 15.0);
    EXPECT_TRUE(std::regex_search(run.err, std::regex(R"(process rank 2 with PID [0-9]+ on node \S+ exited on signal 9)"))) << run.err;
    for (pid_t p : pids) EXPECT_FALSE(processRunning(p)) << "process " << p << " outlived the job";
    EXPECT_TRUE(shmLeftBehind(before, pids).empty());
}

TEST(MpiWall, TheWrongNumberOfRanksIsOneLineAndExitCodeTwo)
{
    ScopedTempDir dir("mpi-ranks");
    ProcessResult run = runMpiWall(3, {"--mca", "btl", "tcp,self"}, renderOptions({2, 2, 160, 120}, dir.path()));
    EXPECT_EQ(run.exit_code, 2);
    EXPECT_NE(run.err.find("tessera: error: --transport mpi: a 4-worker wall needs 5 MPI ranks (the coordinator and a rank per worker), not 4"),
              std::string::npos)
        << run.err;
    // Not under mpirun at all: one line, and no MPI banner after it.
    expectOneLineError(runTessera({"--log-level", "off", "render", "--transport", "mpi", "--out", dir.string()}),
                       "--transport mpi: not under mpirun");
    ProcessResult share = runTessera({"render", "--scene-share", "file", "--out", dir.string()});
    EXPECT_EQ(share.exit_code, 2);
    EXPECT_NE(share.err.find("--scene-share file: only with --transport mpi"), std::string::npos) << share.err;
}

// launch/mpi-wall writes the mpirun line from a wall file with a host per tile: here every
// host is this machine, under two names, and tiles without a host run beside the coordinator.
TEST(MpiWall, TheLauncherRunsAWallFileWithAHostPerTile)
{
    ScopedTempDir dir("mpi-launcher");
    const fs::path wall_file = dir / "wall.json";
    char host[256] = {};
    gethostname(host, sizeof host - 1);
    {
        std::FILE* f = std::fopen(wall_file.c_str(), "w");
        ASSERT_NE(f, nullptr);
        std::fprintf(f, R"({"rows": 2, "columns": 2, "tile": [160, 120], "tiles": [{"host": "localhost"}, {"host": "localhost"}, {"host": "%s"}, {}]})",
                     host);
        std::fclose(f);
    }
    const std::string launcher = std::string(TESSERA_SOURCE_DIR) + "/launch/mpi-wall";
    const std::string bin = fs::path(TESSERA_EXECUTABLE).parent_path().string();
    setenv("TESSERA_BIN", bin.c_str(), 1);
    setenv("TESSERA_LOG_LEVEL", "warn", 1);
    setenv("MPIRUN_ARGS", "--allow-run-as-root --oversubscribe --mca btl tcp,self", 1);
    ProcessResult print = runProgram(launcher, {wall_file.string(), "--print", "--frames", "2"});
    ASSERT_EQ(print.exit_code, 0) << print.err;
    EXPECT_NE(print.out.find("-np 2 --host localhost:2 " + bin + "/tessera-worker --mpi"), std::string::npos) << print.out;
    EXPECT_NE(print.out.find(std::string("-np 1 --host ") + host + ":1 " + bin + "/tessera-worker --mpi"), std::string::npos) << print.out;
    ProcessResult run = runProgram(launcher, {wall_file.string(), "--scene", kScene, "--frames", std::to_string(kFrames), "--save-frames",
                                              "all", "--out", (dir / "mpi").string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(differingFrames(dir / "mpi", singleWorkerFrames(kScene, 320, 240, kFrames), kFrames), 0u);
    ProcessResult broken = runProgram(launcher, {(dir / "missing.json").string()});
    EXPECT_EQ(broken.exit_code, 2);
    EXPECT_NE(broken.err.find("missing.json"), std::string::npos) << broken.err;
}

// A study under mpirun: every point's wall runs on the job's first ranks (walls of 1, 2 and 4
// workers in a job of 4), a point that cannot run (device memory too small) is a failed result
// and the study goes on, and every frame's LOD selection is what the study over shared memory
// selected. Too few ranks for the largest point is one line and exit code 2.
TEST(MpiWall, AStudyRunsEachPointOnTheFirstRanksAndOutlivesAFailingPoint)
{
    ScopedTempDir dir("mpi-study");
    const fs::path study = dir / "study.json";
    {
        std::FILE* f = std::fopen(study.c_str(), "w");
        ASSERT_NE(f, nullptr);
        std::fprintf(f, R"({"name": "mpi", "scene": "%s", "frames": 3, "skip_frames": 1, "repeats": 1,
                            "grid": {"workers": [1, 2, 4], "screen": ["320x240"], "budget": ["100K"], "device_memory": ["", "1K"]}})",
                     kScene.c_str());
        std::fclose(f);
    }
    const std::vector<std::string> worker{workerExecutable(), "--mpi", "--log-level", "off"};
    auto mpiStudy = [&](uint32_t ranks, const fs::path& out) {
        std::vector<std::string> args{"--allow-run-as-root", "--oversubscribe", "--mca", "btl", "tcp,self", "-np", "1", TESSERA_EXECUTABLE,
                                      "--log-level", "warn", "study", study.string(), "--transport", "mpi", "--out", out.string(),
                                      ":", "-np", std::to_string(ranks)};
        args.insert(args.end(), worker.begin(), worker.end());
        TesseraProcess job(args, {}, TESSERA_MPIEXEC);
        return job.wait(5min);
    };
    ProcessResult mpi = mpiStudy(4, dir / "mpi");
    ASSERT_EQ(mpi.exit_code, 0) << mpi.err;
    ProcessResult shm = runTessera({"--log-level", "warn", "study", study.string(), "--out", (dir / "shm").string()});
    ASSERT_EQ(shm.exit_code, 0) << shm.err;
    std::vector<std::map<std::string, std::string>> mpi_runs = readCsv(dir / "mpi" / "results.csv"), shm_runs = readCsv(dir / "shm" / "results.csv");
    ASSERT_EQ(mpi_runs.size(), 6u);
    ASSERT_EQ(shm_runs.size(), 6u);
    size_t failed = 0;
    for (size_t i = 0; i < mpi_runs.size(); ++i) {
        const std::string point = mpi_runs[i].at("point");
        SCOPED_TRACE("point " + point);
        const bool ok = mpi_runs[i].at("status") == "ok";
        EXPECT_EQ(ok, mpi_runs[i].at("device_memory") == "device") << mpi_runs[i].at("status");
        EXPECT_EQ(ok, shm_runs[i].at("status") == "ok");
        if (!ok) {
            ++failed;
            EXPECT_NE(mpi_runs[i].at("status").find("(MPI rank "), std::string::npos) << mpi_runs[i].at("status");
            continue;
        }
        const std::string file = "p00" + point + "-r0.csv";
        std::vector<std::map<std::string, double>> a = readStatsColumns(dir / "mpi" / "runs" / file), b = readStatsColumns(dir / "shm" / "runs" / file);
        ASSERT_EQ(a.size(), 3u * std::stoul(mpi_runs[i].at("workers")));
        ASSERT_EQ(a.size(), b.size());
        for (size_t r = 0; r < a.size(); ++r) {
            EXPECT_EQ(a[r].at("selection_hash"), b[r].at("selection_hash")) << "row " << r;
            EXPECT_EQ(a[r].at("region_width"), b[r].at("region_width")) << "row " << r;
        }
    }
    EXPECT_EQ(failed, 3u);
    ProcessResult few = mpiStudy(2, dir / "few");
    EXPECT_EQ(few.exit_code, 2);
    EXPECT_NE(few.err.find("tessera: error: --transport mpi: the largest 4-worker wall needs at least 5 MPI ranks"), std::string::npos)
        << few.err;
}

}  // namespace
}  // namespace tessera
