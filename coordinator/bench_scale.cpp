#include "bench_scale.h"

#include <filesystem>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "lod/lod_selection.h"
#include "source/scene_source.h"
#include "run_options.h"
#include "run_report.h"
#include "scene/camera_path.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/parse.h"
#include "util/temp_directory.h"
#include "util/thread_pool.h"
#include "util/time.h"
#include "wall/run_control.h"
#include "wall_run.h"

namespace tessera {

namespace {

struct BenchScaleOptions {
    // SCENE@RxC: a scene and how it is replicated.
    std::vector<std::string> runs{"plant@1x1", "plant@2x2", "plant@5x5"};
    std::string wall = "2x2";
    std::string tile = "960x540";
    std::string budget = "2M";
    uint64_t frames = 24;  // evenly spaced along the walkthrough
    std::string cache_dir;
};

struct ScaleRun {
    SceneOptions scene;
    std::string label;
};

ScaleRun parseRun(const std::string& text, const BenchScaleOptions& options)
{
    size_t at = text.rfind('@');
    ScaleRun run;
    run.scene.spec = at == std::string::npos ? text : text.substr(0, at);
    run.scene.replicate = at == std::string::npos ? "1x1" : text.substr(at + 1);
    run.scene.cache_dir = options.cache_dir;
    if (run.scene.spec.empty()) failInput("--runs: '{}' names no scene", text);
    parseSceneSpec(run.scene.spec);  // a missing file or a malformed spec fails here, before any run
    parseExtent(run.scene.replicate, "--runs");
    std::filesystem::path file(run.scene.spec);
    run.label = fmt::format("{} {}", file.has_parent_path() ? file.filename().string() : run.scene.spec, run.scene.replicate);
    return run;
}

// The selection's own cost: the same frames selected in this process with every core and
// nothing else running (in the wall the coordinator selects while the workers draw, on the
// same cores). The first frame, which touches the per-object arrays for the first time, is
// not counted.
double selectionAlone(const SceneView& view, const CameraPath& path, const WallRunOptions& wall)
{
    ThreadPool pool(std::max(1u, std::thread::hardware_concurrency()));
    LodSelection lod;
    double total_ms = 0.0;
    for (size_t f = 0; f < path.frames.size(); ++f) {
        auto start = SteadyClock::now();
        selectLod(view, path.frames[f], wall.layout.screenWidth(), wall.layout.screenHeight(), wall.triangle_budget, pool, lod);
        if (f > 0) total_ms += msSince(start);
    }
    return path.frames.size() > 1 ? total_ms / double(path.frames.size() - 1) : 0.0;
}

void benchScale(const BenchScaleOptions& options)
{
    if (options.frames == 0) failInput("--frames: expected at least 1");
    std::vector<ScaleRun> runs;
    for (const std::string& text : options.runs) runs.push_back(parseRun(text, options));
    TempDirectory out("tessera-bench-scale");
    WallRunOptions wall = headlessRun(wallFromOptions(options.wall, options.tile, 0), options.frames, out.path().string());
    wall.triangle_budget = parseTriangleBudget(options.budget, "--budget");
    validateWallRun(wall);
    const float aspect = float(wall.layout.screenWidth()) / float(wall.layout.screenHeight());

    std::vector<std::string> rows;
    for (const ScaleRun& run : runs) {
        Scene scene = loadSceneFromOptions(run.scene);
        SceneView view = scene.view();
        SceneStats stats = computeStats(view);
        CameraPath path = sampledWalkthrough(view, aspect, options.frames);
        spdlog::info("{}: {} objects, {} frames on the {}x{} wall", run.label, stats.objects, options.frames, wall.layout.rows,
                     wall.layout.columns);
        RunSummary s = summarize(runWall(wall, view, scene.name, path), wall.layout);
        double alone_ms = selectionAlone(view, path, wall);
        rows.push_back(fmt::format("| {} | {} | {:.1f} | {:.1f} | {:.1f} | {:.2f} | {:.2f} | {:.2f} | {:.1f} | {:.2f} | {:.3f} | {} |",
                                   run.label, stats.objects, double(stats.triangles) / 1e6, s.coordinator_lod_ms, alone_ms, s.lod_ms,
                                   s.balance_ms, s.lod_ms + s.balance_ms, s.render_ms, s.frames_per_second, s.balance_mean,
                                   s.degraded_frames));
    }
    fmt::print("{}x{} wall of {}x{} tiles, N = {}, {} frames evenly spaced along the walkthrough; mean over the frames. "
               "'selection': the coordinator's, once a frame for the wall, during the workers' previous frame; 'alone': the "
               "same in one process with every core and nothing else running, the first frame left out; the worker's "
               "columns are the slowest worker's: reading the selection, balancing, both, drawing\n\n",
               wall.layout.rows, wall.layout.columns, wall.layout.tile_width, wall.layout.tile_height, options.budget,
               options.frames);
    fmt::print("| scene | objects | M triangles | selection ms | selection ms, alone | worker: read ms | balance ms | "
               "read + balance ms | draw ms | frames/s | triangles max/mean | degraded frames |\n");
    fmt::print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (const std::string& row : rows) fmt::print("{}\n", row);
}

}  // namespace

void addBenchScaleCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchScaleOptions>();
    CLI::App* scale = bench.add_subcommand("scale", "One wall and budget over growing object counts, in one table");
    scale->add_option("--runs", options->runs, "SCENE@RxC: a scene (spec, file or cache) and its replication")
        ->delimiter(',')
        ->capture_default_str();
    scale->add_option("--wall", options->wall, "RxC or a wall file")->capture_default_str();
    scale->add_option("--tile", options->tile, "WxH per tile with --wall RxC")->capture_default_str();
    scale->add_option("--budget", options->budget, "Triangle budget N")->capture_default_str();
    scale->add_option("--frames", options->frames, "Frames per run, evenly spaced along the walkthrough")->capture_default_str();
    scale->add_option("--cache", options->cache_dir, "Directory of preprocessed-scene caches");
    scale->callback([options] { benchScale(*options); });
}

}  // namespace tessera
