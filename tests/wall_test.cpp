// The display wall end to end: real coordinator and worker processes, the composite
// compared bit for bit with a single-worker render, workers killed mid-run.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "source/scene_source.h"
#include "scene/camera_path.h"
#include "tessera_process.h"
#include "wall_runs.h"
#include "util/image.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// The screen divides evenly for every layout below.
constexpr uint32_t kScreenWidth = 240, kScreenHeight = 180;

struct Layout {
    uint32_t rows, columns;
};

struct CsvRow {
    uint64_t frame;
    uint32_t worker, x, y, width, height;
};

std::vector<CsvRow> readStats(const fs::path& file)
{
    std::vector<CsvRow> rows;
    for (const auto& row : readStatsColumns(file))
        rows.push_back({uint64_t(row.at("frame")), uint32_t(row.at("worker")), uint32_t(row.at("region_x")), uint32_t(row.at("region_y")),
                        uint32_t(row.at("region_width")), uint32_t(row.at("region_height"))});
    return rows;
}

// Two frames of the scene's walkthrough, an overview and a close-up, as a path file.
fs::path twoFramePath(const std::string& spec, const ScopedTempDir& dir)
{
    Scene scene = loadScene(spec);
    CameraPath walk = walkthroughPath(scene.view(), float(kScreenWidth) / float(kScreenHeight));
    CameraPath two{{walk.at(60), walk.at(kWalkthroughFrames / 2 + 90)}};
    fs::path file = dir / "path.json";
    saveCameraPath(two, file);
    return file;
}

ProcessResult renderWall(const std::string& scene, const fs::path& path, Layout layout, const fs::path& out,
                         const std::vector<std::string>& extra = {})
{
    uint32_t tile_w = kScreenWidth / layout.columns, tile_h = kScreenHeight / layout.rows;
    std::vector<std::string> args{"--log-level", "warn", "render", "--scene", scene, "--wall",
                                  std::to_string(layout.rows) + "x" + std::to_string(layout.columns), "--tile",
                                  std::to_string(tile_w) + "x" + std::to_string(tile_h), "--path", path.string(), "--frames", "2",
                                  "--save-frames", "all", "--out", out.string(), "--stats", (out / "stats.csv").string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return runTessera(args);
}

const std::vector<Layout> kAllLayouts{{1, 2}, {2, 1}, {1, 3}, {2, 2}, {1, 5}, {2, 3}};

void expectCompositeEqualsSingleWorker(const std::string& scene, const std::string& label,
                                       const std::vector<std::string>& extra = {},
                                       const std::vector<Layout>& layouts = kAllLayouts)
{
    ScopedTempDir dir("wall-equality-" + label);
    fs::path path = twoFramePath(scene, dir);
    ProcessResult single = renderWall(scene, path, {1, 1}, dir / "1x1", extra);
    ASSERT_EQ(single.exit_code, 0) << single.err;
    for (const auto& row : readStatsColumns(dir / "1x1" / "stats.csv"))
        ASSERT_EQ(row.at("degraded"), 0.0) << "the single worker lowered N to fit its memory";

    for (Layout layout : layouts) {
        std::string name = std::to_string(layout.rows) + "x" + std::to_string(layout.columns);
        SCOPED_TRACE(label + " on a " + name + " wall");
        ProcessResult run = renderWall(scene, path, layout, dir / name, extra);
        ASSERT_EQ(run.exit_code, 0) << run.err;
        for (const auto& row : readStatsColumns(dir / name / "stats.csv"))
            ASSERT_EQ(row.at("degraded"), 0.0) << "a worker lowered N: the selections differ";

        std::vector<CsvRow> stats = readStats(dir / name / "stats.csv");
        uint32_t workers = layout.rows * layout.columns;
        ASSERT_EQ(stats.size(), 2u * workers);
        for (uint64_t frame = 0; frame < 2; ++frame) {
            // The test means something only where the balancer moved regions off the tiles.
            uint32_t tile_w = kScreenWidth / layout.columns, tile_h = kScreenHeight / layout.rows;
            bool moved = false;
            for (const CsvRow& row : stats) {
                if (row.frame != frame) continue;
                uint32_t column = row.worker / layout.rows, r = row.worker % layout.rows;
                moved |= row.x != column * tile_w || row.y != r * tile_h || row.width != tile_w || row.height != tile_h;
            }
            EXPECT_TRUE(moved) << "frame " << frame << ": every region equals its tile";

            std::string file = "wall-000" + std::to_string(frame) + ".png";
            ImageRgba8 expected = readPng(dir / "1x1" / file);
            ImageRgba8 composite = readPng(dir / name / file);
            ASSERT_EQ(composite.width, expected.width);
            ASSERT_EQ(composite.height, expected.height);
            ImageDifference diff = compareImages(composite, expected);
            EXPECT_EQ(diff.differing_pixels, 0u) << "frame " << frame << ", max delta " << diff.max_channel_delta;
        }
    }
}

TEST(Wall, CompositeEqualsTheSingleWorkerRenderOnTheDefaultScene)
{
    expectCompositeEqualsSingleWorker("plant", "plant");
}

// LOD with a small budget N on a replicated scene, far-field proxies in view, and workers whose
// device memory is below the scene's geometry: every worker reads the same LODs, streams what
// its region lacks, and the composite is still the single worker's render.
TEST(Wall, CompositeEqualsTheSingleWorkerRenderWithLodUnderADeviceMemoryBudgetBelowTheScene)
{
    const std::string scene = "plant:2M";
    const uint64_t budget = 6ull << 20;
    Scene plain = loadScene(scene);
    ASSERT_LT(budget, plain.vertices.size() * sizeof(Vertex) + plain.indices.size() * sizeof(uint32_t));
    std::vector<std::string> extra{"--replicate", "2x2", "--budget", "50K", "--device-memory", std::to_string(budget)};
    expectCompositeEqualsSingleWorker(scene, "lod-budget", extra, {{1, 2}, {2, 2}, {2, 3}});

    ScopedTempDir dir("wall-lod-memory");
    ProcessResult run = renderWall(scene, twoFramePath(scene, dir), {2, 2}, dir.path(), extra);
    ASSERT_EQ(run.exit_code, 0) << run.err;
    auto rows = readStatsColumns(dir / "stats.csv");
    ASSERT_EQ(rows.size(), 8u);
    // Every worker of a frame selected the same LODs.
    for (const auto& row : rows) EXPECT_EQ(row.at("selection_hash"), rows[size_t(row.at("frame")) * 4].at("selection_hash"));
    for (const auto& row : rows) {
        EXPECT_LE(row.at("device_bytes"), double(budget));
        EXPECT_LE(row.at("selected_triangles"), 50'000.0);
        // The cut goes through far-field proxies, so the composite above was checked with them.
        EXPECT_GT(row.at("proxies"), 0.0);
        EXPECT_GT(row.at("resident_bytes"), 0.0);
        EXPECT_LE(row.at("resident_bytes"), row.at("device_bytes"));
    }
}

// Skinned, animated instances with their own LODs, balanced with the ground under them: every
// worker places the crowd itself for each frame, and the composite is the single worker's.
TEST(Wall, CompositeEqualsTheSingleWorkerRenderWithACrowd)
{
    expectCompositeEqualsSingleWorker("ground:120", "crowd", {"--crowd", "1500", "--budget", "400K"}, {{1, 2}, {2, 2}, {2, 3}});
}

TEST(Wall, CompositeEqualsTheSingleWorkerRenderOnAGltfFile)
{
    // A Khronos CAD sample (Debian's assimp-testmodels, installed by launch/setup).
    const fs::path engine = "/usr/share/assimp/models/glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb";
    ASSERT_TRUE(fs::exists(engine)) << engine << " is missing: run launch/setup";
    expectCompositeEqualsSingleWorker(engine.string(), "engine");
}

// Walls of any size: five 4K monitors in a row make a 19,200 x 2,160 screen, wider than any
// device's largest image. Every worker, the single one included, holds render targets of a
// canvas block only: a device memory budget of 64 MiB is far below one whole-screen target
// (19200 x 2160 x 8 bytes = 316 MiB). The exchange is sized by what regions send.
TEST(Wall, AOneByFiveWallOfFourKTilesEqualsTheSingleWorkerRender)
{
    ScopedTempDir dir("wall-1x5-4k");
    auto run = [&](const std::string& wall, const std::string& tile, const std::string& name) {
        return runTessera({"--log-level", "debug", "render", "--scene", "plant:300K", "--wall", wall, "--tile", tile,
                           "--device-memory", "64M", "--out", (dir / name).string(), "--stats", (dir / name / "stats.csv").string()});
    };
    ProcessResult single = run("1x1", "19200x2160", "single");
    ASSERT_EQ(single.exit_code, 0) << single.err.substr(0, 2000);
    ProcessResult five = run("1x5", "3840x2160", "five");
    ASSERT_EQ(five.exit_code, 0) << five.err.substr(0, 2000);
    ImageRgba8 expected = readPng(dir / "single" / "wall-0000.png"), composite = readPng(dir / "five" / "wall-0000.png");
    ASSERT_EQ(composite.width, 19200u);
    ASSERT_EQ(composite.height, 2160u);
    EXPECT_EQ(compareImages(composite, expected).differing_pixels, 0u);
    for (const auto& row : readStatsColumns(dir / "five" / "stats.csv")) {
        EXPECT_LE(row.at("device_bytes"), 64.0 * (1 << 20));
        EXPECT_EQ(row.at("degraded"), 0.0);
    }
    std::smatch m;
    ASSERT_TRUE(std::regex_search(five.err, m, std::regex(R"(exchange: rings of (\d+) KiB, ([0-9.]+) MiB in all)"))) << five.err.substr(0, 2000);
    // Two slots per worker, rings to four others each: 80 MiB at most, where rings of two
    // whole tiles per ordered pair would take 1.3 GiB.
    EXPECT_LE(std::stod(m[2]), 80.0);
}

TEST(Wall, RegionsTileTheScreenInEveryFrameAndEveryMode)
{
    for (const char* mode : {"even", "bisect", "time", "strips", "lookahead"}) {
        SCOPED_TRACE(mode);
        ScopedTempDir dir(std::string("wall-modes-") + mode);
        ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:300K", "--workers", "4", "--tile",
                                        "64x48", "--frames", "6", "--balance", mode, "--save-frames", "none", "--out",
                                        dir.string(), "--stats", (dir / "stats.csv").string()});
        ASSERT_EQ(run.exit_code, 0) << run.err;
        std::vector<CsvRow> stats = readStats(dir / "stats.csv");
        ASSERT_EQ(stats.size(), 6u * 4u);
        for (uint64_t frame = 0; frame < 6; ++frame) {
            std::vector<int> owners(128 * 96, 0);
            for (const CsvRow& row : stats) {
                if (row.frame != frame) continue;
                ASSERT_LE(row.x + row.width, 128u);
                ASSERT_LE(row.y + row.height, 96u);
                for (uint32_t y = row.y; y < row.y + row.height; ++y)
                    for (uint32_t x = row.x; x < row.x + row.width; ++x) ++owners[y * 128 + x];
            }
            EXPECT_TRUE(std::all_of(owners.begin(), owners.end(), [](int n) { return n == 1; })) << "frame " << frame;
        }
        if (std::string(mode) == "even") {
            for (const CsvRow& row : stats) EXPECT_EQ(row.width * row.height, 64u * 48u);
        }
    }
}

TEST(Wall, RegionOutlinesMarkTheRegionBorders)
{
    ScopedTempDir dir("wall-outlines");
    auto run = [&](const char* name, bool outlines) {
        std::vector<std::string> args{"--log-level", "warn", "render", "--scene", "plant:300K", "--workers", "2", "--tile", "80x60",
                                      "--out", (dir / name).string()};
        if (outlines) args.push_back("--region-outlines");
        return runTessera(args);
    };
    ASSERT_EQ(run("plain", false).exit_code, 0);
    ASSERT_EQ(run("outlined", true).exit_code, 0);
    ImageDifference diff = compareImages(readPng(dir / "plain" / "wall-0000.png"), readPng(dir / "outlined" / "wall-0000.png"));
    // Two regions' 2-pixel borders: at least the screen's outer frame.
    EXPECT_GE(diff.differing_pixels, 2u * (160 + 60));
}

// Starts a long run and waits until it is rendering frames.
void waitUntilRendering(TesseraProcess& process)
{
    auto deadline = std::chrono::steady_clock::now() + 120s;
    while (process.err().find("/1000000 (") == std::string::npos && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(50ms);
    ASSERT_NE(process.err().find("/1000000 ("), std::string::npos) << process.err();
}

std::vector<std::string> longRun(const std::string& workers, const ScopedTempDir& out)
{
    // A long sync timeout: ending within seconds must come from noticing the death.
    return {"--log-level", "info", "render", "--scene", "plant:200K", "--workers", workers, "--tile", "64x64", "--frames", "1000000",
            "--save-frames", "none", "--out", out.string(), "--sync-timeout", "600"};
}

TEST(Wall, CtrlCStopsTheRunCleanly)
{
    ScopedTempDir out("wall-interrupted");
    TesseraProcess tessera(longRun("2", out));
    waitUntilRendering(tessera);
    std::vector<pid_t> workers = childProcesses(tessera.pid());
    ASSERT_EQ(kill(tessera.pid(), SIGINT), 0);
    ProcessResult result = tessera.wait(30s);
    EXPECT_EQ(result.exit_code, 130) << result.err;
    EXPECT_TRUE(segmentsOf(tessera.pid()).empty());
    for (pid_t w : workers) EXPECT_FALSE(processRunning(w)) << "worker " << w << " still runs";
}

TEST(Wall, AStaleSegmentOfAKilledRunIsRemovedAtStart)
{
    // A process that is gone for sure: a child that has exited and been reaped.
    pid_t dead = fork();
    if (dead == 0) _exit(0);
    waitpid(dead, nullptr, 0);
    fs::path stale = "/dev/shm/tessera-" + std::to_string(dead) + "-control-0123abcd";
    std::ofstream(stale) << "left over";
    ASSERT_TRUE(fs::exists(stale));
    ScopedTempDir out("wall-stale");
    ProcessResult run = runTessera({"--log-level", "warn", "render", "--scene", "plant:10K", "--tile", "32x32", "--out", out.string()});
    EXPECT_EQ(run.exit_code, 0) << run.err;
    EXPECT_FALSE(fs::exists(stale));
}

}  // namespace
}  // namespace tessera
