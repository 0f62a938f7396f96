#pragma once
// What a wall run measured, as the CSV of every worker's every frame (--stats) and as the
// summary `tessera render` prints at the end.

#include <cstdint>
#include <filesystem>
#include <string>

#include "wall/wall_layout.h"
#include "wall_run.h"

namespace tessera {

struct RunSummary {
    uint64_t frames = 0;
    double frames_per_second = 0.0;
    double mean_frame_ms = 0.0;
    double mean_triangles_per_worker = 0.0;  // submitted, per frame
    // Triangle balance: per frame max over workers / mean over workers of triangles submitted.
    double balance_mean = 1.0;
    double balance_worst = 1.0;
    uint64_t balance_worst_frame = 0;
    double balancer_share = 0.0;  // balance_ms (below) as a share of the mean frame time
    double exchange_bytes_per_frame = 0.0;
    double between_nodes_bytes_per_frame = 0.0;  // of it, sent to workers on other machines (MPI runs)
    // What a direct-send sort-last composite would move per frame: every worker sends colour
    // and depth (8 bytes a pixel) of every other worker's tile.
    double sort_last_bytes_per_frame = 0.0;
    // Level of detail and out-of-core, per frame.
    double selected_triangles = 0.0;  // the whole screen's selection (worker 0's, the same everywhere)
    double drawn_proxies = 0.0;       // far-field proxies in it, a frame
    double coordinator_lod_ms = 0.0;  // the coordinator's LOD selection, once a frame for the wall
    double lod_ms = 0.0;              // the slowest worker's reading of it (and lowering N to fit its memory)
    double balance_ms = 0.0;          // the slowest worker's balancing (regionOf; the footprints come with the selection)
    double render_ms = 0.0;           // the slowest worker's drawing of its region
    double uploaded_bytes = 0.0;      // streamed into device memory, all workers
    double selection_bytes = 0.0;     // what re-uploading every worker's selection would stream
    double coherence_ratio = 0.0;     // uploaded / selection: what frame coherence saves
    double resident_bytes_max = 0.0;  // the most any worker held
    double device_bytes_max = 0.0;    // the most device memory any worker allocated
    uint64_t degraded_frames = 0;     // frames in which some worker lowered N to fit its memory
    // Projected LOD error in pixels (lod/lod_selection.h): each frame's largest, averaged over
    // the frames and at worst, and the mean over each frame's visible objects, averaged.
    double max_error_pixels = 0.0;
    double worst_error_pixels = 0.0;
    uint64_t worst_error_frame = 0;
    double mean_error_pixels = 0.0;
    uint64_t frames_short_handed = 0; // frames drawn by fewer workers than the wall has
};

RunSummary summarize(const WallRunResult& result, const WallLayout& layout);

// One row per frame and worker: region, triangles, bytes, every step's milliseconds; and the
// faults, one row each, in faultsCsvPath(file).
void writeStatsCsv(const std::filesystem::path& file, const WallRunResult& result);
// stats.csv -> stats-faults.csv
std::filesystem::path faultsCsvPath(const std::filesystem::path& stats);

std::string formatSummary(const RunSummary& summary);
// The faults survived, one line each with detection, recovery and rejoin times; empty if none.
std::string formatFaults(const WallRunResult& result);

}  // namespace tessera
