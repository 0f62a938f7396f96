#pragma once
// What a wall run measured, as the CSV of every worker's every frame (--stats) and as the
// summary `tessera render` prints at the end.

#include <cstdint>
#include <filesystem>
#include <string>

#include "balance/wall_layout.h"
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
    // Load balancing per frame: the slowest worker's footprint projection plus tree walk.
    double balancer_ms = 0.0;
    double balancer_share = 0.0;  // of the mean frame time
    double exchange_bytes_per_frame = 0.0;
    // What a direct-send sort-last composite would move per frame: every worker sends colour
    // and depth (8 bytes a pixel) of every other worker's tile.
    double sort_last_bytes_per_frame = 0.0;
};

RunSummary summarize(const WallRunResult& result, const WallLayout& layout);

// One row per frame and worker: region, triangles, bytes, every step's milliseconds.
void writeStatsCsv(const std::filesystem::path& file, const WallRunResult& result);

std::string formatSummary(const RunSummary& summary);

}  // namespace tessera
