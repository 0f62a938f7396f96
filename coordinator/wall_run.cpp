#include "wall_run.h"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "transport/shared_segment.h"
#include "transport/shm_transport.h"
#include "util/error.h"
#include "util/image.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"
#include "worker_processes.h"

namespace tessera {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point start) { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void onInterrupt(int) { g_interrupted = 1; }

// SIGINT/SIGTERM end the run cleanly (workers stopped, shared memory removed) instead of
// killing the coordinator mid-frame; the previous handlers come back afterwards.
class InterruptGuard {
public:
    InterruptGuard()
    {
        g_interrupted = 0;
        struct sigaction action {};
        action.sa_handler = onInterrupt;
        sigemptyset(&action.sa_mask);
        sigaction(SIGINT, &action, &old_int_);
        sigaction(SIGTERM, &action, &old_term_);
    }
    ~InterruptGuard()
    {
        sigaction(SIGINT, &old_int_, nullptr);
        sigaction(SIGTERM, &old_term_, nullptr);
    }
    InterruptGuard(const InterruptGuard&) = delete;
    InterruptGuard& operator=(const InterruptGuard&) = delete;

private:
    struct sigaction old_int_ {};
    struct sigaction old_term_ {};
};

template <size_t N>
void copyName(char (&to)[N], const std::string& from)
{
    if (from.size() >= N) throw std::runtime_error(fmt::format("name too long for the control block: {}", from));
    std::memcpy(to, from.c_str(), from.size() + 1);
}

constexpr size_t kPage = 4096;
size_t pageAlign(size_t n) { return (n + kPage - 1) / kPage * kPage; }

class WallRun {
public:
    WallRun(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path)
        : options_(options), path_(path), workers_(options.layout.workers())
    {
        if (size_t removed = removeStaleSegments(); removed > 0)
            spdlog::info("cleaned up {} stale shared-memory segment(s) of an earlier run", removed);
        createSceneSegment(scene, scene_name);
        createExchangeSegment();
        createControlSegment();
        transport_.emplace(exchange_->data(), exchange_->size(), workers_, [this] { watchWorkers(); });
    }

    WallRunResult run()
    {
        startWorkers();
        waitUntilReady();
        WallRunResult result;
        for (uint32_t w = 0; w < workers_; ++w) result.device_names.push_back(control()->status[w].device_name);
        result.frames.resize(options_.frames);
        auto start = Clock::now(), last_progress = start;
        for (uint64_t f = 0; f < options_.frames; ++f) {
            current_frame_ = f;
            auto frame_start = Clock::now();
            bool save = options_.save_frames.contains(f, options_.frames);
            control()->command = FrameCommand{f, 0, save ? 1u : 0u, path_.at(f)};
            transport_->barrier(SyncPoint::Camera);
            transport_->barrier(SyncPoint::Display);
            if (f > 0) collectStats(f - 1, result);
            if (save) result.written.push_back(writeWallImage(f));
            result.frame_ms.push_back(msSince(frame_start));
            if (msSince(last_progress) > 2000.0 || f + 1 == options_.frames) {
                last_progress = Clock::now();
                spdlog::info("frame {}/{} ({:.1f} frames/s)", f + 1, options_.frames, double(f + 1) / (msSince(start) / 1e3));
            }
        }
        // The stop command passes one more camera barrier, after which the last frame's
        // records (display wait included) are complete.
        control()->command = FrameCommand{options_.frames, 1, 0, path_.at(0)};
        transport_->barrier(SyncPoint::Camera);
        collectStats(options_.frames - 1, result);
        result.total_ms = msSince(start);
        finishWorkers();
        return result;
    }

    // Stops everything after a failure: the others' waits end, then they are reaped.
    void abort() noexcept
    {
        if (transport_) transport_->abort();
        processes_.waitAll(std::chrono::milliseconds(2000));
    }

private:
    RunControl* control() { return static_cast<RunControl*>(control_->data()); }

    void createSceneSegment(const SceneView& scene, const std::string& scene_name)
    {
        size_t bytes = sceneSegmentBytes(scene, scene_name);
        std::string name = uniqueSegmentName("scene");
        scene_.emplace(owner_.create(name, bytes));
        writeSceneSegment(scene_->data(), scene_->size(), scene, scene_name);
        spdlog::info("scene in shared memory: {:.1f} MiB ({})", double(bytes) / (1 << 20), name);
    }

    void createExchangeSegment()
    {
        const WallLayout& l = options_.layout;
        size_t bytes = ShmTransport::bytesFor(workers_, l.tile_width, l.tile_height);
        std::string name = uniqueSegmentName("exchange");
        exchange_.emplace(owner_.create(name, bytes));
        ShmTransport::initialize(exchange_->data(), exchange_->size(), workers_, l.tile_width, l.tile_height, options_.timeout);
        spdlog::debug("exchange ring buffers: {:.1f} MiB ({})", double(bytes) / (1 << 20), name);
    }

    void createControlSegment()
    {
        const WallLayout& l = options_.layout;
        size_t display_offset = pageAlign(sizeof(RunControl));
        size_t display_bytes = size_t(l.screenWidth()) * l.screenHeight() * 4;
        std::string name = uniqueSegmentName("control");
        control_.emplace(owner_.create(name, display_offset + display_bytes));
        RunControl* c = new (control_->data()) RunControl{};
        c->magic = kRunControlMagic;
        c->version = kRunControlVersion;
        c->workers = workers_;
        c->rows = l.rows;
        c->columns = l.columns;
        c->tile_width = l.tile_width;
        c->tile_height = l.tile_height;
        c->balance_mode = uint32_t(options_.balance.mode);
        c->strip_count = options_.balance.strip_count;
        c->time_damping = options_.balance.time_damping;
        c->balance_threads = options_.balance_threads != 0
                                 ? options_.balance_threads
                                 : std::max(1u, std::thread::hardware_concurrency() / workers_);
        c->triangle_budget = options_.triangle_budget;
        c->device_memory = options_.device_memory;
        c->validation = options_.validation;
        c->region_outlines = options_.region_outlines;
        for (uint32_t w = 0; w < workers_; ++w) c->device_index[w] = options_.devices.empty() ? kAutoDevice : options_.devices[w];
        copyName(c->scene_segment, scene_->name());
        copyName(c->exchange_segment, exchange_->name());
        copyName(c->out_dir, options_.out_dir);
        c->display_offset = display_offset;
        c->display_bytes = display_bytes;
        c->timeout_ms = options_.timeout.count();
    }

    void startWorkers()
    {
        std::string executable = executableDirectory() + "/tessera-worker";
        // Workers log at the coordinator's level.
        std::string log_level(spdlog::level::to_string_view(spdlog::get_level()).data());
        std::vector<std::vector<std::string>> arguments;
        for (uint32_t w = 0; w < workers_; ++w)
            arguments.push_back({"--control", control_->name(), "--rank", std::to_string(w), "--coordinator",
                                 std::to_string(getpid()), "--log-level", log_level});
        processes_.start(executable, arguments);
        spdlog::info("started {} worker process(es)", workers_);
    }

    // Until every worker has its device and its geometry resident (the first frames would
    // otherwise count the upload).
    void waitUntilReady()
    {
        auto start = Clock::now(), last_progress = start;
        // Uploading a large scene takes far longer than a frame.
        const double limit_ms = 5.0 * double(options_.timeout.count());
        for (;;) {
            watchWorkers();
            uint32_t ready = 0;
            for (uint32_t w = 0; w < workers_; ++w)
                ready += control()->status[w].state.load(std::memory_order_acquire) == uint32_t(WorkerState::Ready);
            if (ready == workers_) return;
            if (msSince(start) > limit_ms)
                throw std::runtime_error(fmt::format("only {} of {} workers were ready after {:.0f} s", ready, workers_, limit_ms / 1e3));
            if (msSince(last_progress) > 5000.0) {
                last_progress = Clock::now();
                spdlog::info("waiting for workers to upload the scene ({}/{} ready)", ready, workers_);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
    }

    // Called while the coordinator waits: a worker that exits during the run ends it with
    // an error naming the worker, instead of leaving the others waiting.
    void watchWorkers()
    {
        if (g_interrupted) throw Interrupted("interrupted");
        std::optional<WorkerExit> exit = processes_.pollExit();
        if (!exit) return;
        transport_->abort();
        // The first exit seen may be a worker that stopped because of the abort another
        // caused; give the real cause a moment to show.
        std::vector<WorkerExit> all = processes_.waitAll(std::chrono::milliseconds(2000));
        const WorkerExit* cause = &*exit;
        for (const WorkerExit& e : all)
            if (e.signaled() || (e.exitCode() != kWorkerExitAborted && e.exitCode() != kWorkerExitOk)) {
                cause = &e;
                break;
            }
        const WorkerStatus& status = control()->status[cause->rank];
        std::string frame = fmt::format("frame {}", current_frame_);
        if (!cause->signaled() && status.state.load() == uint32_t(WorkerState::Failed)) {
            std::string message(status.message, strnlen(status.message, sizeof status.message));
            if (cause->exitCode() == kWorkerExitBadInput) throw InputError(fmt::format("worker {}: {}", cause->rank, message));
            throw std::runtime_error(fmt::format("worker {} (pid {}) failed in {}: {}", cause->rank, cause->pid, frame, message));
        }
        throw std::runtime_error(fmt::format("worker {} (pid {}) {} during {}", cause->rank, cause->pid, cause->describe(), frame));
    }

    void collectStats(uint64_t frame, WallRunResult& result)
    {
        auto& records = result.frames[frame];
        records.assign(control()->stats[frame % 2], control()->stats[frame % 2] + workers_);
        for (const WorkerFrameStats& s : records)
            if (s.frame != frame)
                throw std::runtime_error(fmt::format("frame {}: a worker reported frame {} instead", frame, s.frame));
    }

    std::string writeWallImage(uint64_t frame)
    {
        const WallLayout& l = options_.layout;
        ImageRgba8 wall(l.screenWidth(), l.screenHeight());
        const auto* surface = static_cast<const uint8_t*>(control_->data()) + control()->display_offset;
        std::memcpy(wall.pixels.data(), surface, wall.pixels.size());
        std::filesystem::path file = std::filesystem::path(options_.out_dir) / fmt::format("wall-{:04}.png", frame);
        writePng(file, wall);
        return file.string();
    }

    void finishWorkers()
    {
        std::vector<WorkerExit> exits = processes_.waitAll(options_.timeout);
        for (const WorkerExit& e : exits)
            if (e.signaled() || e.exitCode() != kWorkerExitOk)
                throw std::runtime_error(fmt::format("worker {} (pid {}) {} at the end of the run", e.rank, e.pid, e.describe()));
    }

    const WallRunOptions& options_;
    const CameraPath& path_;
    uint32_t workers_;
    uint64_t current_frame_ = 0;
    SegmentOwner owner_;  // removes the segments on every exit path, after they are unmapped
    std::optional<SharedSegment> scene_;
    std::optional<SharedSegment> exchange_;
    std::optional<SharedSegment> control_;
    std::optional<ShmTransport> transport_;
    WorkerProcesses processes_;
};

}  // namespace

WallRunResult runWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path)
{
    InterruptGuard interrupts;
    WallRun run(options, scene, scene_name, path);
    try {
        return run.run();
    } catch (...) {
        run.abort();
        throw;
    }
}

}  // namespace tessera
