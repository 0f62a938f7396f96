#include "wall_worker.h"

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "balance/balancer.h"
#include "balance/footprints.h"
#include "wall/wall_layout.h"
#include "lod/lod_selection.h"
#include "device.h"
#include "renderer.h"
#include "transport/shared_segment.h"
#include "transport/shm_transport.h"
#include "util/error.h"
#include "util/image.h"
#include "util/thread_pool.h"
#include "wall/region_outlines.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"

namespace tessera {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

// Copies `fields` (at most N-1 characters) into a fixed char array, always terminated.
template <size_t N>
void copyText(char (&to)[N], const std::string& from)
{
    size_t n = std::min(from.size(), N - 1);
    std::memcpy(to, from.data(), n);
    to[n] = '\0';
}

class WallWorker {
public:
    WallWorker(const std::string& control_segment, uint32_t rank, uint32_t coordinator_pid)
        : rank_(rank),
          coordinator_pid_(coordinator_pid),
          control_segment_(SharedSegment::open(control_segment, SharedSegment::Access::ReadWrite)),
          control_(attachControl(control_segment_)),
          layout_{control_->rows, control_->columns, control_->tile_width, control_->tile_height},
          scene_segment_(SharedSegment::open(control_->scene_segment, SharedSegment::Access::ReadOnly)),
          scene_(readSceneSegment(scene_segment_.data(), scene_segment_.size())),
          exchange_segment_(SharedSegment::open(control_->exchange_segment, SharedSegment::Access::ReadWrite)),
          transport_(exchange_segment_.data(), exchange_segment_.size(), rank, [this] { checkCoordinator(); }),
          pool_(std::max(1u, control_->balance_threads)),
          balancer_(layout_.shape(), layout_.screenWidth(), layout_.screenHeight(), BalanceSettings{BalanceMode(control_->balance_mode), control_->strip_count, control_->time_damping}, pool_),
          tile_rect_(layout_.tile(rank)),
          tile_(tile_rect_.width, tile_rect_.height)
    {
    }

    WorkerStatus& status() { return control_->status[rank_]; }
    bool aborted() const { return transport_.aborted(); }

    void run()
    {
        uint32_t device = control_->device_index[rank_];
        if (device == UINT32_MAX) device = rank_ % uint32_t(std::max<size_t>(1, listDevices().size()));
        Renderer renderer(RendererOptions{device, control_->validation != 0, control_->device_memory});
        copyText(status().device_name, renderer.deviceName());
        renderer.setScene(scene_.view);
        spdlog::info("{} objects on {} with a {:.1f} MiB device memory budget; tile {}x{} at {},{}",
                     scene_.view.objects.size(), renderer.deviceName(), double(renderer.memoryBudget()) / (1 << 20),
                     tile_rect_.width, tile_rect_.height, tile_rect_.x, tile_rect_.y);
        status().state.store(uint32_t(WorkerState::Ready), std::memory_order_release);

        for (;;) {
            WorkerFrameStats stats;
            auto step = Clock::now();
            transport_.barrier(SyncPoint::Camera);
            stats.camera_sync_ms = msSince(step);
            const FrameCommand command = control_->command;
            if (command.stop) break;
            renderFrame(renderer, command, stats);
            if (renderer.validationMessages() > 0)
                throw std::runtime_error(fmt::format("{} Vulkan validation message(s) reported", renderer.validationMessages()));
        }
        status().state.store(uint32_t(WorkerState::Done), std::memory_order_release);
    }

private:
    static RunControl* attachControl(SharedSegment& segment)
    {
        auto* control = static_cast<RunControl*>(segment.data());
        if (segment.size() < sizeof(RunControl) || control->magic != kRunControlMagic || control->version != kRunControlVersion)
            throw std::runtime_error(fmt::format("{}: not a Tessera run control block of this version", segment.name()));
        if (control->workers == 0 || control->workers > kMaxWorkers ||
            control->display_offset + control->display_bytes > segment.size())
            throw std::runtime_error(fmt::format("{}: inconsistent run control block", segment.name()));
        return control;
    }

    // A worker whose coordinator is gone must not wait for it (PR_SET_PDEATHSIG covers most
    // cases; this covers a coordinator that died before the worker set it).
    void checkCoordinator() const
    {
        if (uint32_t(getppid()) != coordinator_pid_) throw std::runtime_error("the coordinator has exited");
    }

    void renderFrame(Renderer& renderer, const FrameCommand& command, WorkerFrameStats& stats)
    {
        const uint64_t f = command.frame;
        const uint32_t screen_w = layout_.screenWidth(), screen_h = layout_.screenHeight();
        const uint32_t workers = control_->workers;
        stats.frame = f;

        auto step = Clock::now();
        const uint64_t budget = control_->triangle_budget;
        selectLod(scene_.view, command.camera, screen_w, screen_h, budget, pool_, lod_);
        stats.lod_ms = msSince(step);
        step = Clock::now();
        PixelRect region = balancer_.regionOf(rank_, lod_.footprints, std::span<const double>(control_->last_render_ms, workers));
        stats.balance_ms = msSince(step);
        stats.region = region;
        stats.balancer_triangles = balancer_.lastStats().triangles;
        control_->regions[f % 2][rank_] = region;

        step = Clock::now();
        if (!renderer.fits(lod_, screen_w, screen_h, region)) {
            degradeToFit(renderer, command, region, f);
            stats.degraded = 1;
        }
        stats.lod_ms += msSince(step);
        stats.lod_budget = lod_.budget;
        stats.selection_hash = selectionHash(lod_);
        stats.selected_triangles = lod_.selected_triangles;

        ImageRgba8 pixels = renderer.render(command.camera, screen_w, screen_h, region, &lod_);
        const RenderStats& rs = renderer.lastStats();
        stats.render_ms = rs.frame_ms;
        stats.upload_ms = rs.upload_ms;
        stats.reform_ms = rs.reform_ms;
        stats.gpu_ms = rs.gpu_ms;
        stats.objects_submitted = rs.objects_drawn;
        stats.triangles_submitted = rs.triangles_drawn;
        stats.resident_bytes = rs.resident_bytes;
        stats.uploaded_bytes = rs.uploaded_bytes;
        stats.selection_bytes = rs.selection_bytes;
        stats.device_bytes = renderer.allocatedBytes();

        step = Clock::now();
        uint64_t own_area = 0;
        for (uint32_t j = 0; j < workers; ++j) {
            PixelRect piece = intersect(region, layout_.tile(j));
            if (j == rank_) {
                if (!piece.empty()) pastePiece(pixels, region, piece);
                own_area = piece.area();
            } else {
                transport_.sendPiece(j, f, piece, pixels, region);
                stats.bytes_sent += piece.area() * 4;
            }
        }
        stats.send_ms = msSince(step);

        step = Clock::now();
        transport_.barrier(SyncPoint::Render);
        stats.render_sync_ms = msSince(step);
        // This frame's time feeds the next frame's time-based balancing; everyone has read
        // the previous value, since all passed the render barrier after balancing.
        control_->last_render_ms[rank_] = rs.frame_ms;

        step = Clock::now();
        uint64_t area = own_area;
        for (uint32_t i = 0; i < workers; ++i) {
            if (i == rank_) continue;
            PixelRect piece = transport_.receivePiece(i, f, tile_, tile_rect_);
            stats.bytes_received += piece.area() * 4;
            area += piece.area();
        }
        stats.receive_ms = msSince(step);
        // The regions tile the screen, so the pieces must cover the tile exactly once.
        if (area != tile_rect_.area())
            throw std::runtime_error(fmt::format("frame {}: the pieces cover {} of the tile's {} pixels", f, area, tile_rect_.area()));

        step = Clock::now();
        display(command, std::span<const PixelRect>(control_->regions[f % 2], workers));
        stats.display_ms = msSince(step);

        control_->stats[f % 2][rank_] = stats;
        step = Clock::now();
        transport_.barrier(SyncPoint::Display);
        control_->stats[f % 2][rank_].display_sync_ms = msSince(step);
    }

    // The region's selection does not fit the device memory budget: lower N (by bisection) to
    // the largest that fits. The region stays what the balancer gave.
    void degradeToFit(Renderer& renderer, const FrameCommand& command, const PixelRect& region, uint64_t frame)
    {
        const uint32_t screen_w = layout_.screenWidth(), screen_h = layout_.screenHeight();
        uint64_t asked = lod_.budget, too_many = std::min(lod_.budget, lod_.selected_triangles), fitting = 0;
        while (too_many - fitting > std::max<uint64_t>(1, too_many / 64)) {
            uint64_t mid = fitting + (too_many - fitting) / 2;
            selectLod(scene_.view, command.camera, screen_w, screen_h, mid, pool_, lod_);
            (renderer.fits(lod_, screen_w, screen_h, region) ? fitting : too_many) = mid;
        }
        selectLod(scene_.view, command.camera, screen_w, screen_h, std::max<uint64_t>(fitting, 1), pool_, lod_);
        if (!renderer.fits(lod_, screen_w, screen_h, region))
            failInput("--device-memory {:.1f} MiB cannot hold even the coarsest LODs of the region", double(renderer.memoryBudget()) / (1 << 20));
        auto log_level = degraded_frames_++ == 0 ? spdlog::level::warn : spdlog::level::debug;
        spdlog::log(log_level, "frame {}: the selection of {} triangles does not fit the {:.1f} MiB device memory budget; "
                               "lowered to {} triangles",
                    frame, asked == kFullDetail ? std::string("full") : std::to_string(asked),
                    double(renderer.memoryBudget()) / (1 << 20), lod_.selected_triangles);
    }

    void pastePiece(const ImageRgba8& source, const PixelRect& source_rect, const PixelRect& piece)
    {
        for (uint32_t y = 0; y < piece.height; ++y)
            std::memcpy(tile_.row(piece.y - tile_rect_.y + y) + size_t(piece.x - tile_rect_.x) * 4,
                        source.row(piece.y - source_rect.y + y) + size_t(piece.x - source_rect.x) * 4, size_t(piece.width) * 4);
    }

    // Shows the tile: into the wall's display surface (the coordinator writes the wall PNG
    // from it) and, for saved frames, as tile-J-FRAME.png.
    void display(const FrameCommand& command, std::span<const PixelRect> regions)
    {
        const ImageRgba8* shown = &tile_;
        ImageRgba8 outlined;
        if (control_->region_outlines) {
            outlined = tile_;
            drawRegionOutlines(outlined, tile_rect_, regions);
            shown = &outlined;
        }
        auto* surface = reinterpret_cast<uint8_t*>(control_segment_.data()) + control_->display_offset;
        const size_t stride = size_t(layout_.screenWidth()) * 4;
        for (uint32_t y = 0; y < tile_rect_.height; ++y)
            std::memcpy(surface + (tile_rect_.y + y) * stride + size_t(tile_rect_.x) * 4, shown->row(y), size_t(tile_rect_.width) * 4);
        if (command.save)
            writePng(std::filesystem::path(control_->out_dir) / fmt::format("tile-{}-{:04}.png", rank_, command.frame), *shown);
    }

    uint32_t rank_;
    uint32_t coordinator_pid_;
    SharedSegment control_segment_;
    RunControl* control_;
    WallLayout layout_;
    SharedSegment scene_segment_;
    MappedScene scene_;
    SharedSegment exchange_segment_;
    ShmTransport transport_;
    ThreadPool pool_;
    Balancer balancer_;
    LodSelection lod_;
    uint64_t degraded_frames_ = 0;
    PixelRect tile_rect_;
    ImageRgba8 tile_;
};

}  // namespace

int runWallWorker(const std::string& control_segment, uint32_t rank, uint32_t coordinator_pid)
{
    std::optional<WallWorker> worker;
    auto fail = [&](const std::exception& e, int code) {
        spdlog::error("{}", e.what());
        if (worker) {
            copyText(worker->status().message, e.what());
            worker->status().state.store(uint32_t(WorkerState::Failed), std::memory_order_release);
        }
        return code;
    };
    try {
        worker.emplace(control_segment, rank, coordinator_pid);
        worker->run();
        return kWorkerExitOk;
    } catch (const SyncError& e) {
        // Someone else failed first (or the run was interrupted): the coordinator reports
        // that. A wait that timed out on its own is this worker's failure to report.
        if (!worker || !worker->aborted()) return fail(e, kWorkerExitFailed);
        spdlog::debug("stopping: {}", e.what());
        return kWorkerExitAborted;
    } catch (const InputError& e) {
        return fail(e, kWorkerExitBadInput);
    } catch (const std::exception& e) {
        return fail(e, kWorkerExitFailed);
    }
}

}  // namespace tessera
