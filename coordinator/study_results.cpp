#include "study_results.h"

#include <algorithm>
#include <fstream>
#include <numeric>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "run_breakdown.h"
#include "run_report.h"
#include "util/error.h"
#include "util/statistics.h"

namespace tessera {

namespace {

constexpr const char* kSettingsHeader = "workers,wall,screen,budget,strips,balance,lod,balancing,device_memory,crowd";

// FNV-1a: a hash that stays the same from build to build, to tell studies apart on resume.
uint64_t stableHash(std::string_view text)
{
    uint64_t h = 14695981039346656037ull;
    for (char c : text) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    return h;
}

std::string csvField(std::string text)
{
    std::replace(text.begin(), text.end(), ',', ';');
    std::replace(text.begin(), text.end(), '\n', ' ');
    return text;
}

std::string settingsOf(const StudyPoint& p)
{
    return fmt::format("{},{},{},{},{},{},{},{},{},{}", p.workers, csvField(p.wall), p.screen, p.budget, p.strips, p.balance,
                       p.lod ? 1 : 0, p.balancing ? 1 : 0, p.device_memory.empty() ? "device" : p.device_memory, p.crowd);
}

std::vector<std::string> splitCsv(const std::string& line)
{
    std::vector<std::string> fields;
    std::stringstream in(line);
    std::string field;
    while (std::getline(in, field, ',')) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    return fields;
}

WallRunResult withoutWarmUp(const WallRunResult& result, uint64_t skip)
{
    WallRunResult t;
    auto from = [&](const auto& v) { return v.begin() + std::ptrdiff_t(std::min<size_t>(skip, v.size())); };
    t.frames.assign(from(result.frames), result.frames.end());
    t.frame_ms.assign(from(result.frame_ms), result.frame_ms.end());
    t.selection_ms.assign(from(result.selection_ms), result.selection_ms.end());
    t.total_ms = std::accumulate(t.frame_ms.begin(), t.frame_ms.end(), 0.0);
    return t;
}

struct Spread {
    double median = 0.0, low = 0.0, high = 0.0;
};

Spread spreadOf(std::vector<double> values)
{
    Spread s;
    if (values.empty()) return s;
    s.median = median(values);
    s.low = *std::min_element(values.begin(), values.end());
    s.high = *std::max_element(values.begin(), values.end());
    return s;
}

}  // namespace

const std::vector<std::string>& studyMetricNames()
{
    static const std::vector<std::string> names = {
        "fps", "frame_ms", "lod_ms", "balance_ms", "out_of_core_ms", "reform_ms", "raster_ms", "exchange_ms", "sync_ms",
        "display_ms", "coordinator_lod_ms", "device_ms", "cpu_percent", "triangles_per_worker", "triangle_spread",
        "balance_mean", "balance_worst", "balancer_share", "exchange_mb", "uploaded_mb", "selected_triangles",
        "peak_rss_mib", "device_mib", "degraded_frames", "max_error_px",
    };
    return names;
}

std::vector<double> studyMetrics(const WallRunResult& full, const WallLayout& layout, uint64_t skip_frames)
{
    const WallRunResult result = withoutWarmUp(full, skip_frames);
    const RunSummary s = summarize(result, layout);
    const std::vector<WorkerBreakdown> rows = breakdownByWorker(result);
    auto mean = [&](auto member) {
        double sum = 0.0;
        for (const WorkerBreakdown& b : rows) sum += member(b);
        return rows.empty() ? 0.0 : sum / double(rows.size());
    };
    double spread = 0.0, peak_rss = 0.0;
    for (const auto& frame : result.frames) {
        uint64_t most = 0, least = UINT64_MAX;
        for (const WorkerFrameStats& w : frame) {
            most = std::max(most, w.triangles_submitted);
            least = std::min(least, w.triangles_submitted);
        }
        spread += frame.empty() ? 0.0 : double(most - least);
    }
    spread /= std::max<double>(1.0, double(result.frames.size()));
    for (const WorkerBreakdown& b : rows) peak_rss = std::max(peak_rss, double(b.peak_rss_bytes) / double(1 << 20));
    std::vector<double> m = {
        s.frames_per_second,
        s.mean_frame_ms,
        mean([](const WorkerBreakdown& b) { return b.lod_ms; }),
        mean([](const WorkerBreakdown& b) { return b.balance_ms; }),
        mean([](const WorkerBreakdown& b) { return b.out_of_core_ms; }),
        mean([](const WorkerBreakdown& b) { return b.reform_ms; }),
        mean([](const WorkerBreakdown& b) { return b.raster_ms; }),
        mean([](const WorkerBreakdown& b) { return b.exchange_ms; }),
        mean([](const WorkerBreakdown& b) { return b.sync_ms; }),
        mean([](const WorkerBreakdown& b) { return b.display_ms; }),
        s.coordinator_lod_ms,
        mean([](const WorkerBreakdown& b) { return b.device_ms; }),
        s.mean_frame_ms > 0.0 ? 100.0 * mean([](const WorkerBreakdown& b) { return b.cpu_ms; }) / s.mean_frame_ms : 0.0,
        s.mean_triangles_per_worker,
        spread,
        s.balance_mean,
        s.balance_worst,
        s.balancer_share,
        s.exchange_bytes_per_frame / 1e6,
        s.uploaded_bytes / 1e6,
        s.selected_triangles,
        peak_rss,
        s.device_bytes_max / double(1 << 20),
        double(s.degraded_frames),
        s.max_error_pixels,
    };
    return m;
}

StudyRunLog::StudyRunLog(const std::filesystem::path& dir, const StudySpec& spec, const std::vector<StudyPoint>& points)
    : file_(dir / "runs.csv")
{
    const std::string stamp = fmt::format("# tessera study {} {:016x}", spec.name, stableHash(spec.canonical));
    const auto& names = studyMetricNames();
    std::error_code ec;
    if (std::filesystem::exists(file_, ec)) {
        std::ifstream in(file_);
        std::string line;
        if (!std::getline(in, line) || line != stamp)
            failInput("{}: holds the runs of another study, or of another version of this one; remove it or choose another --out",
                      file_.string());
        std::getline(in, line);  // the header
        const size_t settings = splitCsv(kSettingsHeader).size();
        while (std::getline(in, line)) {
            std::vector<std::string> f = splitCsv(line);
            // A line cut short by an interrupted write is not a run: it is run again.
            if (f.size() != 4 + settings + names.size()) continue;
            StudyRun run;
            try {
                run.point = uint32_t(std::stoul(f[0]));
                run.repeat = uint32_t(std::stoul(f[1]));
                run.status = f[2];
                run.seconds = std::stod(f[3]);
                if (run.status == "ok")
                    for (size_t i = 0; i < names.size(); ++i) run.metrics.push_back(std::stod(f[4 + settings + i]));
            } catch (const std::exception&) {
                continue;
            }
            if (run.point >= points.size() || run.repeat >= spec.repeats) continue;
            done_[{run.point, run.repeat}] = true;
            runs_.push_back(std::move(run));
        }
        // Rewrite the file with the runs kept, so that a cut line does not stay in it.
        std::ofstream out(file_, std::ios::trunc);
        out << stamp << "\n" << "point,repeat,status,seconds," << kSettingsHeader;
        for (const std::string& n : names) out << ',' << n;
        out << '\n';
        out.flush();
        if (!out) failInput("{}: cannot be written", file_.string());
        std::vector<StudyRun> kept = std::move(runs_);
        runs_.clear();
        for (const StudyRun& run : kept) append(points[run.point], run);
        return;
    }
    std::ofstream out(file_);
    out << stamp << "\n" << "point,repeat,status,seconds," << kSettingsHeader;
    for (const std::string& n : names) out << ',' << n;
    out << '\n';
    out.flush();
    if (!out) failInput("{}: cannot be written", file_.string());
}

void StudyRunLog::append(const StudyPoint& point, const StudyRun& run)
{
    std::ofstream out(file_, std::ios::app);
    out << fmt::format("{},{},{},{:.3f},{}", run.point, run.repeat, csvField(run.status), run.seconds, settingsOf(point));
    for (size_t i = 0; i < studyMetricNames().size(); ++i) out << ',' << (i < run.metrics.size() ? fmt::format("{:.6g}", run.metrics[i]) : "");
    out << '\n';
    out.flush();
    if (!out) failInput("{}: cannot be written", file_.string());
    runs_.push_back(run);
    done_[{run.point, run.repeat}] = true;
}

std::string writeStudyResults(const std::filesystem::path& dir, const StudySpec& spec, const std::vector<StudyPoint>& points,
                              const std::vector<StudyRun>& runs)
{
    const auto& names = studyMetricNames();
    const size_t fps = 0;
    std::vector<std::vector<Spread>> spreads(points.size(), std::vector<Spread>(names.size()));
    std::vector<uint32_t> ok(points.size(), 0);
    std::vector<std::string> failure(points.size());
    for (size_t m = 0; m < names.size(); ++m)
        for (const StudyPoint& p : points) {
            std::vector<double> values;
            for (const StudyRun& r : runs) {
                if (r.point != p.index) continue;
                if (r.status == "ok") values.push_back(r.metrics[m]);
                else if (failure[p.index].empty()) failure[p.index] = r.status;
            }
            spreads[p.index][m] = spreadOf(values);
            ok[p.index] = uint32_t(values.size());
        }
    // Speed-up against the point with one worker and otherwise the same settings.
    const uint32_t cores = std::max(1u, std::thread::hardware_concurrency());
    auto sameButWorkers = [](const StudyPoint& a, const StudyPoint& b) {
        return a.screen == b.screen && a.budget == b.budget && a.strips == b.strips && a.balance == b.balance && a.lod == b.lod &&
               a.balancing == b.balancing && a.device_memory == b.device_memory && a.crowd == b.crowd;
    };
    std::vector<double> speedup(points.size(), 0.0);
    for (const StudyPoint& p : points)
        for (const StudyPoint& q : points)
            if (q.workers == 1 && sameButWorkers(p, q) && ok[q.index] && ok[p.index] && spreads[q.index][fps].median > 0.0)
                speedup[p.index] = spreads[p.index][fps].median / spreads[q.index][fps].median;

    std::ofstream csv(dir / "results.csv");
    csv << "point," << kSettingsHeader << ",runs,status";
    for (const std::string& n : names) csv << ',' << n << ',' << n << "_min," << n << "_max";
    csv << ",speedup,core_bound\n";
    for (const StudyPoint& p : points) {
        csv << fmt::format("{},{},{},{}", p.index, settingsOf(p), ok[p.index], ok[p.index] ? "ok" : csvField(failure[p.index]));
        for (size_t m = 0; m < names.size(); ++m) {
            const Spread& s = spreads[p.index][m];
            if (ok[p.index]) csv << fmt::format(",{:.6g},{:.6g},{:.6g}", s.median, s.low, s.high);
            else csv << ",,,";
        }
        csv << fmt::format(",{:.4g},{}\n", speedup[p.index], std::min(p.workers, cores));
    }
    csv.flush();
    if (!csv) failInput("{}: cannot be written", (dir / "results.csv").string());

    // tables.md: the settings that vary, then the breakdown as the dissertation's tables.
    struct Setting {
        const char* title;
        std::string (*of)(const StudyPoint&);
    };
    const Setting all_settings[] = {
        {"workers", [](const StudyPoint& p) { return std::to_string(p.workers); }},
        {"wall", [](const StudyPoint& p) { return p.wall; }},
        {"screen", [](const StudyPoint& p) { return p.screen; }},
        {"N", [](const StudyPoint& p) { return p.budget; }},
        {"strips", [](const StudyPoint& p) { return std::to_string(p.strips); }},
        {"balance", [](const StudyPoint& p) { return p.balance; }},
        {"LOD", [](const StudyPoint& p) { return std::string(p.lod ? "on" : "off"); }},
        {"balancing", [](const StudyPoint& p) { return std::string(p.balancing ? "on" : "off"); }},
        {"device memory", [](const StudyPoint& p) { return p.device_memory.empty() ? std::string("device") : p.device_memory; }},
        {"crowd", [](const StudyPoint& p) { return std::to_string(p.crowd); }},
    };
    // A setting varies when its axis has several values. The mode run and N also change with
    // "balancing" and "lod" (even, full) and the wall with "workers": those columns show only
    // when their own axes vary.
    const StudyGrid& g = spec.grid;
    const bool axis_varies[] = {g.workers.size() > 1, g.walls.size() > 1, g.screens.size() > 1, g.budgets.size() > 1,
                                g.strips.size() > 1, g.balances.size() > 1, g.lod.size() > 1, g.balancing.size() > 1,
                                g.device_memory.size() > 1, g.crowd.size() > 1};
    static_assert(std::size(axis_varies) == std::size(all_settings));
    std::vector<const Setting*> varying, fixed;
    for (size_t i = 0; i < std::size(all_settings); ++i) {
        const bool derived_wall = i == 1 && g.walls.empty() && g.workers.size() > 1;
        const bool no_crowd = std::string(all_settings[i].title) == "crowd" && g.crowd == std::vector<uint32_t>{0};
        if (!derived_wall && !no_crowd) (axis_varies[i] ? varying : fixed).push_back(&all_settings[i]);
    }
    if (varying.empty()) varying.push_back(&all_settings[0]);
    const bool workers_vary = std::any_of(varying.begin(), varying.end(), [](const Setting* s) { return std::string(s->title) == "workers"; });
    const char* components[] = {"lod_ms", "balance_ms", "out_of_core_ms", "reform_ms", "raster_ms", "exchange_ms", "sync_ms", "display_ms"};
    const char* titles[] = {"LOD", "balancer", "out-of-core", "reformation", "raster", "exchange", "sync", "display"};
    auto column = [&](const std::string& name) { return size_t(std::find(names.begin(), names.end(), name) - names.begin()); };

    std::string md = fmt::format("### {}\n\n", spec.name);
    if (!spec.description.empty()) md += spec.description + "\n\n";
    std::vector<std::string> same;
    for (const Setting* s : fixed) same.push_back(fmt::format("{} {}", s->title, s->of(points.front())));
    md += fmt::format("Scene {}; {}. Medians of {} run(s) a point (smallest and largest in brackets), {} frames a run, the first {} "
                      "left out; ms a frame, mean over the workers.\n\n",
                      spec.scene, fmt::join(same, ", "), spec.repeats, spec.frames, spec.skip_frames);
    std::string header = "|", rule = "|";
    for (const Setting* s : varying) {
        header += fmt::format(" {} |", s->title);
        rule += "---|";
    }
    header += " frames/s |";
    rule += "---:|";
    if (workers_vary) {
        header += " speed-up (cores allow) |";
        rule += "---:|";
    }
    for (const char* t : titles) {
        header += fmt::format(" {} |", t);
        rule += "---:|";
    }
    header += " frame | balance max/mean | exchange MB | upload MB |";
    rule += "---:|---:|---:|---:|";
    md += header + "\n" + rule + "\n";
    for (const StudyPoint& p : points) {
        std::string row = "|";
        for (const Setting* s : varying) row += fmt::format(" {} |", s->of(p));
        const auto& v = spreads[p.index];
        if (!ok[p.index]) {
            row += fmt::format(" — ({}) |", failure[p.index]);
            md += row + "\n";
            continue;
        }
        row += fmt::format(" {:.2f} ({:.2f}-{:.2f}) |", v[fps].median, v[fps].low, v[fps].high);
        if (workers_vary) row += speedup[p.index] > 0.0 ? fmt::format(" {:.2f} ({}) |", speedup[p.index], std::min(p.workers, cores)) : " — |";
        for (const char* c : components) row += fmt::format(" {:.2f} |", v[column(c)].median);
        row += fmt::format(" {:.1f} | {:.3f} | {:.3f} | {:.3f} |", v[column("frame_ms")].median, v[column("balance_mean")].median,
                           v[column("exchange_mb")].median, v[column("uploaded_mb")].median);
        md += row + "\n";
    }
    std::ofstream tables(dir / "tables.md");
    tables << md;
    tables.flush();
    if (!tables) failInput("{}: cannot be written", (dir / "tables.md").string());
    return md;
}

}  // namespace tessera
