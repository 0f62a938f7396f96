#include "render_command.h"

#include <cstdlib>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/statvfs.h>

#include "crowd_options.h"
#include "run_options.h"
#include "run_breakdown.h"
#include "run_report.h"
#include "scene_options.h"
#include "util/error.h"
#include "util/parse.h"
#include "util/text.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"
#include "mpi_wall_run.h"
#include "wall_run.h"

namespace tessera {

namespace {

struct RenderOptions {
    SceneOptions scene;
    uint32_t workers = 0;      // 0: from --wall, else 1
    std::string wall;          // RxC or FILE.json
    std::string tile;          // WxH
    std::string devices;       // I,J,...
    uint64_t frames = 1;
    bool loop = false;
    double linger_s = 0.0;
    std::string path = "walkthrough";
    std::string save_path;
    std::string camera;
    std::string balance = "lookahead";
    uint32_t strips = 2048;
    double damping = 0.5;
    uint32_t balance_threads = 0;  // 0: the cores shared among the workers
    std::string budget = std::to_string(kDefaultTriangleBudget);
    double max_error = 0.0;        // pixels; 0: only the budget limits
    std::string device_memory;     // empty: what the device reports
    std::string display = "none";
    std::string out = "tessera-out";
    std::string save_frames = "last";
    bool region_outlines = false;
    bool overlay = false;
    std::string stats;
    std::string trace;
    std::string trace_frames;
    bool validation = false;
    double sync_timeout_s = 120.0;
    double hang_timeout_s = 2.0;
    uint32_t restarts = 3;
    uint32_t crowd = 0;          // instances; 0: no crowd
    std::string characters;      // empty: every built-in character
    uint64_t crowd_seed = 1;
    std::string transport = "shm";
    std::string scene_share = "broadcast";  // MPI runs: broadcast or file
    std::string machine_exchange = "rings";  // MPI runs: rings or mpi
};

CameraPath pathFromOptions(const RenderOptions& options, const SceneView& view, float aspect)
{
    if (!options.camera.empty()) {
        if (options.path != "walkthrough") failInput("--camera and --path exclude each other");
        return CameraPath{{parseCamera(options.camera, view.bounds)}};
    }
    if (options.path == "walkthrough") return walkthroughPath(view, aspect);
    return loadCameraPath(options.path);
}

// Shared memory lives in /dev/shm (tmpfs); running out there mid-run would be a SIGBUS.
void checkSharedMemory(const WallLayout& layout, size_t scene_bytes)
{
    struct statvfs fs {};
    if (statvfs("/dev/shm", &fs) != 0) return;
    double free_bytes = double(fs.f_bavail) * double(fs.f_frsize);
    double k = layout.workers();
    double tile = double(layout.tile_width) * layout.tile_height * 4.0;
    // Two display buffers a tile, rings of at most 8 MiB a sender in each of two slots.
    double need = double(scene_bytes) + 2.0 * k * tile + 2.0 * k * 8.0 * (1 << 20);
    if (need > free_bytes)
        failInput("this run needs about {:.0f} MiB of shared memory and /dev/shm has {:.0f} MiB free", need / (1 << 20),
                  free_bytes / (1 << 20));
}

// Every option, checked before the scene is loaded or any process starts.
WallRunOptions runFromOptions(const RenderOptions& options)
{
    WallRunOptions run;
    run.layout = wallFromOptions(options.wall, options.tile, options.workers);
    run.devices = parseDevices(options.devices, run.layout.workers());
    run.frames = options.frames;
    run.loop = options.loop;
    run.linger_s = options.linger_s;
    run.balance.mode = parseBalanceMode(options.balance);
    run.balance.strip_count = options.strips;
    run.balance.time_damping = options.damping;
    run.balance_threads = options.balance_threads;
    run.triangle_budget = parseTriangleBudget(options.budget, "--budget");
    run.max_error_pixels = options.max_error;
    if (!options.device_memory.empty()) run.device_memory = parseBytes(options.device_memory, "--device-memory");
    if (options.display == "x11") run.display = DisplayMode::X11;
    else if (options.display != "none") failInput("--display: expected x11 or none, got '{}'", options.display);
    run.save_frames = FrameList::parse(options.save_frames);
    run.region_outlines = options.region_outlines;
    run.overlay = options.overlay;
    run.trace = !options.trace.empty();
    if (!options.trace_frames.empty()) {
        if (!run.trace) failInput("--trace-frames: needs --trace FILE.json");
        run.trace_frames = FrameList::parse(options.trace_frames, "--trace-frames");
    }
    run.validation = options.validation;
    run.across_machines = options.transport == "mpi";
    run.machine_rings = options.machine_exchange == "rings";
    if (options.crowd == 0 && !options.characters.empty()) failInput("--characters: needs --crowd COUNT");
    run.timeout = secondsOption(options.sync_timeout_s, "--sync-timeout", 0.01, 86400.0);
    run.hang_timeout = secondsOption(options.hang_timeout_s, "--hang-timeout", 0.1, 86400.0);
    run.restarts = options.restarts;
    const char* spare = std::getenv("TESSERA_TEST_SPARE_HUNG");
    run.spare_hung = spare && std::string(spare) == "1";

    std::error_code ec;
    std::filesystem::create_directories(options.out, ec);
    if (!std::filesystem::is_directory(options.out, ec))
        failInput("--out {}: cannot create the directory{}", options.out, ec ? ": " + ec.message() : "");
    run.out_dir = std::filesystem::absolute(options.out, ec).string();
    for (auto [option, file] : {std::pair{"--stats", &options.stats}, std::pair{"--trace", &options.trace}}) {
        if (file->empty()) continue;
        std::filesystem::path path(*file);
        if (path.has_parent_path() && !std::filesystem::is_directory(path.parent_path(), ec))
            failInput("{} {}: directory {} does not exist", option, *file, path.parent_path().string());
        if (std::filesystem::is_directory(path, ec)) failInput("{} {}: is a directory", option, *file);
    }
    if (run.trace && run.loop && run.trace_frames.includesLast())
        failInput("--trace-frames last: a --loop run's last frame is not known while it runs; name frames or ranges");
    if (run.trace && !run.loop && run.trace_frames.largestNamed() >= run.frames)
        failInput("--trace-frames: frame {} is past the run's last frame {}", run.trace_frames.largestNamed(), run.frames - 1);
    validateWallRun(run);
    return run;
}

void runRender(const RenderOptions& options)
{
    if (options.transport != "shm" && options.transport != "mpi") failInput("--transport {}: shm or mpi", options.transport);
    const bool mpi = options.transport == "mpi";
    if (options.scene_share != "broadcast" && options.scene_share != "file")
        failInput("--scene-share {}: broadcast or file", options.scene_share);
    if (options.scene_share == "file" && !mpi) failInput("--scene-share file: only with --transport mpi (one machine shares its memory)");
    if (options.machine_exchange != "rings" && options.machine_exchange != "mpi")
        failInput("--machine-exchange {}: rings or mpi", options.machine_exchange);
    if (options.machine_exchange != "rings" && !mpi) failInput("--machine-exchange {}: only with --transport mpi", options.machine_exchange);
    if (options.scene_share == "file" && options.scene.no_cache) failInput("--scene-share file: needs the scene's cache file (drop --no-cache)");
    // Under mpirun the workers wait for rank 0 from the start: MPI first, so that bad input
    // below ends the whole job (main ends it with MPI_Abort).
    if (mpi) {
        startMpiJob();
        requireMpiWorkers(wallFromOptions(options.wall, options.tile, options.workers).workers());
    }
    WallRunOptions run = runFromOptions(options);
    const uint32_t workers = run.layout.workers();

    SceneOptions scene_options = options.scene;
    scene_options.map_geometry = true;  // copied into shared memory, and needed here no more
    PreparedScene scene = prepareSceneFromOptions(scene_options);
    SceneView view = scene.view();
    if (options.scene_share == "file") {
        // Every machine reads the same file: the cache named, or the one prepared from the input.
        if (scene.cache.empty()) failInput("--scene-share file: the scene has no cache file ({})", describeOrigin(scene));
        run.scene_file = std::filesystem::absolute(scene.cache).string();
    }
    if (options.crowd > 0) {
        if (!view.hasLod()) failInput("--crowd: the scene has no LOD data (it could not be preprocessed)");
        run.crowd = prepareCrowd(options.characters, !options.scene.no_cache, options.scene.cache_dir);
        run.crowd_spec = crowdOver(view, options.crowd, options.crowd_seed);
    }
    float aspect = float(run.layout.screenWidth()) / float(run.layout.screenHeight());
    CameraPath path = pathFromOptions(options, view, aspect);
    if (!options.save_path.empty()) saveCameraPath(path, options.save_path);
    checkSharedMemory(run.layout, sceneSegmentBytes(view, scene.scene.name, run.crowd ? run.crowd->scene.view() : SceneView{}));

    spdlog::info("{} worker(s): {}x{} wall of {}x{} tiles ({}x{} screen), balance {}, {}", workers, run.layout.rows,
                 run.layout.columns, run.layout.tile_width, run.layout.tile_height, run.layout.screenWidth(),
                 run.layout.screenHeight(), balanceModeName(run.balance.mode),
                 run.loop ? std::string("looping until Ctrl-C") : fmt::format("{} frame(s)", run.frames));
    SceneStats size = computeStats(view);
    const std::string scene_name = scene.scene.name;
    WallRunResult result = mpi ? runMpiWall(run, std::move(scene), path) : runWall(run, std::move(scene), path);
    if (!options.stats.empty()) writeStatsCsv(options.stats, result);
    if (run.trace) writeChromeTrace(options.trace, result.trace, result.faults);

    fmt::print("{}: {} triangles in {} objects\n", scene_name, groupedNumber(size.triangles), groupedNumber(size.objects));
    if (run.crowd) {
        uint64_t crowd_triangles = 0;
        for (uint32_t i = 0; i < run.crowd_spec.count; ++i)
            crowd_triangles += run.crowd->scene.meshes[run.crowd->characters[i % run.crowd->characters.size()].mesh].triangleCount();
        fmt::print("crowd: {} instances of {} character(s), {} triangles at full detail\n", groupedNumber(run.crowd_spec.count),
                   run.crowd->characters.size(), groupedNumber(crowd_triangles));
    }
    fmt::print("{} worker(s) on {}, {}x{} wall of {}x{} tiles, balance {}\n", workers,
               result.device_names.empty() ? "?" : result.device_names[0], run.layout.rows, run.layout.columns,
               run.layout.tile_width, run.layout.tile_height, balanceModeName(run.balance.mode));
    if (result.interrupted) fmt::print("the loop ended on a signal after {} frames\n", result.frames.size());
    const RunSummary summary = summarize(result, run.layout);
    fmt::print("{}", formatSummary(summary));
    fmt::print("{}", formatBreakdown(breakdownByWorker(result), result, summary.frames_per_second, summary.balance_mean));
    fmt::print("{}", formatFaults(result));
    if (!result.written.empty())
        fmt::print("wrote {} wall image(s) and their tiles to {} (last: {})\n", result.written.size(), run.out_dir,
                   std::filesystem::path(result.written.back()).filename().string());
    if (!options.stats.empty())
        fmt::print("wrote {} and {}\n", std::filesystem::absolute(options.stats).string(),
                   std::filesystem::absolute(faultsCsvPath(options.stats)).string());
    if (run.trace)
        fmt::print("wrote the trace to {} (open it in ui.perfetto.dev or chrome://tracing)\n", std::filesystem::absolute(options.trace).string());
}

}  // namespace

void addRenderCommand(CLI::App& app)
{
    auto options = std::make_shared<RenderOptions>();
    CLI::App* command = app.add_subcommand("render", "Render frames on a display wall: one worker process per GPU, balanced regions, frame exchange");
    // An option given twice takes the last value, so that scripts such as launch/demo can be
    // given options that override their own (launch/demo --frames 1200).
    command->option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    command->add_option("--scene", options->scene.spec, "plant, plant:SIZE[:SEED], a .gltf/.glb/.ply file or a .tcache cache (default: plant)");
    addReplicateOption(*command, options->scene);
    addCacheOptions(*command, options->scene);
    command->add_option("--workers", options->workers, "Worker processes, one per GPU and monitor tile (1-64; default: from --wall, else 1)")
        ->check(CLI::Range(1u, kMaxWorkers));
    command->add_option("--wall", options->wall, "RxC (rows x columns of monitor tiles) or a wall file FILE.json (launch/walls/)");
    command->add_option("--tile", options->tile, "WxH: pixels per monitor tile with --wall RxC (default: 1920x1080 shared among the tiles)");
    command->add_option("--device", options->devices, "Vulkan device of each worker: I,J,... or one for all (default: round-robin)");
    command->add_option("--frames", options->frames, "Frames to render; a shorter path loops")->capture_default_str();
    command->add_flag("--loop", options->loop, "Repeat the camera path until Ctrl-C or SIGTERM");
    command->add_option("--linger", options->linger_s, "Seconds to keep the last frame on the displays before the windows close");
    command->add_option("--path", options->path, "Camera path: walkthrough (1,200 frames from the scene's bounds) or a JSON file")
        ->capture_default_str();
    command->add_option("--save-path", options->save_path, "Write the camera path used to this JSON file");
    command->add_option("--camera", options->camera, "EX,EY,EZ,TX,TY,TZ[,FOV]: one fixed camera instead of a path");
    command->add_option("--balance", options->balance, "Screen partitioning: even, bisect, time, strips (S/E) or lookahead (S/E knowing what the levels below draw twice)")->capture_default_str();
    command->add_option("--strips", options->strips, "Strips per split for --balance strips and lookahead")->check(CLI::Range(2u, 1u << 20))
        ->capture_default_str();
    command->add_option("--damping", options->damping, "How far --balance time moves a split toward its target each frame (0-1]")
        ->check(CLI::Range(0.01, 1.0))->capture_default_str();
    command->add_option("--balance-threads", options->balance_threads, "Threads per worker for load balancing (default: cores / workers)")
        ->check(CLI::Range(0u, 256u));
    command->add_option("--budget", options->budget, "Triangle budget N shared among the visible objects by LOD selection, or full")
        ->capture_default_str();
    command->add_option("--max-error", options->max_error,
                        "Stop refining LODs once no projected error exceeds this many pixels, even below the budget (0: off)")
        ->capture_default_str();
    command->add_option("--device-memory", options->device_memory,
                        "Device memory each worker may allocate, e.g. 512M or 2G (default: what the run needs, up to what the device reports)");
    command->add_option("--display", options->display, "x11: every tile in its own window, presented by its worker; none: headless")
        ->capture_default_str();
    command->add_option("--out", options->out, "Directory for wall-FRAME.png and tile-J-FRAME.png")->capture_default_str();
    command->add_option("--save-frames", options->save_frames, "Frames to write: last, all, none or a list like 0,10,20-30")
        ->capture_default_str();
    command->add_flag("--region-outlines", options->region_outlines, "Draw each worker's region borders into the tiles");
    command->add_flag("--overlay", options->overlay, "Draw statistics onto each tile: worker, device, triangles, a bar per step of its last frame");
    command->add_option("--stats", options->stats, "Write every worker's per-frame measurements to this CSV file (faults beside it)");
    command->add_option("--trace", options->trace, "Write a timeline of every process's steps to this Chrome trace file (FILE.json)");
    command->add_option("--trace-frames", options->trace_frames, "Frames --trace records: all (the default), last, none or a list like 0,10,20-30");
    command->add_flag("--validation", options->validation, "Enable the Khronos validation layer in every worker; any message fails the run");
    command->add_option("--sync-timeout", options->sync_timeout_s, "Seconds a worker waits for the coordinator before it gives up")
        ->capture_default_str();
    command->add_option("--hang-timeout", options->hang_timeout_s,
                        "Seconds without a sign of life before a worker is declared hung (at least a few frame times)")
        ->capture_default_str();
    command->add_option("--crowd", options->crowd, "Animated characters walking the scene's ground (0: none)")
        ->check(CLI::Range(0u, kMaxCrowd));
    command->add_option("--characters", options->characters,
                        "The crowd's characters: built-in names (biped, quadruped, spider, winged, serpent) and .gltf/.glb files, comma-separated (default: every built-in one)");
    command->add_option("--crowd-seed", options->crowd_seed, "Seed of the crowd's placement, paths and clips")->capture_default_str();
    command->add_option("--restarts", options->restarts, "Restarts per worker after it fails (0: none)")->capture_default_str();
    command->add_option("--transport", options->transport,
                        "shm: the coordinator forks one worker per tile on this machine; mpi: the workers are MPI ranks, "
                        "on one machine or several (run under mpirun: launch/mpi-wall)")
        ->capture_default_str();
    command->add_option("--machine-exchange", options->machine_exchange,
                        "How an MPI run's workers on one machine exchange pixels: rings (shared memory, the fast path) or mpi "
                        "(MPI messages, as between machines)")
        ->capture_default_str();
    command->add_option("--scene-share", options->scene_share,
                        "How an MPI run's scene reaches the other machines: broadcast from the coordinator, or file: each "
                        "machine reads the scene's cache file (the same path on every machine, e.g. a shared file system)")
        ->capture_default_str();
    command->callback([options] { runRender(*options); });
}

}  // namespace tessera
