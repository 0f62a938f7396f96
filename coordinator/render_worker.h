#pragma once
// A worker process that draws the frames a bench asks for (wall/render_service.h): the
// coordinator keeps the scene, the camera and the selection; the device lives in the worker,
// so a driver crash ends that process, and the bench reports it, instead of the coordinator.

#include <cstdint>
#include <optional>
#include <string>

#include "interrupt_signals.h"
#include "lod/lod_selection.h"
#include "scene/camera.h"
#include "scene/scene.h"
#include "transport/shared_segment.h"
#include "util/image.h"
#include "worker_processes.h"

namespace tessera {

struct RenderWorkerOptions {
    uint32_t max_width = 1920, max_height = 1080;  // the largest frame it will be asked for
    uint64_t device_memory = 0;                    // for its renderer; 0: what the device reports
};

struct RenderedFrame {
    ImageRgba8 image;
    uint32_t tiles = 0;            // 1, 4, 16, ...: what the frame was drawn in
    uint64_t triangles_drawn = 0;
    double gpu_ms = 0.0;           // device timestamps, summed over the tiles
    double frame_ms = 0.0;         // the worker's wall time for the frame
};

class RenderWorker {
public:
    // Puts `scene` (static: no crowd) into shared memory and starts the worker; returns once
    // its device is ready. Throws InputError, DeviceError or std::runtime_error with the
    // worker's reason when it cannot start.
    RenderWorker(const SceneView& scene, const std::string& scene_name, const RenderWorkerOptions& options);
    ~RenderWorker();  // stops the worker (killed if it does not stop) and removes the segments
    RenderWorker(const RenderWorker&) = delete;
    RenderWorker& operator=(const RenderWorker&) = delete;

    // The w x h frame seen by `camera`: with `lod` (selected for that camera and screen) in the
    // fewest 1, 4, 16, ... tiles that fit the device; without, everything at full detail in one.
    // Throws InputError when the worker refuses the request as asked (it goes on); DeviceError
    // (a frame that fits the device in no tiling, say) or std::runtime_error with the worker's
    // reason when it stops or dies, and Interrupted on Ctrl-C, after which the object is unusable.
    RenderedFrame render(const Camera& camera, uint32_t w, uint32_t h, const LodSelection* lod = nullptr);

    const std::string& deviceName() const { return device_name_; }

private:
    // Throws the reason the worker stopped (its own report, else how it exited), once it is reaped.
    [[noreturn]] void failed(const std::string& doing, std::optional<WorkerExit> exit = std::nullopt);
    void watch(const std::string& doing);

    InterruptGuard interrupts_;
    SegmentOwner segments_;
    std::optional<SharedSegment> scene_;
    std::optional<SharedSegment> selection_;
    std::optional<SharedSegment> service_;
    uint64_t objects_ = 0;
    uint64_t sequence_ = 0;
    std::string device_name_;
    WorkerProcesses processes_;
    bool usable_ = true;
};

}  // namespace tessera
