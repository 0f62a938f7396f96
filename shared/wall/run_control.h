#pragma once
// The control segment of a wall run: what every worker needs to know about the run, what the
// coordinator decides frame by frame, and what each worker reports back. A small, fixed,
// versioned layout of plain structs (kRunControlVersion).
//
//   RunDescription    the run's settings and the names of the other segments; written by the
//                     coordinator before any worker starts, read-only afterwards
//   PublishedBlock    the coordinator's current decision (PublishedState: the frame and its
//                     camera, the membership, who shows which tile), under a sequence lock:
//                     the coordinator is its only writer; workers copy it whole and retry
//                     when the sequence moved meanwhile
//   WorkerReport      per rank and slot parity (incarnation % 2, transport/membership.h): that
//                     incarnation's state and per-frame measurements. The coordinator zeroes a
//                     slot before starting its process (and after reaping the slot's previous
//                     one); afterwards only that process writes it
//
// Each field below says who writes it and when. Orders, for the fields that are not atomics:
// the description is written before any worker process exists (fork + exec orders it); a
// worker writes its frame report before it arrives at the frame's display barrier (a release,
// shared/transport), and the coordinator reads it after passing that barrier (an acquire). The
// atomics state their order and its partner beside them. Everything a worker reads here it
// checks before use (worker/wall_worker.cpp: checkedDescription, checkState).

#include <atomic>
#include <cstdint>
#include <type_traits>

#include "scene/camera.h"
#include "transport/membership.h"
#include "util/pixel_rect.h"
#include "wall/frame_stats.h"
#include "wall/wall_layout.h"

namespace tessera {

inline constexpr uint32_t kMaxWorkers = kMaxRanks;

// Exit codes of tessera-worker, read by the coordinator.
inline constexpr int kWorkerExitOk = 0;
inline constexpr int kWorkerExitFailed = 1;     // a fault: the reason is in its WorkerReport; it may restart
inline constexpr int kWorkerExitBadInput = 2;   // the run's input was wrong: the run ends
inline constexpr int kWorkerExitAborted = 3;    // the run was aborted by someone else
inline constexpr int kWorkerExitFatal = 4;      // the run cannot go on (e.g. validation messages): it ends
inline constexpr int kWorkerExitFenced = 5;     // it found itself declared dead and stepped aside
inline constexpr int kWorkerExitDevice = 6;     // its device cannot do what the run needs (DeviceError): the run ends
inline constexpr uint64_t kRunControlMagic = 0x364c5254'53455454ull;  // "TTESTRL6"
inline constexpr uint32_t kRunControlVersion = 9;
inline constexpr uint64_t kWorkerReportMagic = 0x31545052'53455454ull;  // "TTESPRT1"

enum class DisplayMode : uint32_t { Headless = 0, X11 = 1 };

struct TileWindowRecord {
    char display[64];  // terminated; empty: $DISPLAY
    int32_t x, y;
};

// Written by the coordinator before any worker starts; read-only afterwards.
struct RunDescription {
    uint64_t magic;
    uint32_t version;
    uint32_t workers;  // K ranks, one per tile
    // The wall: rows x columns of tile_width x tile_height monitors, bezels between them.
    uint32_t rows, columns, tile_width, tile_height, bezel_x, bezel_y;
    // Balancing.
    uint32_t balance_mode;  // BalanceMode
    uint32_t strip_count;
    double time_damping;
    uint32_t balance_threads;
    // Display.
    uint32_t display_mode;  // DisplayMode
    // Level of detail and device memory.
    uint64_t triangle_budget;  // N; kFullDetail (lod/lod_selection.h) for everything
    double max_error_pixels;   // LOD selection stops refining below it; 0: only N limits
    uint64_t device_memory;    // per worker, bytes; 0: what the device reports
    uint32_t validation;
    uint32_t region_outlines;
    uint32_t device_index[kMaxWorkers];
    TileWindowRecord windows[kMaxWorkers];
    char scene_segment[128];
    char exchange_segment[128];
    char display_segment[128];  // the tiles' display buffers (wall/display_surface.h)
    char selection_segment[128];  // each frame's LOD selection (wall/published_selection.h)
    char trace_segment[128];      // the workers' trace buffers (wall/trace_segment.h); empty: no trace
    char crowd_segment[128];      // the crowd and its characters (crowd/crowd_segment.h); empty: no crowd
    uint32_t overlay;             // 1: a statistics overlay is drawn onto each tile (wall/stats_overlay.h)
    uint32_t reserved;
    int64_t timeout_ms;         // for every wait on another process
};

// The coordinator's decision for the frame the workers run next (in a PublishedBlock).
struct PublishedState {
    uint64_t frame;
    uint32_t stop;  // 1: leave the frame loop and exit cleanly
    uint32_t save;  // 1: this frame's tiles are saved (the coordinator writes the files)
    Camera camera;
    uint32_t trace;  // 1: the workers record this frame's steps (--trace-frames)
    Membership membership;
    uint32_t tile_owner[kMaxWorkers];      // the rank that shows tile t
    uint32_t display_parity[kMaxWorkers];  // which of tile t's two display buffers it writes
};
static_assert(std::is_trivially_copyable_v<PublishedState> && sizeof(PublishedState) % 8 == 0);

// Written by the coordinator alone (publishState), read by every worker (readState).
struct alignas(64) PublishedBlock {
    // Sequence lock: odd while the coordinator writes `words`. Stored release after the words,
    // paired with the worker's acquire load before and after it copies them.
    std::atomic<uint64_t> sequence;
    // The epoch of the last published membership, stored (release) after it: the word the
    // transport loads (acquire) during every wait (shm_transport.h).
    std::atomic<uint64_t> epoch;
    // Bumped while the coordinator runs (it watches its workers in every wait): a worker
    // waiting long for the next frame (a linger, a wait for restarts) knows it is not hung.
    // Relaxed on both sides: only its change is read, no other data travels with it.
    std::atomic<uint64_t> coordinator_beat;
    uint64_t words[sizeof(PublishedState) / 8];  // a PublishedState, each word stored release and loaded acquire
};

enum class WorkerState : uint32_t { Starting = 0, Ready = 1, Failed = 2, Done = 3 };

// One frame as a worker ran it, written before its display barrier.
struct FrameReport {
    uint64_t frame;
    uint64_t epoch;
    double render_ms;                 // feeds time-mode balancing next frame
    double previous_display_sync_ms;  // how long the previous frame's display barrier took
    WorkerFrameStats stats;
};

struct WorkerReport {
    // Written by the coordinator when it prepares the slot, before it starts the process; the
    // magic is stored last (release); the process, started after, checks it before it uses the slot.
    uint64_t magic;
    uint32_t rank;
    uint32_t incarnation;
    // Written by the slot's process, and by nobody else, after it attached:
    // its state: Ready once its device and scene are set up, Failed after it wrote `message`,
    // Done when it leaves the frame loop. Stored release (pid, device_name and message before
    // it), loaded acquire by the coordinator (stateOf, onExit) before it reads those fields.
    std::atomic<uint32_t> state;  // WorkerState
    uint32_t pid;                 // when it attached
    char device_name[128];        // terminated; before Ready
    char message[512];            // why it failed, one line, terminated; before Failed
    FrameReport frames[2];        // frame f in slot f % 2, before frame f's display barrier
};
static_assert(std::atomic<uint32_t>::is_always_lock_free);

struct RunControl {
    RunDescription run;
    PublishedBlock published;
    WorkerReport reports[kMaxWorkers][2];  // [rank][incarnation % 2]
};
// Shared between processes mapping it at different addresses: plain data at fixed offsets.
static_assert(std::is_standard_layout_v<RunControl> && std::is_trivially_destructible_v<RunControl>);
static_assert(std::is_trivially_copyable_v<RunDescription> && std::is_trivially_copyable_v<FrameReport>);

// The wall into the description (rows to windows; `wall` was validated), and back out of one
// a worker has checked (rows x columns == workers, names terminated).
void describeWall(RunDescription& run, const WallLayout& wall);
WallLayout wallOf(const RunDescription& run);

// The coordinator's side of the sequence lock.
void publishState(PublishedBlock& block, const PublishedState& state);
// A worker's side: the state as last published (a consistent copy) and its sequence number.
PublishedState readState(const PublishedBlock& block, uint64_t& sequence);

}  // namespace tessera
