#pragma once
// The end-of-run breakdown, laid out as the dissertation's tables 3.1 and 4.1: one row per
// worker, the mean milliseconds a frame of each component of the frame, then what the worker
// moved and used. The components add up to the worker's frame:
//
//   LOD selection   reading the coordinator's selection, fitting it to device memory
//   load balancing  the tree walk to its region
//   out-of-core     culling against the region, streaming what the device lacks, draw records
//   reformation     mesh reformation on the device (timestamps)
//   rasterisation   the rest of the render step: drawing and reading the region back
//   frame exchange  sending the pieces, assembling the tiles
//   synchronisation the camera, render and display barriers (the cost of imbalance)
//   display         showing the tiles

#include <cstdint>
#include <string>
#include <vector>

#include "wall_run.h"

namespace tessera {

struct WorkerBreakdown {
    uint32_t worker = 0;
    uint64_t frames = 0;  // frames it completed
    double lod_ms = 0.0, balance_ms = 0.0, out_of_core_ms = 0.0, reform_ms = 0.0, raster_ms = 0.0, exchange_ms = 0.0,
           sync_ms = 0.0, display_ms = 0.0;
    double camera_sync_ms = 0.0, render_sync_ms = 0.0, display_sync_ms = 0.0;  // sync_ms, barrier by barrier
    double device_ms = 0.0;              // on the device in all (timestamps)
    double cpu_ms = 0.0;                 // process CPU time, user and system, a frame
    double triangles = 0.0;              // submitted, a frame
    double bytes_sent = 0.0, bytes_received = 0.0, uploaded_bytes = 0.0;  // a frame
    uint64_t peak_rss_bytes = 0, device_bytes = 0;  // the most over the run
    double frameMs() const
    {
        return lod_ms + balance_ms + out_of_core_ms + reform_ms + raster_ms + exchange_ms + sync_ms + display_ms;
    }
};

// Per worker, in rank order; a worker that completed no frame has no row. A frame's display
// barrier is measured in the next frame, so the last frame counts none.
std::vector<WorkerBreakdown> breakdownByWorker(const WallRunResult& result);

// The table, then a line for the coordinator's share and one for the run as a whole.
std::string formatBreakdown(const std::vector<WorkerBreakdown>& rows, const WallRunResult& result, double frames_per_second,
                            double balance_mean);

}  // namespace tessera
