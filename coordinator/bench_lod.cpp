#include "bench_lod.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "lod/lod_selection.h"
#include "render_worker.h"
#include "run_options.h"
#include "run_report.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/parse.h"
#include "util/temp_directory.h"
#include "wall/run_control.h"
#include "wall_run.h"

namespace tessera {

namespace {

struct BenchLodOptions {
    SceneOptions scene;
    std::vector<std::string> budgets{"250K", "500K", "1M", "2M", "4M"};
    uint32_t workers = 4;
    std::string screen = "960x540";
    uint64_t frames = 120;          // of the walkthrough, evenly spaced
    uint32_t quality_frames = 6;    // of those, for PSNR
    std::string device_memory;      // per worker; empty: what the device reports
    bool compare = false;
    uint64_t compare_frames = 24;
};

struct QualityRow {
    double mean_psnr = 0.0, worst_psnr = std::numeric_limits<double>::infinity();
};

std::vector<QualityRow> measureQuality(const SceneView& view, const std::string& scene_name, const CameraPath& path, uint32_t w, uint32_t h,
                                       const std::vector<uint64_t>& budgets, uint32_t frames)
{
    RenderWorker worker(view, scene_name, {w, h});
    ThreadPool pool(std::max(1u, std::thread::hardware_concurrency()));
    std::vector<QualityRow> rows(budgets.size());
    LodSelection lod;
    for (uint32_t q = 0; q < frames; ++q) {
        const Camera& camera = path.at(uint64_t(q) * path.frames.size() / frames);
        selectLod(view, camera, w, h, kFullDetail, pool, lod);
        spdlog::info("quality frame {}/{}: full detail, {:.1f} M triangles", q + 1, frames, double(lod.selected_triangles) / 1e6);
        ImageRgba8 reference = worker.render(camera, w, h, &lod).image;
        for (size_t b = 0; b < budgets.size(); ++b) {
            selectLod(view, camera, w, h, budgets[b], pool, lod);
            double p = psnr(worker.render(camera, w, h, &lod).image, reference);
            double capped = std::min(p, 99.0);  // identical images: report 99 dB, not infinity
            rows[b].mean_psnr += capped / frames;
            rows[b].worst_psnr = std::min(rows[b].worst_psnr, capped);
        }
    }
    return rows;
}

// The comparison runs hold full detail too, so they take what the device reports.
WallRunOptions wallRun(const BenchLodOptions& options, uint64_t frames, const std::string& out, bool memory_budget = true)
{
    WallRunOptions run = headlessRun(wallForScreen(options.workers, options.screen, "--screen"), frames, out);
    if (memory_budget && !options.device_memory.empty()) run.device_memory = parseBytes(options.device_memory, "--device-memory");
    return run;
}

std::string budgetName(uint64_t budget) { return budget == kFullDetail ? "full" : fmt::format("{:.2f}M", double(budget) / 1e6); }

void benchLod(const BenchLodOptions& options)
{
    std::vector<uint64_t> budgets;
    for (const std::string& b : options.budgets) budgets.push_back(parseTriangleBudget(b, "--budgets"));
    TempDirectory out("tessera-bench-lod");
    // Every run is built and checked before the scene is loaded.
    std::vector<WallRunOptions> runs;
    for (uint64_t budget : budgets) {
        runs.push_back(wallRun(options, options.frames, out.path().string()));
        runs.back().triangle_budget = budget;
        validateWallRun(runs.back());
    }
    struct Variant {
        const char* name;
        uint64_t budget;
        BalanceMode mode;
    };
    const Variant variants[] = {{"LOD and balancing", kDefaultTriangleBudget, BalanceSettings{}.mode},
                                {"LOD only (even split)", kDefaultTriangleBudget, BalanceMode::Even},
                                {"balancing only (full detail)", kFullDetail, BalanceSettings{}.mode}};
    std::vector<WallRunOptions> compare_runs;
    for (const Variant& v : variants) {
        if (!options.compare) break;
        compare_runs.push_back(wallRun(options, options.compare_frames, out.path().string(), false));
        compare_runs.back().triangle_budget = v.budget;
        compare_runs.back().balance.mode = v.mode;
        validateWallRun(compare_runs.back());
    }
    const uint32_t w = runs.front().layout.screenWidth(), h = runs.front().layout.screenHeight();

    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    if (!view.hasLod()) failInput("bench lod: {} has no LOD data (use a cache, or let the scene be prepared)", scene.name);
    float aspect = float(w) / float(h);
    CameraPath path = sampledWalkthrough(view, aspect, options.frames);

    std::vector<std::string> rows;
    for (const WallRunOptions& run : runs) {
        spdlog::info("N = {}: {} workers, {} frames", budgetName(run.triangle_budget), options.workers, run.frames);
        RunSummary s = summarize(runWall(run, view, scene.name, path), run.layout);
        rows.push_back(fmt::format("| {} | {:.2f} | {:.2f} | {:.1f} | {:.2f} | {:.2f} | {:.3f} | {:.1f} | {:.1f} | {} |",
                                   budgetName(run.triangle_budget), s.selected_triangles / 1e6, s.frames_per_second, s.coordinator_lod_ms,
                                   s.uploaded_bytes / 1e6, s.selection_bytes / 1e6, s.coherence_ratio,
                                   s.resident_bytes_max / double(1 << 20), s.device_bytes_max / double(1 << 20),
                                   s.degraded_frames));
    }
    std::vector<QualityRow> quality = measureQuality(view, scene.name, path, w, h, budgets, options.quality_frames);

    std::vector<std::string> compare_rows;
    if (options.compare) {
        CameraPath short_path = sampledWalkthrough(view, aspect, options.compare_frames);
        for (size_t i = 0; i < compare_runs.size(); ++i) {
            const WallRunOptions& run = compare_runs[i];
            spdlog::info("{}: {} workers, {} frames", variants[i].name, options.workers, run.frames);
            RunSummary s = summarize(runWall(run, view, scene.name, short_path), run.layout);
            compare_rows.push_back(fmt::format("| {} | {} | {} | {:.3f} | {:.1f} | {:.3f} | {:.2f} |", variants[i].name,
                                               budgetName(run.triangle_budget), balanceModeName(run.balance.mode),
                                               s.frames_per_second, s.mean_frame_ms, s.balance_mean,
                                               s.mean_triangles_per_worker / 1e6));
        }
    }

    fmt::print("{}, {} workers, {}x{} screen, {} frames evenly spaced along the walkthrough; PSNR over {} of them\n\n",
               scene.name, options.workers, w, h, path.frames.size(), options.quality_frames);
    fmt::print("| N | M triangles selected | frames/s | LOD ms | uploaded MB/frame | re-upload MB/frame | coherence ratio | "
               "resident MiB (max) | device MiB (max) | degraded frames | PSNR dB mean | PSNR dB worst |\n");
    fmt::print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (size_t b = 0; b < rows.size(); ++b)
        fmt::print("{} {:.2f} | {:.2f} |\n", rows[b], quality[b].mean_psnr, quality[b].worst_psnr);
    if (!compare_rows.empty()) {
        fmt::print("\n{} frames evenly spaced along the walkthrough\n\n", options.compare_frames);
        fmt::print("| variant | N | balance | frames/s | ms/frame | triangles max/mean | M triangles/worker/frame |\n");
        fmt::print("|---|---|---|---:|---:|---:|---:|\n");
        for (const std::string& row : compare_rows) fmt::print("{}\n", row);
    }
}

}  // namespace

void addBenchLodCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchLodOptions>();
    CLI::App* lod = bench.add_subcommand("lod", "Frames/s, streaming and PSNR against the triangle budget N; LOD against balancing");
    lod->add_option("--scene", options->scene.spec, "Scene spec, file or cache")->capture_default_str();
    addReplicateOption(*lod, options->scene);
    lod->add_option("--budgets", options->budgets, "Triangle budgets N")->delimiter(',')->capture_default_str();
    lod->add_option("--workers", options->workers, "Workers")->capture_default_str();
    lod->add_option("--screen", options->screen, "WxH of the whole wall, shared among the tiles")->capture_default_str();
    lod->add_option("--frames", options->frames, "Frames per run, evenly spaced along the walkthrough")->capture_default_str();
    lod->add_option("--quality-frames", options->quality_frames, "Frames compared with full detail for PSNR")
        ->check(CLI::Range(1u, 1000u))->capture_default_str();
    lod->add_option("--device-memory", options->device_memory, "Device memory per worker (default: what the run needs, up to what the device reports)");
    lod->add_flag("--compare", options->compare, "Also run LOD and balancing, LOD only and balancing only");
    lod->add_option("--compare-frames", options->compare_frames, "Frames of each comparison run")->capture_default_str();
    lod->callback([options] { benchLod(*options); });
}

}  // namespace tessera
