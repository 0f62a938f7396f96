#include "run_report.h"

#include <algorithm>
#include <fstream>

#include <fmt/format.h>

#include "util/error.h"

namespace tessera {

RunSummary summarize(const WallRunResult& result, const WallLayout& layout)
{
    RunSummary s;
    s.frames = result.frames.size();
    if (s.frames == 0) return s;
    s.frames_per_second = result.total_ms > 0.0 ? double(s.frames) / (result.total_ms / 1e3) : 0.0;
    double frame_ms = 0.0, balance_sum = 0.0, bytes = 0.0, between = 0.0, triangles = 0.0;
    s.balance_worst = 0.0;
    for (uint64_t f = 0; f < s.frames; ++f) {
        const auto& workers = result.frames[f];
        uint64_t most = 0, total = 0;
        double slowest_lod = 0.0, slowest_balance = 0.0, slowest_render = 0.0;
        bool degraded = false;
        if (!workers.empty()) {
            s.selected_triangles += double(workers[0].selected_triangles);
            s.drawn_proxies += double(workers[0].drawn_proxies);
            s.max_error_pixels += workers[0].max_error_pixels;
            s.mean_error_pixels += workers[0].mean_error_pixels;
            if (workers[0].max_error_pixels > s.worst_error_pixels) {
                s.worst_error_pixels = workers[0].max_error_pixels;
                s.worst_error_frame = f;
            }
        }
        for (const WorkerFrameStats& w : workers) {
            slowest_lod = std::max(slowest_lod, w.lod_ms);
            slowest_balance = std::max(slowest_balance, w.balance_ms);
            slowest_render = std::max(slowest_render, w.render_ms);
            s.uploaded_bytes += double(w.uploaded_bytes);
            s.selection_bytes += double(w.selection_bytes);
            s.resident_bytes_max = std::max(s.resident_bytes_max, double(w.resident_bytes));
            s.device_bytes_max = std::max(s.device_bytes_max, double(w.device_bytes));
            degraded = degraded || w.degraded;
            most = std::max(most, w.triangles_submitted);
            total += w.triangles_submitted;
            bytes += double(w.bytes_sent);
            between += double(w.bytes_sent_between_nodes);
        }
        s.frames_short_handed += workers.size() < layout.workers() ? 1 : 0;
        double mean = workers.empty() ? 0.0 : double(total) / double(workers.size());
        double ratio = mean > 0.0 ? double(most) / mean : 1.0;
        balance_sum += ratio;
        if (ratio > s.balance_worst) {
            s.balance_worst = ratio;
            s.balance_worst_frame = f;
        }
        triangles += mean;
        s.lod_ms += slowest_lod;
        s.balance_ms += slowest_balance;
        s.render_ms += slowest_render;
        s.degraded_frames += degraded ? 1 : 0;
        frame_ms += f < result.frame_ms.size() ? result.frame_ms[f] : 0.0;
        s.coordinator_lod_ms += f < result.selection_ms.size() ? result.selection_ms[f] : 0.0;
    }
    double n = double(s.frames);
    s.mean_frame_ms = frame_ms / n;
    s.mean_triangles_per_worker = triangles / n;
    s.balance_mean = balance_sum / n;
    s.balance_ms /= n;
    s.balancer_share = s.mean_frame_ms > 0.0 ? s.balance_ms / s.mean_frame_ms : 0.0;
    s.exchange_bytes_per_frame = bytes / n;
    s.between_nodes_bytes_per_frame = between / n;
    s.coherence_ratio = s.selection_bytes > 0.0 ? s.uploaded_bytes / s.selection_bytes : 0.0;
    s.selected_triangles /= n;
    s.drawn_proxies /= n;
    s.lod_ms /= n;
    s.coordinator_lod_ms /= n;
    s.render_ms /= n;
    s.max_error_pixels /= n;
    s.mean_error_pixels /= n;
    s.uploaded_bytes /= n;
    s.selection_bytes /= n;
    double k = double(layout.workers());
    s.sort_last_bytes_per_frame = k * (k - 1.0) * double(layout.tile_width) * double(layout.tile_height) * 8.0;
    return s;
}

std::filesystem::path faultsCsvPath(const std::filesystem::path& stats)
{
    std::filesystem::path faults = stats;
    faults.replace_filename(stats.stem().string() + "-faults" + stats.extension().string());
    return faults;
}

namespace {

// The per-frame CSV's columns, in order: a name and the value's text.
struct StatsColumn {
    const char* name;
    std::string (*value)(const WorkerFrameStats& s);
};

std::string ms(double v) { return fmt::format("{:.3f}", v); }

constexpr StatsColumn kStatsColumns[] = {
    {"worker", [](const WorkerFrameStats& s) { return std::to_string(s.worker); }},
    {"epoch", [](const WorkerFrameStats& s) { return std::to_string(s.epoch); }},
    {"live_workers", [](const WorkerFrameStats& s) { return std::to_string(s.live_workers); }},
    {"tiles_shown", [](const WorkerFrameStats& s) { return std::to_string(s.tiles_shown); }},
    {"region_x", [](const WorkerFrameStats& s) { return std::to_string(s.region.x); }},
    {"region_y", [](const WorkerFrameStats& s) { return std::to_string(s.region.y); }},
    {"region_width", [](const WorkerFrameStats& s) { return std::to_string(s.region.width); }},
    {"region_height", [](const WorkerFrameStats& s) { return std::to_string(s.region.height); }},
    {"objects", [](const WorkerFrameStats& s) { return std::to_string(s.objects_submitted); }},
    {"triangles", [](const WorkerFrameStats& s) { return std::to_string(s.triangles_submitted); }},
    {"balancer_triangles", [](const WorkerFrameStats& s) { return std::to_string(s.balancer_triangles); }},
    {"lod_budget", [](const WorkerFrameStats& s) { return std::to_string(s.lod_budget); }},
    {"selected_triangles", [](const WorkerFrameStats& s) { return std::to_string(s.selected_triangles); }},
    {"proxies", [](const WorkerFrameStats& s) { return std::to_string(s.drawn_proxies); }},
    {"max_error_px", [](const WorkerFrameStats& s) { return ms(s.max_error_pixels); }},
    {"mean_error_px", [](const WorkerFrameStats& s) { return ms(s.mean_error_pixels); }},
    {"selection_hash", [](const WorkerFrameStats& s) { return std::to_string(s.selection_hash); }},
    {"degraded", [](const WorkerFrameStats& s) { return std::to_string(s.degraded); }},
    {"resident_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.resident_bytes); }},
    {"uploaded_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.uploaded_bytes); }},
    {"selection_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.selection_bytes); }},
    {"device_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.device_bytes); }},
    {"bytes_sent", [](const WorkerFrameStats& s) { return std::to_string(s.bytes_sent); }},
    {"bytes_received", [](const WorkerFrameStats& s) { return std::to_string(s.bytes_received); }},
    {"bytes_sent_between_nodes", [](const WorkerFrameStats& s) { return std::to_string(s.bytes_sent_between_nodes); }},
    {"cpu_user_ms", [](const WorkerFrameStats& s) { return ms(s.cpu_user_ms); }},
    {"cpu_system_ms", [](const WorkerFrameStats& s) { return ms(s.cpu_system_ms); }},
    {"rss_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.rss_bytes); }},
    {"peak_rss_bytes", [](const WorkerFrameStats& s) { return std::to_string(s.peak_rss_bytes); }},
    {"camera_sync_ms", [](const WorkerFrameStats& s) { return ms(s.camera_sync_ms); }},
    {"lod_ms", [](const WorkerFrameStats& s) { return ms(s.lod_ms); }},
    {"balance_ms", [](const WorkerFrameStats& s) { return ms(s.balance_ms); }},
    {"render_ms", [](const WorkerFrameStats& s) { return ms(s.render_ms); }},
    {"cull_ms", [](const WorkerFrameStats& s) { return ms(s.cull_ms); }},
    {"upload_ms", [](const WorkerFrameStats& s) { return ms(s.upload_ms); }},
    {"reform_ms", [](const WorkerFrameStats& s) { return ms(s.reform_ms); }},
    {"skin_ms", [](const WorkerFrameStats& s) { return ms(s.skin_ms); }},
    {"gpu_ms", [](const WorkerFrameStats& s) { return ms(s.gpu_ms); }},
    {"render_sync_ms", [](const WorkerFrameStats& s) { return ms(s.render_sync_ms); }},
    {"exchange_ms", [](const WorkerFrameStats& s) { return ms(s.exchange_ms); }},
    {"display_ms", [](const WorkerFrameStats& s) { return ms(s.display_ms); }},
    {"display_sync_ms", [](const WorkerFrameStats& s) { return ms(s.display_sync_ms); }},
};

}  // namespace

void writeStatsCsv(const std::filesystem::path& file, const WallRunResult& result)
{
    std::ofstream out(file);
    if (!out) failInput("--stats {}: cannot be written", file.string());
    out << "frame";
    for (const StatsColumn& c : kStatsColumns) out << ',' << c.name;
    out << ",frame_ms,coordinator_lod_ms\n";
    for (uint64_t f = 0; f < result.frames.size(); ++f) {
        double frame_ms = f < result.frame_ms.size() ? result.frame_ms[f] : 0.0;
        double selection_ms = f < result.selection_ms.size() ? result.selection_ms[f] : 0.0;
        for (const WorkerFrameStats& s : result.frames[f]) {
            out << f;
            for (const StatsColumn& c : kStatsColumns) out << ',' << c.value(s);
            out << ',' << ms(frame_ms) << ',' << ms(selection_ms) << '\n';
        }
    }
    out.flush();
    if (!out) failInput("--stats {}: write failed", file.string());

    std::filesystem::path faults_file = faultsCsvPath(file);
    std::ofstream faults(faults_file);
    if (!faults) failInput("--stats {}: cannot be written", faults_file.string());
    faults << "worker,incarnation,pid,frame,what,last_sign_unix_ms,detected_unix_ms,recovered_unix_ms,recovered_frame,"
              "restarted_unix_ms,rejoined_unix_ms,rejoined_frame,detection_ms,recovery_ms,rejoin_ms\n";
    for (const FaultRecord& r : result.faults) {
        std::string what = r.what;
        std::replace(what.begin(), what.end(), ',', ';');
        faults << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", r.worker, r.incarnation, r.pid, r.frame, what,
                              r.last_sign_ms, r.detected_ms, r.recovered_ms, r.recovered_frame, r.restarted_ms, r.rejoined_ms,
                              r.rejoined_frame, r.detected_ms - r.last_sign_ms, r.recovered_ms ? r.recovered_ms - r.detected_ms : -1,
                              r.rejoined_ms ? r.rejoined_ms - r.detected_ms : -1);
    }
    faults.flush();
    if (!faults) failInput("--stats {}: write failed", faults_file.string());
}

std::string formatFaults(const WallRunResult& result)
{
    if (result.faults.empty()) return {};
    std::string out = fmt::format("faults: {} survived\n", result.faults.size());
    for (const FaultRecord& r : result.faults) {
        out += fmt::format("  frame {}: worker {} (pid {}) {}; detected after {} ms", r.frame, r.worker, r.pid, r.what,
                           r.detected_ms - r.last_sign_ms);
        if (r.recovered_ms) out += fmt::format(", frame {} done without it {} ms later", r.recovered_frame, r.recovered_ms - r.detected_ms);
        if (r.rejoined_ms) out += fmt::format(", back in frame {} after {:.2f} s", r.rejoined_frame, double(r.rejoined_ms - r.detected_ms) / 1e3);
        else if (r.restarted_ms) out += ", restarted but not back before the end";
        else out += ", not restarted";
        out += "\n";
    }
    return out;
}

std::string formatSummary(const RunSummary& s)
{
    return fmt::format(
        "{} frames at {:.2f} frames/s ({:.1f} ms a frame)\n"
        "triangles per worker: {:.2f} M a frame; balance max/mean {:.3f} on average, {:.3f} at worst (frame {})\n"
        "load balancing: {:.2f} ms a frame ({:.1f}% of the frame)\n"
        "exchange: {:.2f} MB a frame{} (a direct-send sort-last composite would move {:.2f} MB)\n"
        "LOD: {:.2f} M triangles selected a frame ({:.0f} far-field proxies), selected in {:.2f} ms by the coordinator (during the "
        "previous frame), read in {:.2f} ms by a worker{}; projected error {:.2f} px at most on average, "
        "{:.2f} px at worst (frame {}), {:.3f} px mean\n"
        "streaming: {:.2f} MB uploaded a frame against {:.2f} MB to re-upload the selections (ratio {:.3f}); "
        "at most {:.1f} MiB resident, {:.1f} MiB of device memory per worker\n",
        s.frames, s.frames_per_second, s.mean_frame_ms, s.mean_triangles_per_worker / 1e6, s.balance_mean,
        s.balance_worst, s.balance_worst_frame, s.balance_ms, s.balancer_share * 100.0, s.exchange_bytes_per_frame / 1e6,
        s.between_nodes_bytes_per_frame > 0.0 ? fmt::format(", {:.2f} MB of it between machines", s.between_nodes_bytes_per_frame / 1e6)
                                              : std::string(),
        s.sort_last_bytes_per_frame / 1e6, s.selected_triangles / 1e6, s.drawn_proxies, s.coordinator_lod_ms, s.lod_ms,
        s.degraded_frames ? fmt::format(" ({} frame(s) lowered to fit device memory)", s.degraded_frames) : std::string(),
        s.max_error_pixels, s.worst_error_pixels, s.worst_error_frame, s.mean_error_pixels,
        s.uploaded_bytes / 1e6, s.selection_bytes / 1e6, s.coherence_ratio, s.resident_bytes_max / double(1 << 20),
        s.device_bytes_max / double(1 << 20)) +
           (s.frames_short_handed ? fmt::format("{} frame(s) drawn by fewer workers than the wall has\n", s.frames_short_handed)
                                  : std::string());
}

}  // namespace tessera
