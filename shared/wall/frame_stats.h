#pragma once
// What a worker measured in one frame: the coordinator collects one record per worker per
// frame into the run's CSV, its summary and breakdown table (run_report.h).

#include <cstdint>

#include "util/pixel_rect.h"

namespace tessera {

struct WorkerFrameStats {
    uint64_t frame = 0;
    uint32_t worker = 0;              // its rank (and tile)
    uint64_t epoch = 0;               // the membership it ran under (changes when a worker dies or rejoins)
    uint32_t live_workers = 0;        // workers sharing the screen in that epoch
    uint32_t tiles_shown = 0;         // tiles this worker showed: 1, more while it covers for a dead one
    PixelRect region;                 // what the balancer gave this worker
    uint64_t objects_submitted = 0;   // objects drawn after culling against the region
    uint64_t triangles_submitted = 0; // their selected triangles
    uint64_t balancer_triangles = 0;  // the balancer's own estimate for the region
    uint64_t lod_budget = 0;          // N the frame was selected with (lower than asked when degraded)
    uint64_t selected_triangles = 0;  // the whole screen's selection under it
    uint64_t drawn_proxies = 0;       // far-field proxies in that selection (lod/far_field.h)
    double max_error_pixels = 0.0;    // its largest projected error on screen (lod/lod_selection.h)
    double mean_error_pixels = 0.0;   // and the mean over the visible objects
    uint64_t resident_bytes = 0;      // geometry held in device memory after the frame
    uint64_t uploaded_bytes = 0;      // geometry streamed into device memory for the frame
    uint64_t selection_bytes = 0;     // the geometry the frame needs (uploading it afresh would cost this)
    uint32_t degraded = 0;            // 1: N was lowered to fit the device memory budget
    uint64_t selection_hash = 0;      // selectionHash: the same in every worker of a frame
    uint64_t device_bytes = 0;        // device memory allocated in all
    uint64_t bytes_sent = 0;          // pixel bytes sent to other workers
    uint64_t bytes_received = 0;      // pixel bytes received from them
    uint64_t bytes_sent_between_nodes = 0;  // of bytes_sent, to workers on other machines (MPI runs)
    // The process, sampled at the end of the frame's display step (util/process_usage.h).
    double cpu_user_ms = 0.0;         // CPU time in user mode during the frame, all threads
    double cpu_system_ms = 0.0;       // and in the kernel
    uint64_t rss_bytes = 0;           // resident memory now
    uint64_t peak_rss_bytes = 0;      // and the most so far
    // Milliseconds per step, in frame order.
    double camera_sync_ms = 0.0;      // waiting at the camera barrier
    double lod_ms = 0.0;              // reading the coordinator's LOD selection; lowering N to fit device memory
    double balance_ms = 0.0;          // the tree walk (strip splits) down to this worker's leaf
    double render_ms = 0.0;           // culling, streaming, reformation, drawing, readback
    double cull_ms = 0.0;             // of which culling against the region and planning what the device lacks
    double upload_ms = 0.0;           // of which streaming geometry and writing draw records
    double reform_ms = 0.0;           // of which mesh reformation on the device (timestamps)
    double skin_ms = 0.0;             // of which (of reform_ms) a crowd's skinning (timestamps)
    double gpu_ms = 0.0;              // of which on the device in all (timestamps)
    double render_sync_ms = 0.0;      // waiting at the render barrier
    double exchange_ms = 0.0;         // sending the pieces and assembling the tiles from theirs
    double display_ms = 0.0;          // showing the tiles (display surface, window)
    double display_sync_ms = 0.0;     // waiting at the display barrier
};

}  // namespace tessera
