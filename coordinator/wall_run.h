#pragma once
// A wall run: the coordinator's side of `tessera render`. It places the scene and the run's
// control block in shared memory, starts one worker per GPU, drives the frames (camera,
// then display synchronisation) and collects every worker's per-frame measurements.

#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "balance/balancer.h"
#include "wall/wall_layout.h"
#include "lod/lod_selection.h"
#include "scene/camera_path.h"
#include "scene/scene.h"
#include "util/frame_list.h"
#include "wall/frame_stats.h"

namespace tessera {

inline constexpr uint32_t kAutoDevice = UINT32_MAX;

// Ctrl-C or SIGTERM ended the run (workers stopped, shared memory removed).
class Interrupted : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct WallRunOptions {
    WallLayout layout;
    std::vector<uint32_t> devices;  // one per worker; kAutoDevice: round-robin over what exists
    uint64_t frames = 1;
    BalanceSettings balance;
    uint32_t balance_threads = 0;  // per worker; 0: the machine's cores shared among the workers
    uint64_t triangle_budget = kDefaultTriangleBudget;  // N of LOD selection; kFullDetail: everything
    uint64_t device_memory = 0;    // per worker, bytes; 0: what the device reports
    std::string out_dir;
    FrameList save_frames;
    bool region_outlines = false;
    bool validation = false;
    std::chrono::milliseconds timeout{120'000};
};

struct WallRunResult {
    std::vector<std::vector<WorkerFrameStats>> frames;  // [frame][worker]
    std::vector<double> frame_ms;                       // coordinator's wall time per frame
    double total_ms = 0.0;
    std::vector<std::string> device_names;              // per worker
    std::vector<std::string> written;                   // image files, in order
};

// Runs the wall; throws InputError for bad input found by a worker (e.g. a device index),
// std::runtime_error naming the worker when one fails, dies or hangs.
WallRunResult runWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name,
                      const CameraPath& path);

}  // namespace tessera
