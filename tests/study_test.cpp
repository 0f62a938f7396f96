// `tessera study` as its users run it: a small grid run to the end and read back, an
// interrupted study (SIGINT, and a line cut short) resumed without redoing finished runs, a
// point the machine cannot run recorded as such, and bad study files refused in one line.
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tessera_process.h"
#include "util/image.h"
#include "wall_runs.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

fs::path writeStudy(const ScopedTempDir& dir, const std::string& name, const std::string& text)
{
    fs::path file = dir / name;
    std::ofstream(file) << text;
    return file;
}

// Two points (1 and 2 workers) x 2 repeats of a few frames.
std::string smallStudy(uint64_t frames)
{
    return fmt::format(R"({{"name": "small", "scene": "plant:300K", "frames": {}, "skip_frames": 1, "repeats": 2, "raster_threads": 0,
                          "grid": {{"workers": [1, 2], "screen": ["128x96"]}}, "plot": {{"figures": [
                            {{"file": "breakdown.png", "kind": "breakdown", "x": "workers"}},
                            {{"file": "speedup.png", "kind": "speedup"}},
                            {{"file": "line.png", "kind": "line", "x": "workers", "y": ["fps", "sync_ms"]}},
                            {{"file": "frames.png", "kind": "frames", "y": "fps", "series": "workers"}},
                            {{"file": "bars.png", "kind": "bars", "y": "fps", "label": ["workers"]}}]}}}})",
                       frames);
}

std::vector<std::string> lines(const fs::path& file)
{
    std::ifstream in(file);
    std::vector<std::string> out;
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
}

size_t count(const std::string& text, const std::string& what)
{
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
    return n;
}

TEST(Study, RunsEveryPointRepeatedAndInterleavedAndWritesMediansAndSpreads)
{
    ScopedTempDir dir("study-small");
    fs::path file = writeStudy(dir, "small.json", smallStudy(4));
    ProcessResult run = runTessera({"--log-level", "info", "study", file.string(), "--out", (dir / "out").string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_EQ(count(run.err, " runs; point "), 4u) << run.err;
    EXPECT_NE(run.err.find("left"), std::string::npos) << "progress with what is left: " << run.err;

    auto runs = readCsv(dir / "out" / "runs.csv");  // its first line is the study's stamp
    ASSERT_EQ(lines(dir / "out" / "runs.csv").front().rfind("# tessera study small ", 0), 0u);
    // Repeat by repeat, forwards then backwards.
    std::vector<std::pair<std::string, std::string>> order;
    for (const auto& r : lines(dir / "out" / "runs.csv"))
        if (!r.empty() && std::isdigit(static_cast<unsigned char>(r[0]))) order.push_back({r.substr(0, 1), r.substr(2, 1)});
    EXPECT_EQ(order, (std::vector<std::pair<std::string, std::string>>{{"0", "0"}, {"1", "0"}, {"1", "1"}, {"0", "1"}}));
    for (int p = 0; p < 2; ++p)
        for (int r = 0; r < 2; ++r) EXPECT_TRUE(fs::exists(dir / "out" / "runs" / fmt::format("p{:03}-r{}.csv", p, r)));

    auto results = readStatsColumns(dir / "out" / "results.csv");
    ASSERT_EQ(results.size(), 2u);
    for (const auto& row : results) {
        EXPECT_EQ(row.at("runs"), 2.0);
        EXPECT_GT(row.at("fps"), 0.0);
        EXPECT_LE(row.at("fps_min"), row.at("fps"));
        EXPECT_GE(row.at("fps_max"), row.at("fps"));
        // The components add up to the frame.
        double parts = 0.0;
        for (const char* c : {"lod_ms", "balance_ms", "out_of_core_ms", "reform_ms", "raster_ms", "exchange_ms", "sync_ms", "display_ms"})
            parts += row.at(c);
        EXPECT_NEAR(parts, row.at("frame_ms"), 0.1 * row.at("frame_ms"));
    }
    EXPECT_EQ(results[0].at("workers"), 1.0);
    EXPECT_NEAR(results[0].at("speedup"), 1.0, 1e-9);
    EXPECT_EQ(results[1].at("workers"), 2.0);
    EXPECT_NEAR(results[1].at("speedup"), results[1].at("fps") / results[0].at("fps"), 1e-3);
    std::string tables = slurp(dir / "out" / "tables.md");
    EXPECT_NE(tables.find("| workers | frames/s | speed-up (cores allow) |"), std::string::npos) << tables;

    // The plot script draws every kind of figure from what the study wrote.
    ProcessResult plots = runProgram("/usr/bin/python3", {std::string(TESSERA_SOURCE_DIR) + "/launch/studies/plot.py", (dir / "out").string()});
    ASSERT_EQ(plots.exit_code, 0) << plots.err;
    for (const char* png : {"breakdown.png", "speedup.png", "line.png", "frames.png", "bars.png"}) {
        ImageRgba8 image = readPng(dir / "out" / png);
        EXPECT_GT(image.width, 300u) << png;
    }

    // Run again: nothing is left to do, and nothing is redone.
    const std::string before = slurp(dir / "out" / "runs.csv");
    ProcessResult again = runTessera({"--log-level", "info", "study", file.string(), "--out", (dir / "out").string()});
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_EQ(count(again.err, " runs; point "), 0u) << again.err;
    EXPECT_EQ(slurp(dir / "out" / "runs.csv"), before);
}

TEST(Study, AnInterruptedStudyResumesWithoutRedoingFinishedRuns)
{
    ScopedTempDir dir("study-resume");
    fs::path file = writeStudy(dir, "small.json", smallStudy(40));
    const std::vector<std::string> args{"--log-level", "info", "study", file.string(), "--out", (dir / "out").string()};
    {
        TesseraProcess study(args);
        ASSERT_TRUE(waitForLog(study, " runs; point ", 120s)) << study.err();
        ASSERT_EQ(kill(study.pid(), SIGINT), 0);
        ProcessResult stopped = study.wait(2min);
        EXPECT_EQ(stopped.exit_code, 130) << stopped.err;
    }
    std::vector<std::string> kept = lines(dir / "out" / "runs.csv");
    const size_t finished = kept.size() - 2;
    ASSERT_GE(finished, 1u);
    ASSERT_LT(finished, 4u) << "the interrupt came too late to test a resume";
    // And a line cut short, as a write interrupted mid-line leaves it.
    std::ofstream(dir / "out" / "runs.csv", std::ios::app) << "3,1,ok,0.5,2";

    ProcessResult resumed = runTessera(args);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
    EXPECT_EQ(count(resumed.err, " runs; point "), 4 - finished) << resumed.err;
    std::vector<std::string> all = lines(dir / "out" / "runs.csv");
    ASSERT_EQ(all.size(), 6u);
    for (size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(all[i], kept[i]) << "a finished run was redone or changed";
    for (const auto& row : readStatsColumns(dir / "out" / "results.csv")) EXPECT_EQ(row.at("runs"), 2.0);
}

TEST(Study, APointTheDeviceCannotHoldIsRecordedAsFailedAndTheStudyGoesOn)
{
    ScopedTempDir dir("study-memory");
    fs::path file = writeStudy(dir, "memory.json", R"({"name": "memory", "scene": "plant:300K", "frames": 3, "skip_frames": 1,
        "repeats": 1, "grid": {"screen": ["128x96"], "device_memory": ["64K", ""]}})");
    ProcessResult run = runTessera({"--log-level", "warn", "study", file.string(), "--out", (dir / "out").string()});
    ASSERT_EQ(run.exit_code, 0) << run.err;
    auto results = readCsv(dir / "out" / "results.csv");
    ASSERT_EQ(results.size(), 2u);
    EXPECT_EQ(results[0].at("status").rfind("failed: ", 0), 0u) << results[0].at("status");
    EXPECT_EQ(results[0].at("runs"), "0");
    EXPECT_EQ(results[1].at("status"), "ok");
    EXPECT_NE(slurp(dir / "out" / "tables.md").find("| 64K | — (failed: "), std::string::npos);
}

// Every study shipped in launch/studies/, full and quick, is a valid study.
TEST(Study, EveryShippedStudyIsValidInBothVersions)
{
    size_t studies = 0;
    for (const auto& entry : fs::directory_iterator(fs::path(TESSERA_SOURCE_DIR) / "launch" / "studies")) {
        if (entry.path().extension() != ".json") continue;
        ++studies;
        for (bool quick : {false, true}) {
            std::vector<std::string> args{"study", entry.path().string(), "--list"};
            if (quick) args.push_back("--quick");
            ProcessResult run = runTessera(args);
            EXPECT_EQ(run.exit_code, 0) << entry.path() << (quick ? " --quick" : "") << "\n" << run.err;
            EXPECT_NE(run.out.find("point 0: "), std::string::npos) << run.out;
        }
    }
    EXPECT_GE(studies, 10u);
}

TEST(Study, BadStudyFilesAreOneLineErrors)
{
    ScopedTempDir dir("study-bad");
    const std::string grid = R"("grid": {"workers": [1]})";
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"{not json", "not valid JSON"},
        {"[1, 2]", "must be an object"},
        {R"({"grid": {"workers": [1]}})", "no \"name\""},
        {R"({"name": "x"})", "no \"grid\""},
        {R"({"name": "Bad Name", )" + grid + "}", "name \"Bad Name\""},
        {R"({"name": "x", "grdi": {}, )" + grid + "}", "unknown key \"grdi\""},
        {R"({"name": "x", "grid": {"gpus": [2]}})", "unknown key \"gpus\" in \"grid\""},
        {R"({"name": "x", "grid": {"workers": [0]}})", "grid.workers[0] is 0"},
        {R"({"name": "x", "grid": {"workers": ["2"]}})", "grid.workers[0] must be a whole number"},
        {R"({"name": "x", "grid": {"workers": []}})", "grid.workers is empty"},
        {R"({"name": "x", "grid": {"workers": [2], "wall": ["1x2"]}})", "not both"},
        {R"({"name": "x", "frames": 3, "skip_frames": 3, )" + grid + "}", "skip_frames 3 leaves none"},
        {R"({"name": "x", "repeats": 0, )" + grid + "}", "repeats is 0"},
        {R"({"name": "x", "grid": {"budget": ["lots"]}})", "grid.budget"},
        {R"({"name": "x", "grid": {"balance": ["fastest"]}})", "fastest"},
        {R"({"name": "x", "grid": {"screen": ["big"]}})", "grid.screen"},
        {R"({"name": "x", "grid": {"lod": ["yes"]}})", "grid.lod[0] must be true or false"},
        {R"({"name": "x", "grid": {"device_memory": ["lots"]}})", "grid.device_memory"},
        {R"({"name": "x", "quick": {"name": "y"}, )" + grid + "}", "unknown key \"name\" in \"quick\""},
        {R"({"name": "x", "grid": {"workers": [1], "strips": [1]}})", "grid.strips[0] is 1"},
        {R"({"name": "x", "grid": {"crowd": [-1]}})", "grid.crowd[0]"},
        {R"({"name": "x", "grid": {"crowd": [2000000]}})", "grid.crowd[0]"},
        {R"({"name": "x", "characters": "biped", )" + grid + "}", "characters: needs a crowd"},
        {R"({"name": "x", "characters": "centaur", "grid": {"crowd": [10]}})", "centaur"},
        {R"({"name": "x", "path": "walkthrough", "camera": "1,2,3,0,0,0", )" + grid + "}", "not both"},
        {R"({"name": "x", "camera": "1,2", )" + grid + "}", "camera"},
        {R"({"name": "x", "hang_timeout": 0, )" + grid + "}", "hang_timeout is 0"},
    };
    for (size_t i = 0; i < cases.size(); ++i) {
        const auto& [text, expected] = cases[i];
        fs::path file = writeStudy(dir, fmt::format("bad-{}.json", i), text);
        ProcessResult run = runTessera({"study", file.string(), "--out", (dir / fmt::format("out-{}", i)).string()});
        EXPECT_EQ(run.exit_code, 2) << text << "\n" << run.err;
        EXPECT_NE(run.err.find(expected), std::string::npos) << text << "\n" << run.err;
        EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
        EXPECT_FALSE(fs::exists(dir / fmt::format("out-{}", i) / "runs.csv")) << "nothing is started for a bad file: " << text;
    }
    ProcessResult missing = runTessera({"study", (dir / "none.json").string()});
    EXPECT_EQ(missing.exit_code, 2) << missing.err;

    // A directory that holds another study's runs is not mixed with this one's.
    fs::path first = writeStudy(dir, "first.json", R"({"name": "first", "frames": 2, "skip_frames": 1, "repeats": 1, "scene": "plant:300K",
        "grid": {"screen": ["64x48"]}})");
    fs::path second = writeStudy(dir, "second.json", R"({"name": "second", "frames": 2, "skip_frames": 1, "repeats": 1, "scene": "plant:300K",
        "grid": {"screen": ["64x48"]}})");
    ASSERT_EQ(runTessera({"study", first.string(), "--out", (dir / "shared").string()}).exit_code, 0);
    ProcessResult mixed = runTessera({"study", second.string(), "--out", (dir / "shared").string()});
    EXPECT_EQ(mixed.exit_code, 2) << mixed.err;
    EXPECT_NE(mixed.err.find("another study"), std::string::npos) << mixed.err;
}

}  // namespace
}  // namespace tessera
