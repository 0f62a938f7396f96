#include "run_breakdown.h"

#include <algorithm>
#include <numeric>

#include <fmt/format.h>

namespace tessera {

std::vector<WorkerBreakdown> breakdownByWorker(const WallRunResult& result)
{
    std::vector<WorkerBreakdown> rows;
    for (const auto& frame : result.frames)
        for (const WorkerFrameStats& s : frame) {
            if (s.worker >= rows.size()) rows.resize(s.worker + 1);
            WorkerBreakdown& b = rows[s.worker];
            b.worker = s.worker;
            ++b.frames;
            b.lod_ms += s.lod_ms;
            b.balance_ms += s.balance_ms;
            b.out_of_core_ms += s.cull_ms + s.upload_ms;
            b.reform_ms += s.reform_ms;
            b.raster_ms += std::max(0.0, s.render_ms - s.cull_ms - s.upload_ms - s.reform_ms);
            b.exchange_ms += s.exchange_ms;
            b.camera_sync_ms += s.camera_sync_ms;
            b.render_sync_ms += s.render_sync_ms;
            b.display_sync_ms += s.display_sync_ms;
            b.display_ms += s.display_ms;
            b.device_ms += s.gpu_ms;
            b.cpu_ms += s.cpu_user_ms + s.cpu_system_ms;
            b.triangles += double(s.triangles_submitted);
            b.bytes_sent += double(s.bytes_sent);
            b.bytes_received += double(s.bytes_received);
            b.uploaded_bytes += double(s.uploaded_bytes);
            b.peak_rss_bytes = std::max(b.peak_rss_bytes, s.peak_rss_bytes);
            b.device_bytes = std::max(b.device_bytes, s.device_bytes);
        }
    std::erase_if(rows, [](const WorkerBreakdown& b) { return b.frames == 0; });
    for (WorkerBreakdown& b : rows) {
        const double n = double(b.frames);
        for (double* v : {&b.lod_ms, &b.balance_ms, &b.out_of_core_ms, &b.reform_ms, &b.raster_ms, &b.exchange_ms, &b.camera_sync_ms,
                          &b.render_sync_ms, &b.display_sync_ms, &b.display_ms, &b.device_ms, &b.cpu_ms, &b.triangles, &b.bytes_sent,
                          &b.bytes_received, &b.uploaded_bytes})
            *v /= n;
        b.sync_ms = b.camera_sync_ms + b.render_sync_ms + b.display_sync_ms;
    }
    return rows;
}

std::string formatBreakdown(const std::vector<WorkerBreakdown>& rows, const WallRunResult& result, double frames_per_second,
                            double balance_mean)
{
    std::string out = "breakdown, mean ms a frame per worker (components as the dissertation's tables 3.1 and 4.1):\n";
    out += fmt::format("{:>6} {:>8} {:>8} {:>11} {:>11} {:>8} {:>8} {:>8} {:>8} {:>8} | {:>8} {:>6} {:>9} {:>9} {:>9} {:>9}\n", "worker",
                       "LOD", "balance", "out-of-core", "reformation", "raster", "exchange", "sync", "display", "frame",
                       "M tris", "CPU %", "peak MiB", "dev MiB", "sent MB", "upload MB");
    for (const WorkerBreakdown& b : rows) {
        const double frame = b.frameMs();
        out += fmt::format("{:>6} {:>8.2f} {:>8.2f} {:>11.2f} {:>11.2f} {:>8.2f} {:>8.2f} {:>8.2f} {:>8.2f} {:>8.2f} | {:>8.3f} {:>6.0f} "
                           "{:>9.1f} {:>9.1f} {:>9.3f} {:>9.3f}\n",
                           b.worker, b.lod_ms, b.balance_ms, b.out_of_core_ms, b.reform_ms, b.raster_ms, b.exchange_ms, b.sync_ms,
                           b.display_ms, frame, b.triangles / 1e6, frame > 0.0 ? 100.0 * b.cpu_ms / frame : 0.0,
                           double(b.peak_rss_bytes) / double(1 << 20), double(b.device_bytes) / double(1 << 20), b.bytes_sent / 1e6,
                           b.uploaded_bytes / 1e6);
    }
    double selection = result.selection_ms.empty()
                           ? 0.0
                           : std::accumulate(result.selection_ms.begin(), result.selection_ms.end(), 0.0) / double(result.selection_ms.size());
    double sent = 0.0, uploaded = 0.0;
    for (const WorkerBreakdown& b : rows) {
        sent += b.bytes_sent;
        uploaded += b.uploaded_bytes;
    }
    out += fmt::format("coordinator: LOD selection {:.2f} ms a frame, made during the workers' previous frame\n", selection);
    out += fmt::format("wall: {:.2f} frames/s, balance max/mean {:.3f}, {:.3f} MB exchanged and {:.3f} MB uploaded a frame in all\n",
                       frames_per_second, balance_mean, sent / 1e6, uploaded / 1e6);
    return out;
}

}  // namespace tessera
