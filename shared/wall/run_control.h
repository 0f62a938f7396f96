#pragma once
// The control block of a wall run, in the coordinator's shared-memory segment: what every
// worker needs to know about the run, the camera of the current frame, and what each worker
// reports back. Followed in the same segment by the display surface: the whole wall's
// pixels, where each worker shows its tile (the headless stand-in for its monitor).
//
// Ownership per field, so that no field is written by two processes at once:
// - the coordinator writes the run description before starting workers, and `command`
//   before it joins frame f's camera barrier (workers read it after that barrier);
// - worker w writes only its own `status`, `regions`, `last_render_ms` and `stats` slots.
// The barriers (shared/transport) order these writes: each completes with acquire-release
// semantics, so what one process wrote before a barrier is visible to all after it.

#include <atomic>
#include <cstdint>

#include "scene/camera.h"
#include "scene/screen_rect.h"
#include "wall/frame_stats.h"

namespace tessera {

inline constexpr uint32_t kMaxWorkers = 16;

// Exit codes of tessera-worker, read by the coordinator.
inline constexpr int kWorkerExitOk = 0;
inline constexpr int kWorkerExitFailed = 1;     // the reason is in its WorkerStatus
inline constexpr int kWorkerExitBadInput = 2;   // likewise; the run's input was wrong
inline constexpr int kWorkerExitAborted = 3;    // the run was aborted by someone else
inline constexpr uint64_t kRunControlMagic = 0x314c5254'53455454ull;  // "TTESTRL1"
inline constexpr uint32_t kRunControlVersion = 2;

// The frame every worker renders next, or the order to stop.
struct FrameCommand {
    uint64_t frame = 0;
    uint32_t stop = 0;        // 1: leave the frame loop and exit cleanly
    uint32_t save = 0;        // 1: write this frame's tiles as PNG
    Camera camera;
};

enum class WorkerState : uint32_t { Starting = 0, Ready = 1, Failed = 2, Done = 3 };

struct WorkerStatus {
    std::atomic<uint32_t> state;  // WorkerState
    uint32_t pid;
    char device_name[128];
    char message[512];            // why it failed, one line
};
static_assert(std::atomic<uint32_t>::is_always_lock_free);

struct RunControl {
    uint64_t magic;
    uint32_t version;
    uint32_t workers;
    // The wall: rows x columns of tile_width x tile_height monitors, column-major numbering.
    uint32_t rows, columns, tile_width, tile_height;
    // Balancing.
    uint32_t balance_mode;      // BalanceMode
    uint32_t strip_count;
    double time_damping;
    uint32_t balance_threads;
    // Level of detail and device memory.
    uint64_t triangle_budget;   // N; kFullDetail (lod/lod_selection.h) for everything
    uint64_t device_memory;     // per worker, bytes; 0: what the device reports
    // Rendering and display.
    uint32_t validation;
    uint32_t region_outlines;
    uint32_t device_index[kMaxWorkers];
    char scene_segment[128];
    char exchange_segment[128];
    char out_dir[1024];
    uint64_t display_offset;    // bytes from the start of this segment to the display surface
    uint64_t display_bytes;     // screen width x height x 4
    int64_t timeout_ms;         // for every wait on another process

    FrameCommand command;
    double last_render_ms[kMaxWorkers];          // frame f's render time, read in f + 1 (balance time)
    PixelRect regions[2][kMaxWorkers];           // frame f in slot f % 2
    WorkerFrameStats stats[2][kMaxWorkers];      // frame f in slot f % 2, complete after frame f + 1's display barrier
    WorkerStatus status[kMaxWorkers];
};

}  // namespace tessera
