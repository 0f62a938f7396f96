#pragma once
// A wall run: the coordinator's side of `tessera render`. It places the scene and the run's
// control block in shared memory, starts one worker per GPU, drives the frames (camera,
// then display synchronisation), watches the workers and survives their failures, and
// collects every worker's per-frame measurements.
//
// Faults: a worker that exits or is killed is noticed at once (SIGCHLD, waitpid); one whose
// heartbeat stops for the hang limit is declared hung and killed. Either way it is declared
// dead: a new epoch starts in which the survivors share the screen and a survivor shows its
// tile, the frame in flight is rendered again, and the worker is restarted (--restarts, with
// back-off) and takes its tile back at a frame boundary once it is ready.

#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "balance/balancer.h"
#include "source/cached_scene.h"
#include "chrome_trace.h"
#include "crowd/crowd_assets.h"
#include "crowd/crowd_placement.h"
#include "lod/lod_selection.h"
#include "scene/camera_path.h"
#include "scene/scene.h"
#include "util/frame_list.h"
#include "wall/frame_stats.h"
#include "interrupt_signals.h"
#include "wall/run_control.h"
#include "wall/wall_layout.h"

namespace tessera {

inline constexpr uint32_t kAutoDevice = UINT32_MAX;

struct WallRunOptions {
    WallLayout layout;
    std::vector<uint32_t> devices;  // one per worker; kAutoDevice: round-robin over what exists
    uint64_t frames = 1;
    bool loop = false;              // repeat the path until Ctrl-C or SIGTERM (frames is then ignored)
    double linger_s = 0.0;          // keep the last frame on the displays this long before stopping
    BalanceSettings balance;
    uint32_t balance_threads = 0;   // per worker; 0: the machine's cores shared among the workers
    uint64_t triangle_budget = kDefaultTriangleBudget;  // N of LOD selection; kFullDetail: everything
    double max_error_pixels = 0.0;  // LOD selection stops refining below this projected error; 0: none
    uint64_t device_memory = 0;     // per worker, bytes; 0: what the device reports
    DisplayMode display = DisplayMode::Headless;
    std::string out_dir;
    FrameList save_frames;
    bool region_outlines = false;
    bool overlay = false;           // statistics drawn onto each tile (wall/stats_overlay.h)
    bool trace = false;             // record a timeline of trace_frames (WallRunResult::trace)
    FrameList trace_frames = FrameList::parse("all");
    bool validation = false;
    bool quiet_start = false;       // the start-up's log lines at debug, the workers' below warnings off (a study's runs)
    // A crowd over the scene (crowd/crowd_assets.h, crowd/crowd_placement.h): its characters'
    // meshes go into the scene segment after the scene's, the rest into a crowd segment.
    std::shared_ptr<const CrowdAssets> crowd;
    CrowdSpec crowd_spec;
    bool across_machines = false;   // the workers are MPI ranks (runMpiWall), on the wall file's hosts
    bool machine_rings = true;      // MPI runs: workers of one machine exchange through shared-memory rings, not MPI
    // MPI runs: the cache file every machine reads the scene from (--scene-share file); empty:
    // the scene is broadcast from the coordinator.
    std::string scene_file;
    std::chrono::milliseconds timeout{120'000};     // any wait on another process
    std::chrono::milliseconds hang_timeout{2'000};  // no heartbeat this long: hung
    uint32_t restarts = 3;          // per worker
    // Tests only (TESSERA_TEST_SPARE_HUNG=1): a hung worker is declared dead and fenced off
    // but not killed, so that the fence alone is what keeps it out.
    bool spare_hung = false;
};

// One worker that died, and what it took to carry on without it and to get it back.
struct FaultRecord {
    uint32_t worker = 0;
    uint32_t incarnation = 0;
    int pid = 0;
    uint64_t frame = 0;              // the frame in flight when it was noticed
    std::string what;                // "was killed by signal 9 (Killed)", "hung: ...", "failed: ..."
    int64_t last_sign_ms = 0;        // Unix ms: its heartbeat last seen to move
    int64_t detected_ms = 0;         // Unix ms: declared dead
    int64_t detected_ns = 0;         // the same on the steady clock, for the trace
    int64_t recovered_ms = 0;        // the first frame completed without it (0: none)
    uint64_t recovered_frame = 0;
    int64_t restarted_ms = 0;        // its replacement's process started (0: no restart)
    int64_t rejoined_ms = 0;         // its replacement completed a frame in its place (0: never)
    uint64_t rejoined_frame = 0;
};

struct WallRunResult {
    std::vector<std::vector<WorkerFrameStats>> frames;  // [frame][the workers that completed it]
    std::vector<double> frame_ms;                       // coordinator's wall time per frame
    std::vector<double> selection_ms;                   // coordinator's LOD selection per frame
    double total_ms = 0.0;
    std::vector<std::string> device_names;              // per worker
    std::vector<std::string> written;                   // wall image files, in order
    std::vector<FaultRecord> faults;
    RunTrace trace;                                     // with options.trace: every process's steps
    bool interrupted = false;                           // a --loop run ended by Ctrl-C or SIGTERM
};

// The run's description for its workers (wall/run_control.h), its segment names empty. The
// balance threads, unless given, are this machine's cores shared among the workers.
RunDescription describeRun(const WallRunOptions& options);
// Whether a run with `options` traces frame f (--trace, --trace-frames).
bool tracedFrame(const WallRunOptions& options, uint64_t frame);
// The events a worker's trace buffer holds: room for every traced frame, within limits.
uint64_t traceCapacityFor(const WallRunOptions& options);

// The progress line of a wall's frame loop: every two seconds and after the last frame.
class FrameProgress {
public:
    explicit FrameProgress(const WallRunOptions& options) : options_(options) {}
    // Frame f is done; `who` says who drew it ("4 of 4 workers live").
    void frameDone(uint64_t frame, const std::string& who);

private:
    const WallRunOptions& options_;
    std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now(), last_ = start_;
};

// Runs the wall; throws InputError for bad input found by a worker (e.g. a device index),
// std::runtime_error when the run cannot go on (every worker gone and no restart left, or a
// fatal worker error such as validation messages).
WallRunResult runWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name,
                      const CameraPath& path);
// The same, taking the scene: once it is in shared memory the coordinator frees its own copy,
// so that a scene of gigabytes is held once and not twice. A scene whose arrays are mapped
// from its cache lets their pages go as they are copied.
WallRunResult runWall(const WallRunOptions& options, PreparedScene&& scene, const CameraPath& path);

}  // namespace tessera
