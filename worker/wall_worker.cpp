#include "wall_worker.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "balance/balancer.h"
#include "scene/footprints.h"
#include "crowd/crowd_scene.h"
#include "crowd/crowd_segment.h"
#include "device.h"
#include "lod/lod_selection.h"
#include "renderer.h"
#include "scene/canvas.h"
#include "test_faults.h"
#include "tile_presenter.h"
#include "util/error.h"
#include "util/image.h"
#include "util/text.h"
#include "util/process_usage.h"
#include "util/thread_pool.h"
#include "util/time.h"
#include "wall/display_surface.h"
#include "wall/published_selection.h"
#include "region_outlines.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"
#include "wall/stats_overlay.h"
#include "wall/trace_segment.h"
#include "wall/wall_layout.h"

namespace tessera {

namespace {

using Clock = std::chrono::steady_clock;

// The run description, copied out of the control block and checked before anything trusts it.
RunDescription checkedDescription(WorkerLink& link, uint32_t rank)
{
    RunDescription run;
    std::memcpy(&run, &link.control().run, sizeof run);
    auto fail = [&](const std::string& why) { throw std::runtime_error(fmt::format("{}: {}", link.controlSource(), why)); };
    if (run.magic != kRunControlMagic || run.version != kRunControlVersion) fail("not a Tessera run control block of this version");
    if (run.workers == 0 || run.workers > kMaxWorkers) fail(fmt::format("{} workers", run.workers));
    if (rank >= run.workers) fail(fmt::format("rank {} of {} workers", rank, run.workers));
    if (uint64_t(run.rows) * run.columns != run.workers) fail(fmt::format("a {}x{} wall for {} workers", run.rows, run.columns, run.workers));
    if (run.tile_width == 0 || run.tile_height == 0 || run.tile_width > 65536 || run.tile_height > 65536 ||
        run.bezel_x > 65536 || run.bezel_y > 65536)
        fail(fmt::format("tiles of {}x{} with bezels of {}x{}", run.tile_width, run.tile_height, run.bezel_x, run.bezel_y));
    if (run.display_mode > uint32_t(DisplayMode::X11)) fail(fmt::format("display mode {}", run.display_mode));
    if (run.balance_mode > uint32_t(BalanceMode::Lookahead)) fail(fmt::format("balance mode {}", run.balance_mode));
    if (run.timeout_ms <= 0) fail("a timeout of 0");
    if (run.overlay > 1) fail(fmt::format("overlay {}", run.overlay));
    terminatedText(run.trace_segment, "trace segment");
    terminatedText(run.crowd_segment, "crowd segment");
    if (!(run.max_error_pixels >= 0.0 && std::isfinite(run.max_error_pixels))) fail(fmt::format("an error limit of {}", run.max_error_pixels));
    for (uint32_t t = 0; t < run.workers; ++t) terminatedText(run.windows[t].display, "display");
    return run;
}

// The published state, checked against the run before use.
void checkState(const PublishedState& state, const RunDescription& run)
{
    auto fail = [](const std::string& why) { throw std::runtime_error("published state: " + why); };
    const Membership& m = state.membership;
    if (m.ranks != run.workers) fail(fmt::format("a membership of {} ranks for {} workers", m.ranks, run.workers));
    if (m.live == 0 || (run.workers < 64 && (m.live >> run.workers) != 0)) fail("live workers outside the wall");
    for (uint32_t t = 0; t < run.workers; ++t) {
        if (!m.isLive(state.tile_owner[t])) fail(fmt::format("tile {} shown by worker {}, which is not live", t, state.tile_owner[t]));
        if (state.display_parity[t] > 1) fail(fmt::format("tile {} in display buffer {}", t, state.display_parity[t]));
    }
}

std::unique_ptr<CrowdScene> crowdSceneOf(std::span<const std::byte> block, const MappedScene& scene)
{
    if (block.empty()) return nullptr;
    MappedCrowd crowd = readCrowdSegment(block.data(), block.size(), scene.view.meshes);
    return std::make_unique<CrowdScene>(scene.view, crowd.spec, crowd.assets);
}

class WallWorker {
public:
    WallWorker(WorkerLink& link, uint32_t rank, uint32_t incarnation)
        : link_(link),
          rank_(rank),
          incarnation_(incarnation),
          run_(checkedDescription(link, rank)),
          control_(&link.control()),
          report_(attachReport()),
          layout_(wallOf(run_)),
          canvas_(canvasFor(layout_.screenWidth(), layout_.screenHeight())),
          scene_(readSceneSegment(link.sceneBlock().data(), link.sceneBlock().size())),
          crowd_scene_(crowdSceneOf(link.crowdBlock(), scene_)),
          selection_(link.selectionBlock().data(), link.selectionBlock().size(), view().objects.size()),
          display_(link.displayBlock().data(), link.displayBlock().size(), run_.workers, run_.tile_width, run_.tile_height),
          pool_(std::max(1u, std::min(run_.balance_threads, 256u)))
    {
        if (!link.traceBlock().empty()) {
            TraceSegment traces(link.traceBlock().data(), link.traceBlock().size(), run_.workers);
            trace_ = TraceRecorder(traces, rank, incarnation);
        }
        report_.pid = uint32_t(getpid());
    }

    WorkerReport& report() { return report_; }
    // The scene it draws: the scene segment's, with the crowd placed after it when there is one.
    const SceneView& view() const { return crowd_scene_ ? crowd_scene_->view() : scene_.view; }
    void run()
    {
        uint32_t device = run_.device_index[rank_];
        if (device == UINT32_MAX) device = rank_ % uint32_t(std::max<size_t>(1, listDevices().size()));
        const bool windows = DisplayMode(run_.display_mode) == DisplayMode::X11;
        Renderer renderer(RendererOptions{device, run_.validation != 0, run_.device_memory, windows, run_.triangle_budget});
        link_.beat();  // each step of the start says "still running" to the coordinator
        copyText(report_.device_name, renderer.deviceName());
        renderer.setScene(view());
        if (crowd_scene_) renderer.setCrowd(crowd_scene_->assets(), crowd_scene_->poseFirst());
        // The selection's per-object arrays, touched now: at millions of objects their first
        // page faults would otherwise cost the first frame a few hundred milliseconds.
        lod_.vertices.assign(view().objects.size(), 0);
        lod_.triangles.assign(view().objects.size(), 0);
        if (windows) presenter_ = std::make_unique<TilePresenter>(renderer, layout_, rank_);
        // The windows go before the device they present with, on every way out.
        struct ClosesWindows {
            std::unique_ptr<TilePresenter>& presenter;
            ~ClosesWindows() { presenter.reset(); }
        } closes_windows{presenter_};
        spdlog::info("{} objects on {} with at most {:.1f} MiB of device memory; tile {}x{} at {},{}",
                     view().objects.size(), renderer.deviceName(), double(renderer.memoryBudget()) / (1 << 20),
                     layout_.tile_width, layout_.tile_height, layout_.tile(rank_).x, layout_.tile(rank_).y);
        link_.beat();
        warmUp(renderer);
        link_.beat();
        // release: pairs with the coordinator's acquire when it looks for workers to admit.
        report_.state.store(uint32_t(WorkerState::Ready), std::memory_order_release);

        uint64_t sequence = 0;
        bool member = false;
        for (;;) {
            PublishedState state = link_.nextState(sequence);
            checkState(state, run_);
            bool listed = state.membership.isLive(rank_) && state.membership.incarnation[rank_] == incarnation_;
            if (state.stop) break;
            if (!listed) {
                // Declared dead (and replaced, or given up on): step aside without touching
                // anything the members read. Not admitted yet: wait for the next decision.
                if (member) throw Fenced(fmt::format("declared dead in epoch {}; stepping aside", state.membership.epoch));
                continue;
            }
            member = true;
            try {
                if (state.membership.epoch != joined_epoch_) join(state);
                renderFrame(renderer, state);
            } catch (const MembershipChanged& e) {
                spdlog::debug("frame {} abandoned: {}", state.frame, e.what());
            }
            if (renderer.validationMessages() > 0)
                throw FatalError(fmt::format("{} Vulkan validation message(s) reported", renderer.validationMessages()));
        }
        report_.state.store(uint32_t(WorkerState::Done), std::memory_order_release);
    }

    class Fenced : public std::runtime_error {
    public:
        using std::runtime_error::runtime_error;
    };
    class FatalError : public std::runtime_error {
    public:
        using std::runtime_error::runtime_error;
    };

private:
    WorkerReport& attachReport()
    {
        WorkerReport& r = control_->reports[rank_][incarnation_ % 2];
        if (r.magic != kWorkerReportMagic || r.rank != rank_ || r.incarnation != incarnation_)
            throw std::runtime_error(fmt::format("worker {}: its report slot was not prepared for incarnation {}", rank_, incarnation_));
        return r;
    }

    // Before reporting ready, one frame of its own tile at the current camera, so that the
    // device compiles its pipelines and holds its tile's geometry before it joins the others.
    void warmUp(Renderer& renderer)
    {
        uint64_t sequence = 0;
        PublishedState state{};
        if (!link_.currentState(state, sequence)) return;  // nothing published yet: the run is starting
        PixelRect tile = layout_.tile(rank_);
        if (crowd_scene_) crowd_scene_->place(state.frame);
        selectLod(view(), state.camera, canvas_.width, canvas_.height, run_.triangle_budget, pool_, lod_, run_.max_error_pixels, beat_);
        if (renderer.fits(lod_, canvas_, tile)) renderer.render(state.camera, canvas_, tile, &lod_, region_pixels_);
    }

    // A new epoch: the tree for the live workers, the tiles this worker shows, fresh rings.
    void join(const PublishedState& state)
    {
        const Membership& m = state.membership;
        link_.transport().join(m);
        BalanceSettings settings{BalanceMode(run_.balance_mode), run_.strip_count, run_.time_damping};
        // The whole wall: the wall's own tree, leaf = rank. Fewer workers: the squarest tree of
        // them over the same screen, leaves in rank order.
        TreeShape shape = m.liveCount() == run_.workers ? layout_.shape() : squarestShape(m.liveCount());
        balancer_.emplace(shape, canvas_.width, canvas_.height, settings, pool_);
        owned_tiles_.clear();
        for (uint32_t t = 0; t < run_.workers; ++t)
            if (state.tile_owner[t] == rank_) owned_tiles_.push_back(t);
        tile_rects_.clear();
        tile_images_.resize(owned_tiles_.size());
        tile_pointers_.clear();
        for (size_t i = 0; i < owned_tiles_.size(); ++i) {
            tile_rects_.push_back(layout_.tile(owned_tiles_[i]));
            tile_images_[i] = ImageRgba8(layout_.tile_width, layout_.tile_height);
            tile_pointers_.push_back(&tile_images_[i]);
        }
        covered_.assign(owned_tiles_.size(), 0);
        if (presenter_) presenter_->show(owned_tiles_);
        joined_epoch_ = m.epoch;
        last_display_sync_ms_ = 0.0;
        if (m.epoch > 0)
            spdlog::info("epoch {}: {} live worker(s); showing tile(s) {}", m.epoch, m.liveCount(), fmt::join(owned_tiles_, ","));
    }

    const FrameReport* peerReport(const Membership& m, uint32_t rank, uint64_t frame) const
    {
        const WorkerReport& r = control_->reports[rank][m.slotOf(rank)];
        const FrameReport& f = r.frames[frame % 2];
        if (r.magic != kWorkerReportMagic || r.incarnation != m.incarnation[rank] || f.frame != frame || f.epoch != m.epoch)
            return nullptr;
        return &f;
    }

    void renderFrame(Renderer& renderer, const PublishedState& state)
    {
        const Membership& m = state.membership;
        const uint64_t f = state.frame;
        WorkerFrameStats stats;
        stats.frame = f;
        stats.epoch = m.epoch;
        stats.live_workers = m.liveCount();
        stats.tiles_shown = uint32_t(owned_tiles_.size());
        injectTestFault(rank_, incarnation_, f);
        // The frame's steps on the trace's timeline, when this frame is traced.
        const bool traced = state.trace != 0 && trace_.enabled();
        int64_t mark = steadyNs();
        const int64_t frame_begin = mark;
        auto traceStep = [&](TraceStep what) {
            int64_t now = steadyNs();
            if (traced) trace_.record(what, TraceTrack::FrameLoop, f, mark, now);
            mark = now;
        };

        auto step = Clock::now();
        link_.transport().barrier(SyncPoint::Camera, f);
        stats.camera_sync_ms = msSince(step);
        traceStep(TraceStep::CameraSync);

        step = Clock::now();
        if (crowd_scene_) crowd_scene_->place(f);  // the instances the coordinator selected frame f's LODs for
        selection_.read(f, view(), canvas_.width, canvas_.height, lod_);
        stats.lod_ms = msSince(step);
        link_.beat();
        traceStep(TraceStep::Lod);
        step = Clock::now();
        // Last frame's render times, leaf by leaf (time mode); 0 where a worker has none.
        last_render_ms_.assign(m.liveCount(), 0.0);
        for (uint32_t leaf = 0; leaf < m.liveCount(); ++leaf)
            if (const FrameReport* r = f > 0 ? peerReport(m, m.liveRank(leaf), f - 1) : nullptr) last_render_ms_[leaf] = r->render_ms;
        PixelRect region = balancer_->regionOf(m.liveIndex(rank_), guardedFootprints(), last_render_ms_);
        stats.balance_ms = msSince(step);
        traceStep(TraceStep::Balance);
        stats.region = region;
        stats.balancer_triangles = balancer_->lastStats().triangles;

        step = Clock::now();
        if (!renderer.fits(lod_, canvas_, region)) {
            degradeToFit(renderer, state.camera, region, f);
            stats.degraded = 1;
        }
        stats.lod_ms += msSince(step);
        // Checking the selection against device memory (and lowering N to fit) is LOD selection too.
        traceStep(TraceStep::LodFit);
        mark = steadyNs();
        stats.lod_budget = lod_.budget;
        stats.selection_hash = selectionHash(lod_);
        stats.selected_triangles = lod_.selected_triangles;
        stats.drawn_proxies = lod_.drawn_proxies;
        stats.max_error_pixels = lod_.max_error_pixels;
        stats.mean_error_pixels = lod_.mean_error_pixels;

        link_.beat();
        renderer.render(state.camera, canvas_, region, &lod_, region_pixels_);
        link_.beat();
        const RenderStats& rs = renderer.lastStats();
        if (traced) traceRender(rs, f);
        mark = steadyNs();
        stats.render_ms = rs.frame_ms;
        stats.cull_ms = rs.cull_ms;
        stats.upload_ms = rs.upload_ms;
        stats.reform_ms = rs.reform_ms;
        stats.skin_ms = rs.skin_ms;
        stats.gpu_ms = rs.gpu_ms;
        stats.objects_submitted = rs.objects_drawn;
        stats.triangles_submitted = rs.triangles_drawn;
        stats.resident_bytes = rs.resident_bytes;
        stats.uploaded_bytes = rs.uploaded_bytes;
        stats.selection_bytes = rs.selection_bytes;
        stats.device_bytes = renderer.allocatedBytes();

        // The region is written before the render barrier: peers draw outlines with it after.
        FrameReport& out = report_.frames[f % 2];
        out.frame = f;
        out.epoch = m.epoch;
        out.render_ms = rs.frame_ms;
        out.previous_display_sync_ms = last_display_sync_ms_;
        out.stats = stats;

        step = Clock::now();
        link_.transport().barrier(SyncPoint::Render, f);
        link_.shareReports(m, f);
        stats.render_sync_ms = msSince(step);
        traceStep(TraceStep::RenderSync);

        step = Clock::now();
        link_.beat();
        exchange(m, state, f, region, stats);
        stats.exchange_ms = msSince(step);
        traceStep(TraceStep::Exchange);

        step = Clock::now();
        display(state, m, f, stats);
        stats.display_ms = msSince(step);
        traceStep(TraceStep::Display);

        // The process's use over one whole frame cycle, from this point of the frame before.
        const ProcessUsage usage = usage_probe_.sample();
        stats.cpu_user_ms = usage.user_ms - last_usage_.user_ms;
        stats.cpu_system_ms = usage.system_ms - last_usage_.system_ms;
        stats.rss_bytes = usage.resident_bytes;
        stats.peak_rss_bytes = usage.peak_resident_bytes;
        last_usage_ = usage;

        out.stats = stats;
        link_.frameShown(state, owned_tiles_);
        step = Clock::now();
        try {
            link_.transport().barrier(SyncPoint::Display, f);
        } catch (const MembershipChanged&) {
            // Arrived, then the membership moved on: the frame may be complete everywhere
            // already, and if it is shown again it is the same frame. Show it.
            if (presenter_) presenter_->present();
            throw;
        }
        last_display_sync_ms_ = msSince(step);
        traceStep(TraceStep::DisplaySync);
        if (traced) trace_.record(TraceStep::Frame, TraceTrack::FrameLoop, f, frame_begin, mark);
        if (presenter_) presenter_->present();
        stats.display_sync_ms = last_display_sync_ms_;
        last_stats_ = stats;
    }

    // The render step and its parts on the frame loop's track, the device's work on its own.
    void traceRender(const RenderStats& rs, uint64_t f)
    {
        trace_.record(TraceStep::Render, TraceTrack::FrameLoop, f, rs.begin_ns, rs.end_ns);
        trace_.record(TraceStep::Cull, TraceTrack::FrameLoop, f, rs.begin_ns, rs.upload_begin_ns);
        trace_.record(TraceStep::Upload, TraceTrack::FrameLoop, f, rs.upload_begin_ns, rs.draw_begin_ns);
        trace_.record(TraceStep::Draw, TraceTrack::FrameLoop, f, rs.draw_begin_ns, rs.end_ns);
        if (!rs.device_timed) return;  // a queue without timestamps: no device track
        const int64_t reform_end = rs.device_begin_ns + int64_t(rs.reform_ms * 1e6);
        const int64_t device_end = rs.device_begin_ns + int64_t(rs.gpu_ms * 1e6);
        trace_.record(TraceStep::DeviceFrame, TraceTrack::Device, f, rs.device_begin_ns, device_end);
        trace_.record(TraceStep::DeviceReform, TraceTrack::Device, f, rs.device_begin_ns, reform_end);
        trace_.record(TraceStep::DeviceRaster, TraceTrack::Device, f, reform_end, device_end);
    }

    void exchange(const Membership& m, const PublishedState& state, uint64_t f, const PixelRect& region, WorkerFrameStats& stats)
    {
        // To every other live worker: the region's part of each tile it shows.
        outgoing_.clear();
        outgoing_rects_.assign(run_.workers, {});
        std::fill(covered_.begin(), covered_.end(), 0);
        for (uint32_t t = 0; t < run_.workers; ++t) {
            PixelRect piece = intersect(region, layout_.tile(t));
            if (piece.empty()) continue;
            uint32_t owner = state.tile_owner[t];
            if (owner != rank_) {
                outgoing_rects_[owner].push_back(piece);
                continue;
            }
            size_t i = size_t(std::find(owned_tiles_.begin(), owned_tiles_.end(), t) - owned_tiles_.begin());
            pastePiece(region_pixels_, region, piece, tile_images_[i], tile_rects_[i]);
            covered_[i] += piece.area();
        }
        for (uint32_t p = 0; p < run_.workers; ++p)
            if (p != rank_ && m.isLive(p)) outgoing_.push_back({p, outgoing_rects_[p]});
        ExchangeStats moved = link_.transport().exchange(f, outgoing_, region_pixels_, region,
                                                  TileTargets{tile_rects_, tile_pointers_, covered_});
        stats.bytes_sent = moved.bytes_sent;
        stats.bytes_received = moved.bytes_received;
        stats.bytes_sent_between_nodes = moved.bytes_sent_between_nodes;
        // The regions tile the screen, so the pieces must cover each tile exactly once.
        for (size_t i = 0; i < owned_tiles_.size(); ++i)
            if (covered_[i] != tile_rects_[i].area())
                throw std::runtime_error(fmt::format("frame {}: the pieces cover {} of tile {}'s {} pixels", f, covered_[i],
                                                     owned_tiles_[i], tile_rects_[i].area()));
    }

    static void pastePiece(const ImageRgba8& source, const PixelRect& source_rect, const PixelRect& piece, ImageRgba8& tile,
                           const PixelRect& tile_rect)
    {
        for (uint32_t y = 0; y < piece.height; ++y)
            std::memcpy(tile.row(piece.y - tile_rect.y + y) + size_t(piece.x - tile_rect.x) * 4,
                        source.row(piece.y - source_rect.y + y) + size_t(piece.x - source_rect.x) * 4, size_t(piece.width) * 4);
    }

    // The renderer draws every object within mayCover's guard band of its region, so the
    // balancer weighs each footprint grown by that band: it balances what is drawn.
    std::span<const ObjectFootprint> guardedFootprints()
    {
        const float w = float(canvas_.width), h = float(canvas_.height), g = kCoverGuardPixels;
        guarded_.resize(lod_.footprints.size());
        for (size_t i = 0; i < guarded_.size(); ++i) {
            ObjectFootprint f = lod_.footprints[i];
            f.x0 = std::max(f.x0 - g, 0.0f);
            f.y0 = std::max(f.y0 - g, 0.0f);
            f.x1 = std::min(f.x1 + g, w);
            f.y1 = std::min(f.y1 + g, h);
            guarded_[i] = f;
        }
        return guarded_;
    }

    // The region's selection does not fit the device memory budget: lower N (by bisection) to
    // the largest that fits. The region stays what the balancer gave.
    void degradeToFit(Renderer& renderer, const Camera& camera, const PixelRect& region, uint64_t frame)
    {
        uint64_t asked = lod_.budget, too_many = std::min(lod_.budget, lod_.selected_triangles), fitting = 0;
        while (too_many - fitting > std::max<uint64_t>(1, too_many / 64)) {
            uint64_t mid = fitting + (too_many - fitting) / 2;
            selectLod(view(), camera, canvas_.width, canvas_.height, mid, pool_, lod_, run_.max_error_pixels, beat_);
            (renderer.fits(lod_, canvas_, region) ? fitting : too_many) = mid;
            link_.beat();
        }
        selectLod(view(), camera, canvas_.width, canvas_.height, std::max<uint64_t>(fitting, 1), pool_, lod_,
                  run_.max_error_pixels, beat_);
        if (!renderer.fits(lod_, canvas_, region))
            failInput("--device-memory {:.1f} MiB cannot hold even the coarsest LODs of the region", double(renderer.memoryBudget()) / (1 << 20));
        auto log_level = degraded_frames_++ == 0 ? spdlog::level::warn : spdlog::level::debug;
        spdlog::log(log_level, "frame {}: the selection of {} triangles does not fit the {:.1f} MiB device memory budget; "
                               "lowered to {} triangles",
                    frame, asked == kFullDetail ? std::string("full") : std::to_string(asked),
                    double(renderer.memoryBudget()) / (1 << 20), lod_.selected_triangles);
    }

    // Shows the tiles: into their display buffers (the coordinator saves the wall from them)
    // and, in window mode, into their windows' next images (presented after the display barrier).
    void display(const PublishedState& state, const Membership& m, uint64_t f, const WorkerFrameStats& stats)
    {
        std::vector<PixelRect> regions;
        if (run_.region_outlines)
            for (uint32_t r = 0; r < run_.workers; ++r)
                if (const FrameReport* report = m.isLive(r) ? peerReport(m, r, f) : nullptr) regions.push_back(report->stats.region);
        const size_t row_bytes = display_.rowBytes();
        for (size_t i = 0; i < owned_tiles_.size(); ++i) {
            const uint32_t t = owned_tiles_[i];
            const ImageRgba8* shown = &tile_images_[i];
            if (run_.region_outlines || run_.overlay) {
                outlined_ = tile_images_[i];
                if (run_.region_outlines) drawRegionOutlines(outlined_, tile_rects_[i], regions);
                if (run_.overlay)
                    drawStatsOverlay(outlined_, rank_, report_.device_name, stats, f > 0 && last_stats_.frame == f - 1 ? &last_stats_ : nullptr);
                shown = &outlined_;
            }
            uint8_t* buffer = display_.buffer(t, state.display_parity[t]);
            for (uint32_t y = 0; y < layout_.tile_height; ++y) {
                // The fence, row by row: once the epoch moved on, this tile may belong to
                // someone else's buffer now; a worker that was stopped mid-frame writes at
                // most the row it was copying.
                if (control_->published.epoch.load(std::memory_order_acquire) != m.epoch)
                    throw MembershipChanged(fmt::format("the epoch moved on while tile {} was shown", t));
                std::memcpy(buffer + y * row_bytes, shown->row(y), row_bytes);
            }
            if (presenter_) presenter_->stage(t, *shown);
        }
    }

    WorkerLink& link_;
    uint32_t rank_;
    uint32_t incarnation_;
    RunDescription run_;
    std::function<void()> beat_ = [this] { link_.beat(); };  // between long steps' passes
    RunControl* control_;
    WorkerReport& report_;
    WallLayout layout_;
    Canvas canvas_;
    MappedScene scene_;
    std::unique_ptr<CrowdScene> crowd_scene_;  // the scene with its crowd placed, when there is one
    PublishedSelection selection_;  // the coordinator's LOD selection of each frame
    DisplaySurface display_;
    ThreadPool pool_;
    std::unique_ptr<TilePresenter> presenter_;
    TraceRecorder trace_;  // records nothing when the run is not traced
    UsageProbe usage_probe_;
    ProcessUsage last_usage_ = usage_probe_.sample();
    WorkerFrameStats last_stats_{.frame = UINT64_MAX};  // the last frame completed, for the overlay
    std::optional<Balancer> balancer_;
    uint64_t joined_epoch_ = UINT64_MAX;
    LodSelection lod_;
    uint64_t degraded_frames_ = 0;
    double last_display_sync_ms_ = 0.0;
    ImageRgba8 region_pixels_;
    ImageRgba8 outlined_;
    std::vector<double> last_render_ms_;
    std::vector<ObjectFootprint> guarded_;  // the selection's footprints as the renderer culls them
    std::vector<uint32_t> owned_tiles_;
    std::vector<PixelRect> tile_rects_;
    std::vector<ImageRgba8> tile_images_;
    std::vector<ImageRgba8*> tile_pointers_;
    std::vector<uint64_t> covered_;
    std::vector<PiecesTo> outgoing_;
    std::vector<std::vector<PixelRect>> outgoing_rects_;
};

}  // namespace

int runWallWorker(WorkerLink& link, uint32_t rank, uint32_t incarnation)
{
    std::optional<WallWorker> worker;
    auto fail = [&](const std::exception& e, int code) {
        spdlog::error("{}", e.what());
        if (worker) {
            copyText(worker->report().message, e.what());
            worker->report().state.store(uint32_t(WorkerState::Failed), std::memory_order_release);
        }
        return code;
    };
    try {
        worker.emplace(link, rank, incarnation);
        worker->run();
        return kWorkerExitOk;
    } catch (const WallWorker::Fenced& e) {
        spdlog::warn("{}", e.what());
        return kWorkerExitFenced;
    } catch (const SyncError& e) {
        // Someone else failed first (or the run was interrupted): the coordinator reports
        // that. A wait that timed out on its own is this worker's failure to report.
        if (!link.aborted()) return fail(e, kWorkerExitFailed);
        spdlog::debug("stopping: {}", e.what());
        return kWorkerExitAborted;
    } catch (const InputError& e) {
        return fail(e, kWorkerExitBadInput);
    } catch (const DeviceError& e) {
        return fail(e, kWorkerExitDevice);
    } catch (const WallWorker::FatalError& e) {
        return fail(e, kWorkerExitFatal);
    } catch (const std::exception& e) {
        return fail(e, kWorkerExitFailed);
    }
}

}  // namespace tessera
