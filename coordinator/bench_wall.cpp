#include "bench_wall.h"

#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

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

struct BenchWallOptions {
    SceneOptions scene;
    std::vector<uint32_t> workers{2, 4};
    std::vector<std::string> modes{"even", "bisect", "time", "strips", "lookahead"};
    std::string screen = "960x540";
    uint64_t frames = kWalkthroughFrames;
    uint32_t strips = 2048;
};

void benchWall(const BenchWallOptions& options)
{
    std::vector<BalanceMode> modes;
    for (const std::string& m : options.modes) modes.push_back(parseBalanceMode(m));
    TempDirectory out("tessera-bench-wall");
    // Every run is built and checked before the first starts.
    std::vector<WallRunOptions> runs;
    for (uint32_t k : options.workers) {
        for (BalanceMode mode : modes) {
            WallRunOptions run = headlessRun(wallForScreen(k, options.screen, "--screen"), options.frames, out.path().string());
            run.balance.mode = mode;
            run.balance.strip_count = options.strips;
            validateWallRun(run);
            runs.push_back(run);
        }
    }

    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    const WallLayout& first = runs.front().layout;
    CameraPath path = walkthroughPath(view, float(first.screenWidth()) / float(first.screenHeight()));
    std::vector<std::string> rows;
    for (const WallRunOptions& run : runs) {
        uint32_t k = run.layout.workers();
        BalanceMode mode = run.balance.mode;
        spdlog::info("{} workers ({}x{}), balance {}: {} frames", k, run.layout.rows, run.layout.columns, balanceModeName(mode),
                     run.frames);
        RunSummary s = summarize(runWall(run, view, scene.name, path), run.layout);
        rows.push_back(fmt::format("| {} ({}x{}) | {} | {:.3f} | {:.3f} (frame {}) | {:.2f} | {:.1f}% | {:.2f} | {:.2f} | {:.2f} | {:.2f} |",
                                   k, run.layout.rows, run.layout.columns, balanceModeName(mode), s.balance_mean,
                                   s.balance_worst, s.balance_worst_frame, s.balance_ms, s.balancer_share * 100.0,
                                   s.exchange_bytes_per_frame / 1e6, s.sort_last_bytes_per_frame / 1e6,
                                   s.frames_per_second, s.mean_triangles_per_worker / 1e6));
    }
    fmt::print("{}, {}x{} screen, {} frames of the walkthrough\n\n", scene.name, first.screenWidth(), first.screenHeight(),
               options.frames);
    fmt::print("| workers (wall) | balance | triangles max/mean, mean | worst | balancer ms/frame | share of frame | "
               "exchange MB/frame | sort-last MB/frame | frames/s | M triangles/worker/frame |\n");
    fmt::print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (const std::string& row : rows) fmt::print("{}\n", row);
}

}  // namespace

void addBenchWallCommand(CLI::App& bench)
{
    auto options = std::make_shared<BenchWallOptions>();
    CLI::App* wall = bench.add_subcommand("wall", "Every balance mode at every worker count over the walkthrough, in one table");
    wall->add_option("--scene", options->scene.spec, "Scene spec or file")->capture_default_str();
    addReplicateOption(*wall, options->scene);
    addCacheOptions(*wall, options->scene);
    wall->add_option("--workers", options->workers, "Worker counts")->delimiter(',')->capture_default_str();
    wall->add_option("--balance", options->modes, "Balance modes")->delimiter(',')->capture_default_str();
    wall->add_option("--screen", options->screen, "WxH of the whole wall, shared among the tiles")->capture_default_str();
    wall->add_option("--frames", options->frames, "Frames of the walkthrough per run")->capture_default_str();
    wall->add_option("--strips", options->strips, "Strips per split for the strips and lookahead modes")->capture_default_str();
    wall->callback([options] { benchWall(*options); });
}

}  // namespace tessera
