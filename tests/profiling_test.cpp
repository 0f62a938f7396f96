// Profiling as its users meet it: the Chrome trace of real wall runs parsed as JSON (one track
// per worker, events nested, frames as asked, faults marked), the statistics overlay drawn only
// when asked, and the options' one-line errors.
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tessera_process.h"
#include "util/image.h"

namespace tessera {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kScene = "plant:300K";

std::vector<std::string> wallRun(const std::string& wall, const std::string& tile, uint64_t frames, const ScopedTempDir& out,
                                 const std::vector<std::string>& extra)
{
    std::vector<std::string> args{"--log-level", "warn", "render", "--scene", kScene, "--wall", wall, "--tile", tile, "--frames",
                                  std::to_string(frames), "--out", out.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
}

json readTrace(const fs::path& file)
{
    std::string text = slurp(file);
    json trace = json::parse(text, nullptr, false);
    EXPECT_FALSE(trace.is_discarded()) << file << " is not JSON";
    return trace;
}

struct Track {
    std::string process;
    std::string thread;
    std::vector<json> events;  // complete events
};

// (pid, tid) -> its names and complete events.
std::map<std::pair<int64_t, int64_t>, Track> tracksOf(const json& trace)
{
    std::map<int64_t, std::string> processes;
    std::map<std::pair<int64_t, int64_t>, Track> tracks;
    for (const json& e : trace.at("traceEvents")) {
        const std::string ph = e.at("ph");
        if (ph == "M" && e.at("name") == "process_name") processes[e.at("pid")] = e.at("args").at("name");
        if (ph == "M" && e.at("name") == "thread_name") tracks[{e.at("pid"), e.at("tid")}].thread = e.at("args").at("name");
        if (ph == "X") tracks[{e.at("pid"), e.at("tid")}].events.push_back(e);
    }
    for (auto& [key, track] : tracks) track.process = processes[key.first];
    return tracks;
}

// Every two events of a track either nest or follow each other: never a partial overlap.
void expectProperlyNested(const Track& track)
{
    std::vector<std::pair<double, double>> spans;
    for (const json& e : track.events) {
        double ts = e.at("ts"), dur = e.at("dur");
        ASSERT_GE(dur, 0.0) << e.dump();
        spans.push_back({ts, ts + dur});
    }
    // Parents before their children: by start, the longer first.
    std::sort(spans.begin(), spans.end(), [](auto a, auto b) { return a.first != b.first ? a.first < b.first : a.second > b.second; });
    std::vector<std::pair<double, double>> open;
    constexpr double kSlack = 0.0015;  // the file's microseconds are rounded to the nanosecond
    for (const auto& span : spans) {
        while (!open.empty() && open.back().second <= span.first + kSlack) open.pop_back();
        if (!open.empty()) {
            ASSERT_LE(span.second, open.back().second + kSlack)
                << track.process << " / " << track.thread << ": [" << span.first << ", " << span.second << "] overlaps ["
                << open.back().first << ", " << open.back().second << "] without nesting in it";
        }
        open.push_back(span);
    }
}

TEST(Trace, TwoByTwoWallTraceIsJsonWithOneTrackPerWorkerAndNestedEvents)
{
    ScopedTempDir out("trace-2x2");
    const fs::path file = out / "trace.json";
    ProcessResult run = runTessera(wallRun("2x2", "96x64", 8, out, {"--trace", file.string(), "--trace-frames", "2-5", "--save-frames", "none"}));
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("wrote the trace to"), std::string::npos) << run.out;
    json trace = readTrace(file);
    ASSERT_TRUE(trace.contains("traceEvents"));

    auto tracks = tracksOf(trace);
    std::map<int, int> frame_loops_per_worker;
    int coordinator_tracks = 0, device_tracks = 0;
    for (const auto& [key, track] : tracks) {
        SCOPED_TRACE(track.process + " / " + track.thread);
        expectProperlyNested(track);
        std::set<int64_t> frames;
        std::map<int64_t, int> frame_events;
        for (const json& e : track.events) {
            const json& args = e.at("args");
            int64_t frame = args.contains("frame") ? int64_t(args.at("frame")) : int64_t(args.at("selects frame")) - 1;
            frames.insert(frame);
            if (e.at("name") == "frame") ++frame_events[frame];
        }
        // Only the frames asked for, every one of them.
        EXPECT_EQ(frames, (std::set<int64_t>{2, 3, 4, 5}));
        if (track.process == "coordinator") {
            ++coordinator_tracks;
            EXPECT_EQ(track.thread, "frame loop");
            for (int64_t f = 2; f <= 5; ++f) EXPECT_EQ(frame_events[f], 1) << "coordinator frame " << f;
            continue;
        }
        ASSERT_EQ(track.process.rfind("worker ", 0), 0u) << track.process;
        EXPECT_NE(track.process.find("("), std::string::npos) << "the device is named: " << track.process;
        const int worker = std::stoi(track.process.substr(7));
        if (track.thread == "frame loop") {
            ++frame_loops_per_worker[worker];
            for (int64_t f = 2; f <= 5; ++f) EXPECT_EQ(frame_events[f], 1) << "frame " << f;
            std::set<std::string> names;
            for (const json& e : track.events) names.insert(e.at("name"));
            for (const char* step : {"camera sync", "LOD selection", "load balancing", "render", "out-of-core streaming",
                                     "render sync", "frame exchange", "display", "display sync"})
                EXPECT_TRUE(names.count(step)) << step;
        } else {
            EXPECT_EQ(track.thread, "device (timestamps)");
            ++device_tracks;
        }
    }
    EXPECT_EQ(coordinator_tracks, 1);
    EXPECT_EQ(device_tracks, 4);
    ASSERT_EQ(frame_loops_per_worker.size(), 4u);
    for (const auto& [worker, count] : frame_loops_per_worker) EXPECT_EQ(count, 1) << "worker " << worker;
}

TEST(Trace, AFaultIsAnInstantEventAndTheRestartedWorkerIsAProcessOfItsOwn)
{
    ScopedTempDir out("trace-fault");
    const fs::path file = out / "trace.json";
    // Worker 1 aborts at the start of frame 3 and comes back; the run is long enough for that.
    TesseraProcess process(wallRun("1x2", "64x48", 90, out, {"--trace", file.string(), "--save-frames", "none", "--hang-timeout", "0.5"}),
                           {"TESSERA_TEST_FAULT=1:3:abort"});
    ProcessResult run = process.wait();
    ASSERT_EQ(run.exit_code, 0) << run.err;
    json trace = readTrace(file);
    int instants = 0;
    for (const json& e : trace.at("traceEvents"))
        if (e.at("ph") == "i") {
            ++instants;
            EXPECT_EQ(e.at("args").at("worker"), 1);
            EXPECT_EQ(e.at("args").at("frame"), 3);
            EXPECT_NE(std::string(e.at("name")).find("worker 1"), std::string::npos) << e.dump();
        }
    EXPECT_EQ(instants, 1);
    std::set<std::string> processes;
    for (const auto& [key, track] : tracksOf(trace)) {
        processes.insert(track.process);
        expectProperlyNested(track);
    }
    bool restarted = false;
    for (const std::string& p : processes) restarted |= p.find("worker 1") == 0 && p.find("incarnation 1") != std::string::npos;
    EXPECT_TRUE(restarted) << "no process for worker 1's second incarnation";
}

// The region of each tile where the two wall images differ, as the rows that differ.
std::pair<uint32_t, uint32_t> differingRows(const ImageRgba8& a, const ImageRgba8& b, uint32_t x0, uint32_t x1)
{
    uint32_t first = UINT32_MAX, last = 0;
    for (uint32_t y = 0; y < a.height; ++y)
        for (uint32_t x = x0; x < x1; ++x)
            if (std::memcmp(a.row(y) + x * 4, b.row(y) + x * 4, 4) != 0) {
                first = std::min(first, y);
                last = std::max(last, y);
            }
    return {first, last};
}

TEST(Overlay, IsDrawnAtTheTopOfEveryTileOnlyWhenAsked)
{
    ScopedTempDir plain("overlay-off"), overlay("overlay-on");
    ProcessResult a = runTessera(wallRun("1x2", "320x240", 3, plain, {}));
    ProcessResult b = runTessera(wallRun("1x2", "320x240", 3, overlay, {"--overlay"}));
    ASSERT_EQ(a.exit_code, 0) << a.err;
    ASSERT_EQ(b.exit_code, 0) << b.err;
    ImageRgba8 without = readPng(plain / "wall-0002.png"), with = readPng(overlay / "wall-0002.png");
    ASSERT_EQ(without.width, 640u);
    for (uint32_t tile = 0; tile < 2; ++tile) {
        auto [first, last] = differingRows(without, with, tile * 320, tile * 320 + 320);
        EXPECT_EQ(first, 0u) << "tile " << tile << ": the overlay starts at the top";
        // Two header lines, a title and eight bars of 11 rows, with margins: 129 rows at scale 1.
        EXPECT_GT(last, 100u) << "tile " << tile;
        EXPECT_LT(last, 140u) << "tile " << tile << ": below the overlay the pixels are the render's";
    }
}

TEST(ProfilingOptions, BadTraceOptionsAreOneLineErrors)
{
    ScopedTempDir out("trace-options");
    auto expectError = [&](const std::vector<std::string>& extra, const std::string& names) {
        ProcessResult run = runTessera(wallRun("1x1", "64x48", 4, out, extra));
        EXPECT_EQ(run.exit_code, 2) << run.err;
        EXPECT_NE(run.err.find(names), std::string::npos) << run.err;
        EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    };
    expectError({"--trace-frames", "1-2"}, "--trace-frames: needs --trace");
    expectError({"--trace", (out / "t.json").string(), "--trace-frames", "2-x"}, "--trace-frames");
    expectError({"--trace", (out / "t.json").string(), "--trace-frames", "9"}, "past the run's last frame");
    expectError({"--trace", "/nonexistent/dir/t.json"}, "--trace");
    expectError({"--trace", out.string()}, "is a directory");
    expectError({"--trace", (out / "t.json").string(), "--loop", "--trace-frames", "last"}, "--trace-frames last");
}

}  // namespace
}  // namespace tessera
