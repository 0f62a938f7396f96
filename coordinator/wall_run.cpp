#include "wall_run.h"

#include <pthread.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "transport/shared_segment.h"
#include "transport/shm_transport.h"
#include "util/error.h"
#include "util/image.h"
#include "util/process_memory.h"
#include "util/text.h"
#include "util/time.h"
#include "util/thread_pool.h"
#include "wall/display_surface.h"
#include "wall/published_selection.h"
#include "util/align.h"
#include "wall/scene_segment.h"
#include "crowd/crowd_scene.h"
#include "crowd/crowd_segment.h"
#include "wall/tile_owners.h"
#include "wall/trace_segment.h"
#include "interrupt_signals.h"
#include "image_writer.h"
#include "wall_scene.h"
#include "worker_processes.h"

namespace tessera {

namespace {

// Thrown by the coordinator's watch from inside a wait: the membership changed, start the
// frame again.
class MembershipMoved : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

constexpr size_t kPage = 4096;

// How long a restart waits: 0.5 s after a worker's first failure, doubling with each failure
// that follows within a minute of the one before (up to 32 s); a worker that ran well for a
// minute starts again at 0.5 s.
constexpr std::chrono::seconds kBackoffMemory{60};
std::chrono::milliseconds backoff(uint32_t level)
{
    return std::chrono::milliseconds(500ll << std::min(level, 6u));
}

class WallRun {
public:
    WallRun(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path,
            const CopiedPiece& copied = {})
        : options_(options), path_(path), workers_(options.layout.workers()), ranks_(workers_)
    {
        if (size_t removed = removeStaleSegments(); removed > 0)
            spdlog::log(startLevel(), "cleaned up {} stale shared-memory segment(s) of an earlier run", removed);
        scene_.emplace(options, scene, scene_name, copied, owner_segments_);
        createSelectionSegment();
        createExchangeSegment();
        createDisplaySegment();
        if (options.trace) createTraceSegment();
        createControlSegment();
        transport_.emplace(exchange_->data(), exchange_->size(), workers_, 0, nullptr, [this] { watch(); });
        membership_.ranks = workers_;
        parity_.assign(workers_, 0);
        owner_.resize(workers_);
        dead_writers_.assign(size_t(workers_) * 2, {});
    }

    WallRunResult run()
    {
        auto start = SteadyClock::now();
        for (uint32_t r = 0; r < workers_; ++r) launch(r);
        spdlog::log(startLevel(), "started {} worker process(es)", workers_);
        waitUntilReady();
        result_.device_names.resize(workers_);
        for (uint32_t r = 0; r < workers_; ++r) result_.device_names[r] = deviceName(r);
        start = SteadyClock::now();
        result_.trace.origin_ns = steadyNs();
        FrameProgress progress(options_);
        uint64_t f = 0;
        for (; options_.loop || f < options_.frames; ++f) {
            if (options_.loop && interruptRequested()) break;
            current_frame_ = f;
            auto frame_start = SteadyClock::now();
            runFrame(f);
            result_.frame_ms.push_back(msSince(frame_start));
            progress.frameDone(f, fmt::format("{} of {} workers live", membership_.liveCount(), workers_));
        }
        result_.total_ms = msSince(start);
        result_.interrupted = options_.loop && interruptRequested();
        // A loop's last frame is known only now; its tiles are still in the display buffers.
        if (options_.loop && f > 0 && options_.save_frames.includesLast() && !options_.save_frames.contains(f - 1, UINT64_MAX))
            saveFrame(f - 1);
        if (options_.linger_s > 0.0) linger();
        stopWorkers(f);
        writer_.finish();
        if (traces_) collectTrace();
        return std::move(result_);
    }

    // Stops everything after a failure: the others' waits end, then they are reaped.
    void abort() noexcept
    {
        if (transport_) transport_->abort();
        processes_.waitAll(std::chrono::milliseconds(2000));
    }

private:
    // What the coordinator knows of one rank.
    struct Rank {
        uint32_t incarnation = 0;   // the latest process started for it
        bool live = false;          // a member of the current epoch
        bool starting = false;      // started, not yet admitted
        uint32_t restarts_used = 0;
        uint32_t backoff_level = 0;                 // failures in a row, each within a minute of the last
        std::optional<SteadyClock::time_point> last_failure;
        std::optional<SteadyClock::time_point> restart_at;
        uint64_t beat = 0;                     // heartbeat last seen
        SteadyClock::time_point beat_changed;  // when it last moved
        int64_t beat_changed_unix = 0;
        bool first_frame = false;   // admitted, no frame completed yet: a longer hang limit
        int open_fault = -1;        // its latest death in result_.faults, until it rejoins
    };

    RunControl* control() { return static_cast<RunControl*>(control_->data()); }
    spdlog::level::level_enum startLevel() const { return options_.quiet_start ? spdlog::level::debug : spdlog::level::info; }
    WorkerReport& reportOf(uint32_t rank, uint32_t incarnation) { return control()->reports[rank][incarnation % 2]; }

    std::string deviceName(uint32_t r)
    {
        const WorkerReport& report = reportOf(r, ranks_[r].incarnation);
        return std::string(report.device_name, strnlen(report.device_name, sizeof report.device_name));
    }

    // The frames' LOD selections, made here once a frame for every worker.
    void createSelectionSegment()
    {
        const uint64_t objects = scene_->view().objects.size();
        const uint64_t capacity = PublishedSelection::capacityFor(objects, options_.triangle_budget);
        size_t bytes = PublishedSelection::bytesFor(capacity);
        std::string name = uniqueSegmentName("selection");
        selection_segment_.emplace(owner_segments_.create(name, bytes));
        PublishedSelection::initialize(selection_segment_->data(), selection_segment_->size(), objects, capacity);
        selection_.emplace(selection_segment_->data(), selection_segment_->size(), objects);
        spdlog::debug("selection block: {} objects a slot, {:.1f} MiB ({})", capacity, double(bytes) / (1 << 20), name);
    }

    // Selects frame f's LOD into its slot, once (a frame run again after a fault keeps it),
    // during frame `during` (f or the one before).
    void selectFrame(uint64_t f, uint64_t during)
    {
        const int64_t begin_ns = steadyNs();
        const std::optional<double> ms = scene_->publish(f, path_.at(f), *selection_);
        if (!ms) return;
        result_.selection_ms.resize(f + 1, 0.0);
        result_.selection_ms[f] = *ms;
        if (traced(during)) traceCoordinator(TraceStep::CoordinatorSelect, f, begin_ns);
    }

    void createExchangeSegment()
    {
        uint64_t ring = ringBytesFor(workers_, uint64_t(options_.layout.tile_width) * options_.layout.tile_height * 4);
        size_t bytes = ExchangeSegment::bytesFor(workers_, ring);
        std::string name = uniqueSegmentName("exchange");
        exchange_.emplace(owner_segments_.create(name, bytes));
        ExchangeSegment::initialize(exchange_->data(), exchange_->size(), workers_, ring, options_.timeout);
        spdlog::debug("exchange: rings of {} KiB, {:.1f} MiB in all ({})", ring >> 10, double(bytes) / (1 << 20), name);
    }

    void createDisplaySegment()
    {
        const WallLayout& l = options_.layout;
        size_t bytes = DisplaySurface::bytesFor(workers_, l.tile_width, l.tile_height);
        std::string name = uniqueSegmentName("display");
        display_segment_.emplace(owner_segments_.create(name, bytes));
        DisplaySurface::initialize(display_segment_->data(), display_segment_->size(), workers_, l.tile_width, l.tile_height);
        display_.emplace(display_segment_->data(), display_segment_->size(), workers_, l.tile_width, l.tile_height);
    }

    bool traced(uint64_t f) const { return tracedFrame(options_, f); }

    // The workers' trace buffers: room for every traced frame, up to the limits of
    // traceCapacityFor (a buffer that fills counts what it drops, and the run says so).
    void createTraceSegment()
    {
        const uint64_t capacity = traceCapacityFor(options_);
        size_t bytes = TraceSegment::bytesFor(workers_, capacity);
        std::string name = uniqueSegmentName("trace");
        trace_segment_.emplace(owner_segments_.create(name, bytes));
        TraceSegment::initialize(trace_segment_->data(), trace_segment_->size(), workers_, capacity);
        traces_.emplace(trace_segment_->data(), trace_segment_->size(), workers_);
        coordinator_events_.reserve(size_t(capacity));
        spdlog::debug("trace: {} events a worker, {:.1f} MiB ({})", capacity, double(bytes) / (1 << 20), name);
    }

    void traceCoordinator(TraceStep step, uint64_t frame, int64_t begin_ns)
    {
        // The vector was reserved up front: a full one drops the event rather than allocate.
        if (coordinator_events_.size() < coordinator_events_.capacity())
            coordinator_events_.push_back({begin_ns, steadyNs(), frame, uint32_t(step), uint32_t(TraceTrack::FrameLoop)});
        else
            ++coordinator_dropped_;
    }

    // Copies the events of (r, incarnation) out of its slot: at the end of the run, or before
    // the slot is prepared for the incarnation two later (the process is reaped by then).
    void drainTrace(uint32_t r, uint32_t incarnation)
    {
        const TraceSlotHeader* slot = traces_->slot(r, incarnation);
        if (!slot) return;
        auto events = traces_->events(*slot);
        const WorkerReport& report = reportOf(r, incarnation);
        std::string device = report.incarnation == incarnation && report.magic == kWorkerReportMagic
                                 ? std::string(report.device_name, strnlen(report.device_name, sizeof report.device_name))
                                 : std::string("?");
        TracedProcess process;
        process.pid = int(processes_.pid(r, incarnation));
        process.name = fmt::format("worker {} ({}){}", r, device, incarnation > 0 ? fmt::format(", incarnation {}", incarnation) : "");
        process.sort_index = 1 + r * 1000 + incarnation;
        process.events.assign(events.begin(), events.end());
        process.dropped = slot->dropped.load(std::memory_order_relaxed);
        result_.trace.processes.push_back(std::move(process));
    }

    void collectTrace()
    {
        TracedProcess coordinator;
        coordinator.pid = int(getpid());
        coordinator.name = "coordinator";
        coordinator.sort_index = 0;
        coordinator.events = std::move(coordinator_events_);
        coordinator.dropped = coordinator_dropped_;
        result_.trace.processes.insert(result_.trace.processes.begin(), std::move(coordinator));
        for (uint32_t r = 0; r < workers_; ++r) {
            if (!started_any_[r]) continue;
            const uint32_t last = ranks_[r].incarnation;
            if (last >= 1) drainTrace(r, last - 1);
            drainTrace(r, last);
        }
        if (uint64_t dropped = result_.trace.dropped(); dropped > 0)
            spdlog::warn("trace: {} events did not fit the trace buffers and are missing (trace fewer frames with --trace-frames)", dropped);
    }

    void createControlSegment()
    {
        std::string name = uniqueSegmentName("control");
        control_.emplace(owner_segments_.create(name, alignUp(sizeof(RunControl), kPage)));
        RunControl* c = new (control_->data()) RunControl{};
        RunDescription& d = c->run;
        d = describeRun(options_);
        copyName(d.scene_segment, scene_->sceneSegment().name(), "segment");
        copyName(d.exchange_segment, exchange_->name(), "segment");
        copyName(d.display_segment, display_segment_->name(), "segment");
        copyName(d.selection_segment, selection_segment_->name(), "segment");
        if (trace_segment_) copyName(d.trace_segment, trace_segment_->name(), "segment");
        if (const SharedSegment* crowd = scene_->crowdSegment()) copyName(d.crowd_segment, crowd->name(), "segment");
    }

    // Starts the next incarnation of rank r (the first when it has none) in a fresh slot.
    void launch(uint32_t r)
    {
        Rank& rank = ranks_[r];
        uint32_t incarnation = started_any_[r] ? rank.incarnation + 1 : 0;
        // The slot's previous user, two incarnations back, must be gone before it is reused.
        if (incarnation >= 2 && !processes_.reaped(r, incarnation - 2)) {
            spdlog::warn("worker {}: killing incarnation {} (still running) before reusing its memory", r, incarnation - 2);
            processes_.killAndReap(r, incarnation - 2);
        }
        if (traces_) {
            if (incarnation >= 2) drainTrace(r, incarnation - 2);
            traces_->prepareSlot(r, incarnation);
        }
        exchange_view().prepareSlot(r, incarnation);
        WorkerReport& report = reportOf(r, incarnation);
        std::memset(static_cast<void*>(&report), 0, sizeof report);
        report.rank = r;
        report.incarnation = incarnation;
        std::atomic_ref<uint64_t>(report.magic).store(kWorkerReportMagic, std::memory_order_release);

        std::string executable = executableDirectory() + "/tessera-worker";
        // Workers log at the coordinator's level (a quiet start: their warnings and errors only).
        spdlog::level::level_enum level = spdlog::get_level();
        if (options_.quiet_start) level = std::max(level, spdlog::level::warn);
        std::string log_level(spdlog::level::to_string_view(level).data());
        processes_.start(executable,
                         {"--control", control_->name(), "--rank", std::to_string(r), "--incarnation", std::to_string(incarnation),
                          "--coordinator", std::to_string(getpid()), "--log-level", log_level},
                         r, incarnation);
        started_any_[r] = true;
        rank.incarnation = incarnation;
        rank.starting = true;
        rank.beat = 0;
        rank.beat_changed = SteadyClock::now();
        rank.beat_changed_unix = unixMs();
        rank.restart_at.reset();
    }

    ExchangeSegment exchange_view() { return ExchangeSegment(exchange_->data(), exchange_->size()); }

    WorkerState stateOf(uint32_t r) { return WorkerState(reportOf(r, ranks_[r].incarnation).state.load(std::memory_order_acquire)); }

    // Until every first worker has its device and its scene (the first frames would otherwise
    // count the start-up); a worker that dies meanwhile is restarted as during the run.
    void waitUntilReady()
    {
        auto start = SteadyClock::now(), last_progress = start;
        const double limit_ms = 5.0 * double(options_.timeout.count());  // uploading a scene takes far longer than a frame
        for (;;) {
            watch();
            uint32_t ready = 0, pending = 0;
            for (uint32_t r = 0; r < workers_; ++r) {
                if (ranks_[r].starting && stateOf(r) == WorkerState::Ready) ++ready;
                if (ranks_[r].starting || ranks_[r].restart_at) ++pending;
            }
            if (pending == 0 && ready == 0) throw std::runtime_error(everyoneGone());
            if (ready == pending) break;
            if (msSince(start) > limit_ms)
                throw std::runtime_error(fmt::format("only {} of {} workers were ready after {:.0f} s", ready, workers_, limit_ms / 1e3));
            if (msSince(last_progress) > 5000.0) {
                last_progress = SteadyClock::now();
                spdlog::info("waiting for workers to upload the scene ({}/{} ready)", ready, workers_);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        initial_start_ = false;
        admitReady();
    }

    // Admits every started worker that reports ready; returns whether anyone joined.
    bool admitReady()
    {
        bool joined = false;
        for (uint32_t r = 0; r < workers_; ++r) {
            Rank& rank = ranks_[r];
            if (!rank.starting || stateOf(r) != WorkerState::Ready) continue;
            rank.starting = false;
            rank.live = true;
            rank.first_frame = true;
            rank.beat = 0;
            rank.beat_changed = SteadyClock::now();
            rank.beat_changed_unix = unixMs();
            membership_.live |= uint64_t(1) << r;
            membership_.incarnation[r] = rank.incarnation;
            joined = true;
            if (rank.open_fault >= 0) spdlog::info("worker {}: incarnation {} rejoins", r, rank.incarnation);
        }
        if (joined) changeMembership();
        return joined;
    }

    // A new epoch: who shows each tile, and into which of its buffers.
    void changeMembership()
    {
        if (started_epochs_) ++membership_.epoch;
        started_epochs_ = true;
        if (membership_.epoch > kMaxTicketEpoch) throw std::runtime_error("too many membership changes in one run");
        std::vector<uint32_t> owners = assignTiles(options_.layout, membership_.live);
        for (uint32_t t = 0; t < workers_; ++t) {
            if (first_assignment_) break;
            const uint32_t was = owner_[t], was_incarnation = owner_incarnation_[t];
            if (owners[t] == was && membership_.incarnation[was] == was_incarnation) continue;
            // The tile's last writer died: the tile moves to its other buffer, so that the dead
            // process, should it still run, writes into nothing anyone reads. A handover between
            // live workers keeps the buffer: the old writer stopped at the frame boundary.
            if (membership_.isLive(was) && membership_.incarnation[was] == was_incarnation) continue;
            dead_writers_[t * 2 + parity_[t]].push_back({was, was_incarnation});
            parity_[t] ^= 1u;
            for (const auto& [rank, incarnation] : dead_writers_[t * 2 + parity_[t]])
                if (!processes_.reaped(rank, incarnation)) processes_.killAndReap(rank, incarnation);
            dead_writers_[t * 2 + parity_[t]].clear();
        }
        owner_ = owners;
        owner_incarnation_.resize(workers_);
        for (uint32_t t = 0; t < workers_; ++t) owner_incarnation_[t] = membership_.incarnation[owner_[t]];
        first_assignment_ = false;
        transport_->join(membership_);
    }

    void publish(uint64_t frame, bool stop)
    {
        PublishedState state{};
        state.frame = frame;
        state.stop = stop ? 1 : 0;
        state.save = !stop && options_.save_frames.contains(frame, options_.loop ? UINT64_MAX : options_.frames) ? 1 : 0;
        state.camera = path_.at(frame);
        state.trace = !stop && traced(frame) ? 1 : 0;
        state.membership = membership_;
        for (uint32_t t = 0; t < workers_; ++t) {
            state.tile_owner[t] = owner_[t];
            state.display_parity[t] = parity_[t];
        }
        publishState(control()->published, state);
        transport_->wakeEveryone();
    }

    void runFrame(uint64_t f)
    {
        const int64_t frame_begin = steadyNs();
        admitReady();
        for (;;) {
            if (membership_.live == 0) {
                waitForAnyWorker();
                continue;
            }
            selectFrame(f, f);
            publish(f, false);
            auto attempt = SteadyClock::now();
            try {
                coordinatorFrameWaits(
                    *transport_, f, [&] { if (options_.loop || f + 1 < options_.frames) selectFrame(f + 1, f); },
                    [&](TraceStep step, int64_t begin_ns) { if (traced(f)) traceCoordinator(step, f, begin_ns); });
                // What the hang limit scales with: frames as the workers draw them, not the
                // waits for a failed worker or for its restart.
                recent_attempt_ms_.push_back(msSince(attempt));
                if (recent_attempt_ms_.size() > 8) recent_attempt_ms_.pop_front();
                break;
            } catch (const MembershipMoved& e) {
                spdlog::debug("frame {}: {}", f, e.what());
            }
        }
        collect(f);
        if (options_.save_frames.contains(f, options_.loop ? UINT64_MAX : options_.frames)) {
            const int64_t save_begin = steadyNs();
            saveFrame(f);
            if (traced(f)) traceCoordinator(TraceStep::CoordinatorSave, f, save_begin);
        }
        if (traced(f)) traceCoordinator(TraceStep::CoordinatorFrame, f, frame_begin);
    }

    void waitForAnyWorker()
    {
        auto start = SteadyClock::now();
        while (!admitReady()) {
            watch();
            bool pending = false;
            for (const Rank& r : ranks_) pending |= r.starting || r.restart_at.has_value();
            if (!pending) throw std::runtime_error(everyoneGone());
            if (msSince(start) > 5.0 * double(options_.timeout.count()))
                throw std::runtime_error("no worker came back in time after every worker failed");
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
    }

    std::string everyoneGone() const
    {
        std::string last = result_.faults.empty() ? std::string("none started")
                                                  : fmt::format("last, worker {} {} in frame {}", result_.faults.back().worker,
                                                                result_.faults.back().what, result_.faults.back().frame);
        return fmt::format("every worker is gone and no restart is left ({} fault(s); {})", result_.faults.size(), last);
    }

    // The hang limit: --hang-timeout, never less than a few of the recent frame times, so that
    // a slow scene is not taken for a hang (twice that for a worker's first frame).
    double hangLimitMs(const Rank& rank) const
    {
        double recent = 0.0;
        for (double ms : recent_attempt_ms_) recent = std::max(recent, ms);
        double limit = std::max(double(options_.hang_timeout.count()), 4.0 * recent);
        return rank.first_frame ? 2.0 * limit : limit;
    }

    // Runs between the sleeps of every coordinator wait: interrupts, exits, hangs, restarts.
    void watch()
    {
        // relaxed: a counter the workers only compare with their last reading.
        control()->published.coordinator_beat.fetch_add(1, std::memory_order_relaxed);
        if (interruptRequested() && !options_.loop) throw Interrupted("interrupted");
        while (std::optional<WorkerExit> exit = processes_.pollExit()) onExit(*exit);
        auto now = SteadyClock::now();
        // Members are hung after the hang limit. A restarted worker beats between the steps of
        // its start; one that stops doing so for a start-up's worth of time (a device to open,
        // a first frame) is hung too.
        for (uint32_t r = 0; r < workers_; ++r) {
            Rank& rank = ranks_[r];
            if (!rank.live && !(rank.starting && !initial_start_)) continue;
            uint64_t beat = transport_->heartbeatOf(r, rank.incarnation);
            if (beat != rank.beat) {
                rank.beat = beat;
                rank.beat_changed = now;
                rank.beat_changed_unix = unixMs();
                continue;
            }
            double silent = std::chrono::duration<double, std::milli>(now - rank.beat_changed).count();
            double limit = rank.live ? hangLimitMs(rank) : std::max(10'000.0, 4.0 * hangLimitMs(rank));
            if (silent <= limit) continue;
            if (!options_.spare_hung) processes_.kill(r, rank.incarnation);
            declareDead(r, fmt::format("hung{}: no sign of life for {:.1f} s", rank.live ? "" : " while starting", silent / 1e3));
        }
        for (uint32_t r = 0; r < workers_; ++r)
            if (ranks_[r].restart_at && now >= *ranks_[r].restart_at) {
                launch(r);
                if (ranks_[r].open_fault >= 0) result_.faults[size_t(ranks_[r].open_fault)].restarted_ms = unixMs();
                spdlog::info("worker {}: restarted as incarnation {}", r, ranks_[r].incarnation);
            }
        if (moved_) {
            moved_ = false;
            throw MembershipMoved("the membership changed");
        }
    }

    void onExit(const WorkerExit& exit)
    {
        Rank& rank = ranks_[exit.rank];
        if (exit.incarnation != rank.incarnation) return;  // an old incarnation, declared dead before: reaped now
        if (!rank.live && !rank.starting) return;          // declared dead (hung) and now reaped
        const WorkerReport& report = reportOf(exit.rank, exit.incarnation);
        std::string message(report.message, strnlen(report.message, sizeof report.message));
        if (!exit.signaled() && exit.exitCode() == kWorkerExitBadInput)
            throw InputError(fmt::format("worker {}: {}", exit.rank, message));
        if (!exit.signaled() && exit.exitCode() == kWorkerExitDevice)
            throw DeviceError(fmt::format("worker {}: {}", exit.rank, message));
        if (!exit.signaled() && exit.exitCode() == kWorkerExitFatal)
            throw std::runtime_error(fmt::format("worker {} (pid {}) failed in frame {}: {}", exit.rank, exit.pid, current_frame_, message));
        std::string what = !exit.signaled() && exit.exitCode() == kWorkerExitFailed && !message.empty()
                               ? fmt::format("failed: {}", message)
                               : exit.describe();
        declareDead(exit.rank, what);
    }

    // Takes a worker out of the membership (fencing it: its slots are read no more), records
    // the fault and schedules its restart.
    void declareDead(uint32_t r, const std::string& what)
    {
        Rank& rank = ranks_[r];
        FaultRecord fault;
        fault.worker = r;
        fault.incarnation = rank.incarnation;
        fault.pid = int(processes_.pid(r, rank.incarnation));
        fault.frame = current_frame_;
        fault.what = what;
        fault.last_sign_ms = rank.beat_changed_unix;
        fault.detected_ms = unixMs();
        fault.detected_ns = steadyNs();
        bool was_live = rank.live;
        rank.live = false;
        rank.starting = false;
        membership_.live &= ~(uint64_t(1) << r);
        auto now = SteadyClock::now();
        rank.backoff_level = rank.last_failure && now - *rank.last_failure < kBackoffMemory ? rank.backoff_level + 1 : 0;
        rank.last_failure = now;
        if (rank.restarts_used < options_.restarts) {
            rank.restart_at = now + backoff(rank.backoff_level);
            ++rank.restarts_used;
        }
        spdlog::warn("worker {} (pid {}) {} in frame {}; {}", r, fault.pid, what, current_frame_,
                     rank.restart_at ? fmt::format("restart {} of {} in {:.1f} s", rank.restarts_used, options_.restarts,
                                                   double(backoff(rank.backoff_level).count()) / 1e3)
                                     : std::string("no restart left"));
        rank.open_fault = int(result_.faults.size());
        result_.faults.push_back(fault);
        if (was_live) {
            if (membership_.live != 0) changeMembership();
            moved_ = true;
        }
    }

    void collect(uint64_t f)
    {
        std::vector<WorkerFrameStats>& records = result_.frames.emplace_back();
        for (uint32_t r = 0; r < workers_; ++r) {
            Rank& rank = ranks_[r];
            if (!rank.live) continue;
            const WorkerReport& report = reportOf(r, rank.incarnation);
            FrameReport frame;
            std::memcpy(&frame, &report.frames[f % 2], sizeof frame);
            if (frame.frame != f || frame.epoch != membership_.epoch)
                throw std::runtime_error(fmt::format("frame {}: worker {} reported frame {} of epoch {} instead", f, r, frame.frame,
                                                     frame.epoch));
            frame.stats.worker = r;
            records.push_back(frame.stats);
            // The previous frame's display wait is known only now.
            if (f > 0)
                for (WorkerFrameStats& previous : result_.frames[f - 1])
                    if (previous.worker == r) previous.display_sync_ms = frame.previous_display_sync_ms;
            rank.first_frame = false;
            if (rank.open_fault >= 0 && result_.faults[size_t(rank.open_fault)].rejoined_ms == 0 &&
                result_.faults[size_t(rank.open_fault)].restarted_ms != 0) {
                result_.faults[size_t(rank.open_fault)].rejoined_ms = unixMs();
                result_.faults[size_t(rank.open_fault)].rejoined_frame = f;
                rank.open_fault = -1;
            }
        }
        for (FaultRecord& fault : result_.faults)
            if (fault.recovered_ms == 0) {
                fault.recovered_ms = unixMs();
                fault.recovered_frame = f;
            }
    }

    // The wall as shown: every tile from its display buffer.
    void saveFrame(uint64_t f)
    {
        result_.written.push_back(saveWallFrame(writer_, options_.layout, options_.out_dir, f,
                                                [&](uint32_t t) { return display_->buffer(t, parity_[t]); }));
    }

    // A Ctrl-C or SIGTERM during the linger ends it early (in a loop, the one that ended the
    // loop does not).
    void linger()
    {
        spdlog::info("keeping the last frame on the displays for {:.1f} s", options_.linger_s);
        clearInterrupt();
        auto until = SteadyClock::now() + std::chrono::milliseconds(int64_t(options_.linger_s * 1000.0));
        while (SteadyClock::now() < until) {
            if (interruptRequested()) break;
            try {
                watch();
            } catch (const MembershipMoved&) {
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
    }

    void stopWorkers(uint64_t frames)
    {
        // Processes declared dead that still run (stopped, or spared): nothing to wait for.
        // Workers still starting have nothing to finish either (one may be stopped for good).
        for (uint32_t r = 0; r < workers_; ++r)
            for (uint32_t i = 0; started_any_[r] && i <= ranks_[r].incarnation; ++i)
                if (i < ranks_[r].incarnation || !ranks_[r].live) processes_.killAndReap(r, i);
        publish(frames, true);
        auto deadline = SteadyClock::now() + options_.timeout;
        for (;;) {
            bool running = false;
            for (uint32_t r = 0; r < workers_; ++r)
                for (uint32_t i = 0; i <= ranks_[r].incarnation; ++i) running |= started_any_[r] && !processes_.reaped(r, i);
            if (!running) break;
            if (SteadyClock::now() > deadline) {
                spdlog::warn("workers still running {} s after the stop: killed", options_.timeout.count() / 1000);
                break;
            }
            if (std::optional<WorkerExit> e = processes_.pollExit()) {
                const Rank& rank = ranks_[e->rank];
                if (e->incarnation == rank.incarnation && rank.live && (e->signaled() || e->exitCode() != kWorkerExitOk))
                    throw std::runtime_error(fmt::format("worker {} (pid {}) {} at the end of the run", e->rank, e->pid, e->describe()));
                continue;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
        processes_.killAll();
    }

    const WallRunOptions& options_;
    const CameraPath& path_;
    uint32_t workers_;
    uint64_t current_frame_ = 0;
    SegmentOwner owner_segments_;  // removes the segments on every exit path, after they are unmapped
    std::optional<WallScene> scene_;
    std::optional<SharedSegment> selection_segment_;
    std::optional<PublishedSelection> selection_;
    std::optional<SharedSegment> exchange_;
    std::optional<SharedSegment> display_segment_;
    std::optional<SharedSegment> control_;
    std::optional<DisplaySurface> display_;
    std::optional<SharedSegment> trace_segment_;
    std::optional<TraceSegment> traces_;
    std::vector<TraceEvent> coordinator_events_;  // reserved when the trace segment is made
    uint64_t coordinator_dropped_ = 0;
    std::optional<ShmTransport> transport_;
    WorkerProcesses processes_;
    std::vector<Rank> ranks_;
    bool started_any_[kMaxWorkers] = {};
    Membership membership_;
    bool started_epochs_ = false;
    bool initial_start_ = true;  // waitUntilReady has its own limit
    bool first_assignment_ = true;
    bool moved_ = false;
    std::vector<uint32_t> owner_, owner_incarnation_, parity_;
    // Per tile and buffer: dead processes that wrote it, to be gone before it is used again.
    std::vector<std::vector<std::pair<uint32_t, uint32_t>>> dead_writers_;
    ImageWriter writer_;
    WallRunResult result_;
    std::deque<double> recent_attempt_ms_;  // the last frames' successful attempts
};

WallRunResult runToEnd(WallRun& run)
{
    try {
        return run.run();
    } catch (...) {
        run.abort();
        throw;
    }
}

}  // namespace

RunDescription describeRun(const WallRunOptions& options)
{
    const uint32_t workers = options.layout.workers();
    RunDescription d{};
    d.magic = kRunControlMagic;
    d.version = kRunControlVersion;
    d.workers = workers;
    describeWall(d, options.layout);
    d.balance_mode = uint32_t(options.balance.mode);
    d.strip_count = options.balance.strip_count;
    d.time_damping = options.balance.time_damping;
    d.balance_threads = options.balance_threads != 0 ? options.balance_threads : std::max(1u, std::thread::hardware_concurrency() / workers);
    d.display_mode = uint32_t(options.display);
    d.triangle_budget = options.triangle_budget;
    d.max_error_pixels = options.max_error_pixels;
    d.device_memory = options.device_memory;
    d.validation = options.validation;
    d.region_outlines = options.region_outlines;
    for (uint32_t w = 0; w < workers; ++w) d.device_index[w] = options.devices.empty() ? kAutoDevice : options.devices[w];
    d.overlay = options.overlay ? 1 : 0;
    d.timeout_ms = options.timeout.count();
    return d;
}

void FrameProgress::frameDone(uint64_t frame, const std::string& who)
{
    if (msSince(last_) <= 2000.0 && (options_.loop || frame + 1 != options_.frames)) return;
    last_ = SteadyClock::now();
    std::string of = options_.loop ? std::string(" (looping)") : fmt::format("/{}", options_.frames);
    spdlog::info("frame {}{} ({:.1f} frames/s, {})", frame + 1, of, double(frame + 1) / (msSince(start_) / 1e3), who);
}

bool tracedFrame(const WallRunOptions& options, uint64_t frame)
{
    return options.trace && options.trace_frames.contains(frame, options.loop ? UINT64_MAX : options.frames);
}

uint64_t traceCapacityFor(const WallRunOptions& options)
{
    // Events a traced frame records, at most: a worker's steps (wall_worker.cpp) with room for
    // frames run again after a fault. Per slot at most 1 Mi events (32 MiB), and 512 MiB for
    // the whole segment (two slots a worker).
    constexpr uint64_t kEventsPerFrame = 20, kMostSlotEvents = uint64_t(1) << 20, kMostBytes = uint64_t(512) << 20;
    uint64_t frames = 0;
    const uint64_t most = kMostSlotEvents / kEventsPerFrame;
    const uint64_t run_frames = options.loop ? most : options.frames;
    for (uint64_t f = 0; f < run_frames && frames < most; ++f) frames += tracedFrame(options, f) ? 1 : 0;
    const uint64_t per_slot_limit = std::min(kMostSlotEvents, kMostBytes / (2 * uint64_t(options.layout.workers()) * sizeof(TraceEvent)));
    return std::clamp<uint64_t>(frames * kEventsPerFrame + 64, 64, per_slot_limit);
}

WallRunResult runWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path)
{
    InterruptGuard signals;
    WallRun run(options, scene, scene_name, path);
    return runToEnd(run);
}

WallRunResult runWall(const WallRunOptions& options, PreparedScene&& scene, const CameraPath& path)
{
    InterruptGuard signals;
    std::optional<WallRun> run;
    {
        PreparedScene owned = std::move(scene);
        auto copied = [&owned](std::span<const std::byte> piece) {
            if (owned.mapped) owned.mapped->file.release(piece);
        };
        run.emplace(options, owned.view(), owned.scene.name, path, copied);
    }  // the workers read the scene segment: the coordinator's own copy is freed here
    return runToEnd(*run);
}

}  // namespace tessera
