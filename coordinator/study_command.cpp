#include "study_command.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "crowd_options.h"
#include "mpi_wall_run.h"
#include "run_report.h"
#include "scene/camera_path.h"
#include "scene_options.h"
#include "study_file.h"
#include "study_results.h"
#include "util/error.h"
#include "util/time.h"
#include "wall_run.h"

namespace tessera {

namespace {

struct StudyOptions {
    std::string file;
    bool quick = false;
    bool list = false;
    std::string out;  // default: study-out/NAME[-quick]
    SceneOptions scene;
    std::string transport = "shm";
};

std::string durationText(double seconds)
{
    const auto s = int64_t(seconds + 0.5);
    return s >= 3600 ? fmt::format("{}h{:02}m", s / 3600, s / 60 % 60) : fmt::format("{}m{:02}s", s / 60, s % 60);
}

// The order the runs go in: repeat by repeat, each repeat through every point, forwards then
// backwards, so that a drift of the machine's speed over the study hits every point alike.
std::vector<std::pair<uint32_t, uint32_t>> interleavedOrder(size_t points, uint32_t repeats)
{
    std::vector<std::pair<uint32_t, uint32_t>> order;
    for (uint32_t r = 0; r < repeats; ++r)
        for (size_t i = 0; i < points; ++i) order.push_back({uint32_t(r % 2 ? points - 1 - i : i), r});
    return order;
}

// The workers' raster threads: lavapipe reads LP_NUM_THREADS when a worker opens its device.
void pinRasterThreads(int32_t threads)
{
    if (threads >= 0) setenv("LP_NUM_THREADS", std::to_string(threads).c_str(), 1);
}

void runStudy(const StudyOptions& options)
{
    if (options.transport != "shm" && options.transport != "mpi") failInput("--transport {}: shm or mpi", options.transport);
    const bool mpi = options.transport == "mpi" && !options.list;
    if (mpi) startMpiJob();  // under mpirun: first, so that bad input below ends the job
    StudySpec spec = loadStudyFile(options.file, options.quick);
    if (options.list) {
        // What the study would run, checked as a run checks it, and nothing run.
        std::vector<StudyPoint> points = expandStudy(spec, std::filesystem::temp_directory_path().string());
        fmt::print("study {}{}: scene {}, {} frames a run, {} point(s) x {} repeat(s) = {} runs\n", spec.name, options.quick ? " (quick)" : "",
                   spec.scene, spec.frames, points.size(), spec.repeats, points.size() * spec.repeats);
        for (const StudyPoint& p : points)
            fmt::print("  point {}: {} worker(s), wall {}, screen {}, N {}, {} strips, balance {}, LOD {}, device memory {}{}\n", p.index,
                       p.workers, p.wall, p.screen, p.budget, p.strips, p.balance, p.lod ? "on" : "off",
                       p.device_memory.empty() ? "the device's" : p.device_memory,
                       p.crowd > 0 ? fmt::format(", crowd {}", p.crowd) : std::string());
        return;
    }
    const std::filesystem::path dir = options.out.empty() ? std::filesystem::path("study-out") / (spec.name + (options.quick ? "-quick" : ""))
                                                          : std::filesystem::path(options.out);
    std::error_code ec;
    std::filesystem::create_directories(dir / "runs", ec);
    if (!std::filesystem::is_directory(dir / "runs", ec)) failInput("--out {}: cannot create the directory", dir.string());
    const std::string scratch = std::filesystem::absolute(dir / "runs").string();
    std::vector<StudyPoint> points = expandStudy(spec, scratch);
    if (mpi) {
        uint32_t most = 1;
        for (const StudyPoint& p : points) most = std::max(most, p.run.layout.workers());
        requireMpiWorkers(most, true);
    }
    StudyRunLog log(dir, spec, points);
    {
        std::ofstream copy(dir / "study.json");
        copy << fmt::format("{{\"name\":\"{}\",\"quick\":{},\"frames\":{},\"repeats\":{},\"plot\":{}}}\n", spec.name,
                            options.quick ? "true" : "false", spec.frames, spec.repeats, spec.plot_json);
    }

    const auto order = interleavedOrder(points.size(), spec.repeats);
    size_t remaining = 0;
    for (const auto& [p, r] : order) remaining += log.done(p, r) ? 0 : 1;
    spdlog::info("study {}: {} point(s) x {} repeat(s), {} frames a run; {} run(s) to go{}", spec.name, points.size(), spec.repeats,
                 spec.frames, remaining, remaining < order.size() ? fmt::format(" ({} done before)", order.size() - remaining) : "");

    if (remaining > 0) {
        SceneOptions scene_options = options.scene;
        scene_options.spec = spec.scene;
        PreparedScene scene = prepareSceneFromOptions(scene_options);
        const SceneView view = scene.view();
        std::shared_ptr<const CrowdAssets> crowd;
        for (const StudyPoint& point : points)
            if (point.crowd > 0 && !crowd) crowd = prepareCrowd(spec.characters, !options.scene.no_cache, options.scene.cache_dir);
        std::map<std::string, CameraPath> paths;  // by screen: the walkthrough depends on its aspect
        pinRasterThreads(spec.raster_threads);
        const auto study_start = SteadyClock::now();
        size_t finished = 0;
        std::string device;
        for (const auto& [p, r] : order) {
            if (log.done(p, r)) continue;
            StudyPoint& point = points[p];
            const float aspect = float(point.run.layout.screenWidth()) / float(point.run.layout.screenHeight());
            if (!paths.count(point.screen))
                paths.emplace(point.screen, !spec.camera.empty()        ? CameraPath{{parseCamera(spec.camera, view.bounds)}}
                                            : spec.path == "walkthrough" ? walkthroughPath(view, aspect, uint32_t(std::min<uint64_t>(spec.frames, UINT32_MAX)))
                                                                         : loadCameraPath(spec.path));
            if (point.crowd > 0) {
                point.run.crowd = crowd;
                point.run.crowd_spec = crowdOver(view, point.crowd, 1);
            }
            StudyRun run;
            run.point = p;
            run.repeat = r;
            const auto start = SteadyClock::now();
            // A run's own log is its frame progress; warnings and errors stay.
            point.run.quiet_start = true;
            try {
                // Over MPI a point's failure ends its wall alone, and the study goes on.
                WallRunResult result = mpi ? runMpiWall(point.run, view, scene.scene.name, paths.at(point.screen), true)
                                           : runWall(point.run, view, scene.scene.name, paths.at(point.screen));
                run.status = "ok";
                run.metrics = studyMetrics(result, point.run.layout, spec.skip_frames);
                if (!result.device_names.empty()) device = result.device_names[0];
                writeStatsCsv(dir / "runs" / fmt::format("p{:03}-r{}.csv", p, r), result);
            } catch (const Interrupted&) {
                throw;
            } catch (const std::exception& e) {
                // A point the machine cannot run (its device memory cannot hold the frame, say)
                // is a result too: the dissertation's tables show it as "—".
                run.status = fmt::format("failed: {}", e.what());
                spdlog::warn("study {}: point {} (repeat {}) failed: {}", spec.name, p, r, e.what());
            }
            run.seconds = secondsSince(start);
            log.append(point, run);
            ++finished;
            const double per_run = secondsSince(study_start) / double(finished);
            spdlog::info("study {}: {}/{} runs; point {} ({} workers, {} {}, N {}, {} strips{}{}) repeat {}: {}; about {} left", spec.name,
                         order.size() - remaining + finished, order.size(), p, point.workers, point.wall, point.screen, point.budget,
                         point.strips, point.balancing ? ", " + point.balance : ", no balancing", point.device_memory.empty() ? "" : ", memory " + point.device_memory,
                         r, run.status == "ok" ? fmt::format("{:.2f} frames/s", run.metrics[0]) : run.status,
                         durationText(per_run * double(remaining - finished)));
        }
        if (!device.empty()) {
            std::ofstream(dir / "device.txt") << device << "\n";
        }
    }
    std::string tables = writeStudyResults(dir, spec, points, log.runs());
    fmt::print("{}\n", tables);
    fmt::print("wrote {}, {} and {}\n", std::filesystem::absolute(dir / "runs.csv").string(),
               std::filesystem::absolute(dir / "results.csv").string(), std::filesystem::absolute(dir / "tables.md").string());
}

}  // namespace

void addStudyCommand(CLI::App& app)
{
    auto options = std::make_shared<StudyOptions>();
    CLI::App* command = app.add_subcommand("study", "Run a declarative scaling study: a grid of wall runs, repeated and interleaved, "
                                                    "resumable; medians and spreads to CSV (launch/studies/)");
    command->add_option("file", options->file, "The study, FILE.json")->required();
    command->add_flag("--quick", options->quick, "Run the study's quick version (its \"quick\" changes)");
    command->add_flag("--list", options->list, "Check the study and list its points without running them");
    command->add_option("--out", options->out, "Directory for runs.csv, results.csv and tables.md (default: study-out/NAME)");
    addCacheOptions(*command, options->scene);
    command->add_option("--transport", options->transport,
                        "shm: each run forks its workers; mpi: the workers are MPI ranks, each run on the first K "
                        "(under mpirun -np 1 tessera study ... : -np K tessera-worker --mpi)")
        ->capture_default_str();
    command->callback([options] { runStudy(*options); });
}

}  // namespace tessera
