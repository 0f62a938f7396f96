#include "bench_command.h"

#include "bench_simplify.h"
#include "bench_exchange.h"
#include "bench_lod.h"
#include "bench_quality.h"
#include "bench_scale.h"
#include "bench_trace.h"
#include "bench_wall.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "source/cached_scene.h"
#include "source/scene_source.h"
#include "render_worker.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/statistics.h"
#include "util/time.h"

namespace tessera {

namespace {

struct BenchOptions {
    SceneOptions scene;
    uint32_t width = 1920;
    uint32_t height = 1080;
    uint32_t frames = 5;
    std::string file;
    bool prep = false;
};

// Has a worker render the same full frame `frames` times after one warm-up frame (shader
// compilation and first-touch page faults land in the first frame on lavapipe).
void benchRaster(const BenchOptions& options)
{
    Scene scene = loadSceneFromOptions(options.scene);
    SceneView view = scene.view();
    Camera camera = defaultCamera(view.bounds, float(options.width) / float(options.height));
    RenderWorker worker(view, scene.name, {options.width, options.height});
    uint64_t triangles = worker.render(camera, options.width, options.height).triangles_drawn;
    std::vector<double> gpu_ms, frame_ms;
    for (uint32_t f = 0; f < options.frames; ++f) {
        RenderedFrame frame = worker.render(camera, options.width, options.height);
        gpu_ms.push_back(frame.gpu_ms);
        frame_ms.push_back(frame.frame_ms);
        spdlog::info("frame {}/{}: {:.1f} ms", f + 1, options.frames, frame_ms.back());
    }
    const char* threads = std::getenv("LP_NUM_THREADS");
    double gpu = median(gpu_ms);
    fmt::print("raster scene={} triangles={} resolution={}x{} lp_num_threads={} frames={} median_gpu_ms={:.1f} "
               "min_gpu_ms={:.1f} median_frame_ms={:.1f} mtriangles_per_s={:.2f}\n",
               scene.name, triangles, options.width, options.height, threads ? threads : "unset", options.frames, gpu,
               *std::min_element(gpu_ms.begin(), gpu_ms.end()), median(frame_ms), double(triangles) / (gpu * 1e3));
}

void benchLoad(const BenchOptions& options)
{
    const SceneSpec spec = parseSceneSpec(options.file);
    uint64_t bytes = 0;  // a plant or a ground is generated, not read
    if (spec.isFile()) {
        std::error_code ec;
        bytes = std::filesystem::file_size(options.file, ec);
        if (ec) failInput("{}: cannot read ({})", options.file, ec.message());
    }
    std::vector<double> seconds;
    uint64_t triangles = 0;
    for (uint32_t f = 0; f < options.frames; ++f) {
        auto start = SteadyClock::now();
        Scene scene = loadScene(spec);
        if (options.prep) preprocessScene(scene, 0);
        seconds.push_back(secondsSince(start));
        triangles = computeStats(scene.view()).triangles;
        spdlog::info("load {}/{}: {:.2f} s", f + 1, options.frames, seconds.back());
    }
    double s = median(seconds);
    fmt::print("load file={} prep={} bytes={} triangles={} runs={} median_s={:.3f} mib_per_s={:.1f} mtriangles_per_s={:.2f}\n",
               options.file, options.prep ? "lod" : "none", bytes, triangles, options.frames, s, double(bytes) / double(1 << 20) / s,
               double(triangles) / s * 1e-6);
}

}  // namespace

void addBenchCommand(CLI::App& app)
{
    auto options = std::make_shared<BenchOptions>();
    CLI::App* bench = app.add_subcommand("bench", "Measure rendering, loading, wall balancing and LOD simplification");
    bench->require_subcommand(1);

    CLI::App* raster = bench->add_subcommand("raster", "Full-frame rendering throughput of one scene");
    raster->add_option("--scene", options->scene.spec, "Scene spec or file")->capture_default_str();
    addReplicateOption(*raster, options->scene);
    addCacheOptions(*raster, options->scene);
    raster->add_option("--width", options->width)->check(CLI::Range(1u, 32768u))->capture_default_str();
    raster->add_option("--height", options->height)->check(CLI::Range(1u, 32768u))->capture_default_str();
    raster->add_option("--frames", options->frames, "Frames measured after one warm-up frame")
        ->check(CLI::Range(1u, 100000u))->capture_default_str();
    raster->callback([options] { benchRaster(*options); });

    CLI::App* load = bench->add_subcommand("load", "Loading speed of a scene file, cache or plant (no cache involved)");
    load->add_option("file", options->file, "A .gltf, .glb, .ply or .tcache file, or a plant spec")->required();
    load->add_flag("--prep", options->prep, "Also preprocess (LOD) what was loaded, as render does without a cache");
    load->add_option("--runs", options->frames, "Loads measured")->check(CLI::Range(1u, 1000u))->capture_default_str();
    load->callback([options] { benchLoad(*options); });

    addBenchWallCommand(*bench);
    addBenchSimplifyCommand(*bench);
    addBenchLodCommand(*bench);
    addBenchQualityCommand(*bench);
    addBenchScaleCommand(*bench);
    addBenchTraceCommand(*bench);
    addBenchExchangeCommand(*bench);
}

}  // namespace tessera
