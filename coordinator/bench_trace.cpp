#include "bench_trace.h"

#include <algorithm>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "chrome_trace.h"
#include "lod/lod_selection.h"
#include "util/parse.h"
#include "run_options.h"
#include "run_report.h"
#include "scene/camera_path.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/statistics.h"
#include "util/temp_directory.h"
#include "util/time.h"
#include "wall/trace_segment.h"
#include "wall_run.h"

namespace tessera {

namespace {

struct BenchTraceOptions {
    SceneOptions scene;
    std::string wall = "2x2";
    std::string tile = "480x270";
    std::string budget = "1M";
    uint64_t frames = 120;
    uint32_t repeats = 5;
};

// What recording one event costs a worker: a TraceRecorder on a segment like a run's, timed
// over many events (the buffer wraps around by being emptied, as a slot is prepared).
double nanosecondsPerEvent()
{
    constexpr uint64_t kCapacity = 1 << 16, kEvents = 1 << 22;
    std::vector<std::byte> memory(TraceSegment::bytesFor(1, kCapacity));
    TraceSegment::initialize(memory.data(), memory.size(), 1, kCapacity);
    TraceSegment segment(memory.data(), memory.size(), 1);
    segment.prepareSlot(0, 0);
    TraceRecorder recorder(segment, 0, 0);
    const int64_t start = steadyNs();
    for (uint64_t i = 0; i < kEvents; ++i) {
        if (i % kCapacity == 0) segment.prepareSlot(0, 0);
        const int64_t now = steadyNs();  // as the frame loop reads the clock at every step
        recorder.record(TraceStep::Render, TraceTrack::FrameLoop, i, now, now);
    }
    return double(steadyNs() - start) / double(kEvents);
}

void benchTrace(const BenchTraceOptions& options)
{
    if (options.frames < 2) failInput("--frames: expected at least 2");
    if (options.repeats < 1 || options.repeats > 100) failInput("--repeats: expected 1 to 100");
    TempDirectory out("tessera-bench-trace");
    WallRunOptions plain = headlessRun(wallFromOptions(options.wall, options.tile, 0), options.frames, out.path().string());
    plain.triangle_budget = parseTriangleBudget(options.budget, "--budget");
    validateWallRun(plain);
    WallRunOptions traced = plain;
    traced.trace = true;
    WallRunOptions overlaid = plain;
    overlaid.overlay = true;

    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    CameraPath path = walkthroughPath(view, float(plain.layout.screenWidth()) / float(plain.layout.screenHeight()),
                                      uint32_t(std::min<uint64_t>(options.frames, UINT32_MAX)));
    struct Variant {
        const char* name;
        const WallRunOptions* run;
        std::vector<double> frame_ms;
        uint64_t events = 0;
    };
    Variant variants[] = {{"off", &plain, {}}, {"--trace", &traced, {}}, {"--overlay", &overlaid, {}}};
    for (uint32_t r = 0; r < options.repeats; ++r)
        for (size_t i = 0; i < std::size(variants); ++i) {
            // Forwards, then backwards: a drift of the machine's speed hits every variant alike.
            Variant& v = variants[r % 2 ? std::size(variants) - 1 - i : i];
            WallRunResult result = runWall(*v.run, view, scene.name, path);
            std::vector<double> ms(result.frame_ms.begin() + 1, result.frame_ms.end());  // the first frame compiles shaders
            v.frame_ms.push_back(median(ms));
            for (const TracedProcess& p : result.trace.processes) v.events += p.events.size();
            spdlog::info("bench trace: repeat {} of {}, {}: {:.2f} ms a frame (median)", r + 1, options.repeats, v.name, median(ms));
        }
    const double base = median(variants[0].frame_ms);
    const double event_ns = nanosecondsPerEvent();
    const double events_per_frame = double(variants[1].events) / double(options.repeats) / double(options.frames) /
                                    double(plain.layout.workers());
    fmt::print("{}x{} wall of {}x{} tiles, N = {}, {} frames of the walkthrough a run, {} runs of each, interleaved; "
               "each run's median frame time (the first frame left out), then the median over the runs\n\n",
               plain.layout.rows, plain.layout.columns, plain.layout.tile_width, plain.layout.tile_height, options.budget,
               options.frames, options.repeats);
    fmt::print("| profiling | ms a frame | runs' range | against off | trace events a run |\n|---|---:|---:|---:|---:|\n");
    for (const Variant& v : variants) {
        auto [lo, hi] = std::minmax_element(v.frame_ms.begin(), v.frame_ms.end());
        const double m = median(v.frame_ms);
        fmt::print("| {} | {:.2f} | {:.2f}-{:.2f} | {:+.2f}% | {} |\n", v.name, m, *lo, *hi, base > 0.0 ? 100.0 * (m - base) / base : 0.0,
                   v.events / options.repeats);
    }
    fmt::print("\nrecording an event (reading the clock and storing it in shared memory): {:.1f} ns; a worker records {:.1f} "
               "events a frame (the coordinator's included), {:.2f} us a frame, {:.4f}% of the {:.1f} ms frame\n",
               event_ns, events_per_frame, event_ns * events_per_frame / 1e3, base > 0.0 ? 100.0 * event_ns * events_per_frame / 1e6 / base : 0.0,
               base);
}

}  // namespace

void addBenchTraceCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchTraceOptions>();
    CLI::App* trace = bench.add_subcommand("trace", "What --trace and --overlay cost a frame: runs with and without, interleaved");
    trace->add_option("--scene", options->scene.spec, "Scene spec or file")->capture_default_str();
    addCacheOptions(*trace, options->scene);
    trace->add_option("--wall", options->wall, "RxC")->capture_default_str();
    trace->add_option("--tile", options->tile, "WxH per tile")->capture_default_str();
    trace->add_option("--budget", options->budget, "Triangle budget N")->capture_default_str();
    trace->add_option("--frames", options->frames, "Frames a run")->capture_default_str();
    trace->add_option("--repeats", options->repeats, "Runs of each variant")->capture_default_str();
    trace->callback([options] { benchTrace(*options); });
}

}  // namespace tessera
