#include "mpi_wall_run.h"

#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <set>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "image_writer.h"
#include "interrupt_signals.h"
#include "transport/mpi_check.h"
#include "transport/mpi_segment_share.h"
#include "transport/mpi_transport.h"
#include "util/error.h"
#include "util/parse.h"
#include "util/text.h"
#include "util/time.h"
#include "wall/mpi_wall_channel.h"
#include "wall/published_selection.h"
#include "wall/scene_segment.h"
#include "wall_scene.h"

namespace tessera {

namespace {

using namespace std::chrono_literals;

// Tests and benchmarks only (tests/mpi_wall_test, launch/bench-mpi-wall):
// TESSERA_TEST_RANKS_PER_NODE=n simulates machines of n consecutive world ranks on one, so
// that the scene's broadcast to other machines and the bytes between them are real.
uint32_t ranksPerNode()
{
    const char* text = std::getenv("TESSERA_TEST_RANKS_PER_NODE");
    if (!text || !*text) return 0;
    const uint64_t n = parseCount(text, "TESSERA_TEST_RANKS_PER_NODE");
    if (n == 0 || n > kMaxWorkers + 1) failInput("TESSERA_TEST_RANKS_PER_NODE={}: 1 to {}", n, kMaxWorkers + 1);
    return uint32_t(n);
}

std::string terminated(const char* text, size_t capacity) { return std::string(text, strnlen(text, capacity)); }

class MpiWallRun {
public:
    // `comm`: the wall's communicator, this process its rank 0 and its workers ranks 1..K.
    MpiWallRun(MPI_Comm comm, const WallRunOptions& options, const SceneView& scene, const std::string& scene_name,
               const CameraPath& path, const CopiedPiece& copied)
        : comm_(comm),
          options_(options),
          path_(path),
          workers_(options.layout.workers()),
          channel_(comm, 5 * options.timeout, [this] { poll(); }),
          scene_(options, scene, scene_name, copied, owner_)
    {
        const uint64_t objects = scene_.view().objects.size();
        capacity_ = PublishedSelection::capacityFor(objects, options.triangle_budget);
        selection_block_.assign(PublishedSelection::bytesFor(capacity_) / 8 + 1, 0);
        PublishedSelection::initialize(selection_block_.data(), selection_block_.size() * 8, objects, capacity_);
        selection_.emplace(selection_block_.data(), selection_block_.size() * 8, objects);
    }

    // After a failure: every worker of the wall leaves it (their waits end with "aborted").
    void abandon() noexcept
    {
        if (transport_) transport_->abort();
    }

    ~MpiWallRun()
    {
        if (node_ != MPI_COMM_NULL) MPI_Comm_free(&node_);
    }

    WallRunResult run()
    {
        start();
        auto start_time = SteadyClock::now();
        result_.trace.origin_ns = steadyNs();
        FrameProgress progress(options_);
        uint64_t f = 0;
        for (; options_.loop || f < options_.frames; ++f) {
            if (options_.loop && interruptRequested()) break;
            auto frame_start = SteadyClock::now();
            runFrame(f);
            result_.frame_ms.push_back(msSince(frame_start));
            progress.frameDone(f, fmt::format("{} worker ranks", workers_));
        }
        result_.total_ms = msSince(start_time);
        result_.interrupted = options_.loop && interruptRequested();
        MpiFrameOrder stop{};
        stop.state = stateOf(f);
        stop.state.stop = 1;
        channel_.broadcast(bytesOf(stop), "the stop order");
        if (options_.trace) collectTraces();
        writer_.finish();
        return std::move(result_);
    }

private:
    void start()
    {
        MpiRunStart start{};
        start.magic = kMpiRunStartMagic;
        start.run = describeRun(options_);
        start.run.balance_threads = options_.balance_threads;  // 0: each worker shares its own machine's cores
        start.scene_objects = scene_.view().objects.size();
        start.selection_capacity = capacity_;
        start.trace_capacity = options_.trace ? traceCapacityFor(options_) : 0;
        start.crowd = scene_.crowdSegment() ? 1 : 0;
        start.ranks_per_node = ranksPerNode();
        start.machine_rings = options_.machine_rings ? 1 : 0;
        const SharedSegment& own = scene_.sceneSegment();
        if (!options_.scene_file.empty()) {
            start.scene_from_file = 1;
            copyName(start.scene_file, options_.scene_file, "--scene-share file: the cache file's path");
            copyName(start.scene_name, viewSceneSegment(own.data(), own.size()).name, "the scene's name");
            start.scene_bytes = own.size();
            start.scene_hash = sceneSegmentHash(own.data(), own.size());
        }
        channel_.broadcast(bytesOf(start), "the run start");
        node_ = wallNodeCommunicator(comm_, start.ranks_per_node);
        auto share_start = SteadyClock::now();
        std::optional<SharedSegment> characters;
        if (start.scene_from_file && start.crowd) characters.emplace(shareCharacters());
        SharedSegment scene = start.scene_from_file ? shareWithinMachine(node_, [&] { return SharedSegment::open(own.name(), SharedSegment::Access::ReadWrite); })
                                                    : shareSegment(comm_, node_, &own, "scene", owner_);
        std::optional<SharedSegment> crowd;
        if (start.crowd) crowd.emplace(shareSegment(comm_, node_, scene_.crowdSegment(), "crowd", owner_));
        // Every process of this machine has mapped the scene: the names can go, so that a job
        // ended by a kill leaves nothing in /dev/shm.
        checkMpi(MPI_Barrier(node_), "MPI_Barrier");
        owner_.removeAll();
        spdlog::log(startLevel(), "scene {} every machine in {:.2f} s", start.scene_from_file ? "read from its cache file by" : "broadcast to",
                    secondsSince(share_start));
        transport_.emplace(comm_, workers_, workers_, options_.timeout, std::function<uint64_t()>{}, [this] { poll(); }, node_);
        membership_ = everyoneLive(workers_);
        transport_->join(membership_);

        // Each worker says hello once its device holds the scene.
        result_.device_names.resize(workers_);
        hosts_.resize(workers_);
        std::set<std::string> machines;
        for (uint32_t w = 0; w < workers_; ++w) {
            MpiWorkerHello hello{};
            channel_.receive(int(w) + 1, MpiWallTag::Hello, bytesOf(hello), "a worker's hello");
            if (hello.magic != kMpiHelloMagic || hello.worker != w)
                throw std::runtime_error(fmt::format("world rank {}: not the hello of worker {}", w + 1, w));
            result_.device_names[w] = terminated(hello.device_name, sizeof hello.device_name);
            hosts_[w] = terminated(hello.host, sizeof hello.host);
            machines.insert(hosts_[w]);
            spdlog::debug("worker {}: MPI rank {} on {} (pid {}), {}", w, w + 1, hosts_[w], hello.pid, result_.device_names[w]);
        }
        channel_.setTimeout(options_.timeout);
        if (start.ranks_per_node)
            spdlog::log(startLevel(), "{} worker rank(s) ready on {} simulated machine(s) of {} world ranks each", workers_,
                        (workers_ + start.ranks_per_node) / start.ranks_per_node, start.ranks_per_node);
        else
            spdlog::log(startLevel(), "{} worker rank(s) ready on {} machine(s)", workers_, machines.size());
    }

    // A file-shared scene with a crowd: the characters' meshes go after the scene's in every
    // machine's segment, so they travel on their own (a scene block of them alone).
    SharedSegment shareCharacters()
    {
        const SceneView characters = options_.crowd->scene.view();
        const std::string name = "characters";
        SharedSegment block = owner_.create(uniqueSegmentName("characters"), sceneSegmentBytes(characters, name));
        writeSceneSegment(block.data(), block.size(), characters, name);
        return shareSegment(comm_, node_, &block, "characters", owner_);
    }

    spdlog::level::level_enum startLevel() const { return options_.quiet_start ? spdlog::level::debug : spdlog::level::info; }
    bool traced(uint64_t f) const { return tracedFrame(options_, f); }

    // Between the turns of every wait: a worker's failure ends the run with its one line.
    void poll()
    {
        if (interruptRequested() && !options_.loop) throw Interrupted("interrupted");
        MpiWorkerFailure failure{};
        if (!channel_.failureArrived(failure)) return;
        const uint32_t w = failure.worker;
        std::string who = fmt::format("worker {} (MPI rank {} on {})", w, w + 1, failure.host[0] ? failure.host : "?");
        std::string message = failure.message;
        if (failure.exit_code == kWorkerExitBadInput) throw InputError(fmt::format("{}: {}", who, message));
        if (failure.exit_code == kWorkerExitDevice) throw DeviceError(fmt::format("{}: {}", who, message));
        throw std::runtime_error(fmt::format("{} failed in frame {}: {}", who, current_frame_, message));
    }

    PublishedState stateOf(uint64_t f) const
    {
        PublishedState state{};
        state.frame = f;
        state.save = options_.save_frames.contains(f, options_.loop ? UINT64_MAX : options_.frames) ? 1 : 0;
        state.camera = path_.at(f);
        state.trace = traced(f) ? 1 : 0;
        state.membership = membership_;
        for (uint32_t t = 0; t < workers_; ++t) state.tile_owner[t] = t;  // every worker lives: each shows its own tile
        return state;
    }

    void selectFrame(uint64_t f, uint64_t during)
    {
        const int64_t begin_ns = steadyNs();
        const std::optional<double> ms = scene_.publish(f, path_.at(f), *selection_);
        if (!ms) return;
        result_.selection_ms.resize(f + 1, 0.0);
        result_.selection_ms[f] = *ms;
        if (traced(during)) traceCoordinator(TraceStep::CoordinatorSelect, f, begin_ns);
    }

    void runFrame(uint64_t f)
    {
        current_frame_ = f;
        const int64_t frame_begin = steadyNs();
        selectFrame(f, f);
        MpiFrameOrder order{};
        order.state = stateOf(f);
        std::span<const std::byte> slot = selection_->slotBytes(f);
        order.selection_bytes = slot.size();
        channel_.broadcast(bytesOf(order), "the frame order");
        // The root's bytes are only read.
        channel_.broadcast({const_cast<std::byte*>(slot.data()), slot.size()}, "the frame's selection");
        coordinatorFrameWaits(
            *transport_, f, [&] { if (options_.loop || f + 1 < options_.frames) selectFrame(f + 1, f); },
            [&](TraceStep step, int64_t begin_ns) { if (traced(f)) traceCoordinator(step, f, begin_ns); });
        collect(f);
        if (order.state.save) {
            const int64_t save_begin = steadyNs();
            saveFrame(f);
            if (traced(f)) traceCoordinator(TraceStep::CoordinatorSave, f, save_begin);
        }
        if (traced(f)) traceCoordinator(TraceStep::CoordinatorFrame, f, frame_begin);
    }

    // Every worker's report of frame f, sent before its display barrier.
    void collect(uint64_t f)
    {
        std::vector<WorkerFrameStats>& records = result_.frames.emplace_back();
        for (uint32_t w = 0; w < workers_; ++w) {
            FrameReport report{};
            channel_.receive(int(w) + 1, MpiWallTag::Report, bytesOf(report), "a worker's frame report");
            if (report.frame != f || report.epoch != membership_.epoch)
                throw std::runtime_error(fmt::format("frame {}: worker {} reported frame {} of epoch {} instead", f, w, report.frame, report.epoch));
            report.stats.worker = w;
            records.push_back(report.stats);
            // The previous frame's display wait is known only now.
            if (f > 0) result_.frames[f - 1][w].display_sync_ms = report.previous_display_sync_ms;
        }
    }

    // The tiles, each from the worker that shows it, and the wall from them.
    void saveFrame(uint64_t f)
    {
        const WallLayout& l = options_.layout;
        const size_t tile_bytes = size_t(l.tile_width) * l.tile_height * 4;
        tiles_.resize(workers_);
        for (uint32_t t = 0; t < workers_; ++t) {
            tiles_[t].resize(tile_bytes);
            channel_.receive(int(t) + 1, MpiWallTag::Tile, tiles_[t], "a saved tile");
        }
        result_.written.push_back(saveWallFrame(writer_, l, options_.out_dir, f, [&](uint32_t t) {
            return reinterpret_cast<const uint8_t*>(tiles_[t].data());
        }));
    }

    void traceCoordinator(TraceStep step, uint64_t frame, int64_t begin_ns)
    {
        coordinator_events_.push_back({begin_ns, steadyNs(), frame, uint32_t(step), uint32_t(TraceTrack::FrameLoop)});
    }

    // Each worker's events, placed on this process's clock: a worker on another machine has a
    // steady clock of its own, whose offset a round trip measures (to within half of it).
    void collectTraces()
    {
        TracedProcess coordinator;
        coordinator.pid = int(getpid());
        coordinator.name = "coordinator";
        coordinator.events = std::move(coordinator_events_);
        result_.trace.processes.push_back(std::move(coordinator));
        const uint64_t capacity = traceCapacityFor(options_);
        for (uint32_t w = 0; w < workers_; ++w) {
            const int64_t asked_ns = steadyNs();
            int64_t ping = asked_ns;
            channel_.send(int(w) + 1, MpiWallTag::ClockPing, bytesOf(ping), "a clock ping");
            MpiTraceHead head{};
            channel_.receive(int(w) + 1, MpiWallTag::ClockPing, bytesOf(head), "a worker's clock");
            const int64_t answered_ns = steadyNs();
            if (head.events > capacity) throw std::runtime_error(fmt::format("worker {}: {} trace events for a buffer of {}", w, head.events, capacity));
            std::vector<std::byte> bytes = channel_.receiveAny(int(w) + 1, MpiWallTag::Trace, capacity * sizeof(TraceEvent), "a worker's trace");
            if (bytes.size() != head.events * sizeof(TraceEvent))
                throw std::runtime_error(fmt::format("worker {}: a trace of {} bytes for {} events", w, bytes.size(), head.events));
            const int64_t offset = transport_->sameMachine(w) ? 0 : head.now_ns - (asked_ns + answered_ns) / 2;
            TracedProcess process;
            process.pid = int(head.pid);
            process.name = fmt::format("worker {} ({}, MPI rank {} on {})", w, result_.device_names[w], w + 1, hosts_[w]);
            process.sort_index = 1 + w * 1000;
            process.events.resize(head.events);
            std::memcpy(process.events.data(), bytes.data(), bytes.size());
            for (TraceEvent& e : process.events) {
                e.begin_ns -= offset;
                e.end_ns -= offset;
            }
            process.dropped = head.dropped;
            result_.trace.processes.push_back(std::move(process));
        }
        if (uint64_t dropped = result_.trace.dropped(); dropped > 0)
            spdlog::warn("trace: {} events did not fit the trace buffers and are missing (trace fewer frames with --trace-frames)", dropped);
    }

    MPI_Comm comm_;
    const WallRunOptions& options_;
    const CameraPath& path_;
    uint32_t workers_;
    uint64_t current_frame_ = 0;
    MpiWallChannel channel_;
    SegmentOwner owner_;  // the scene's segments, until every process of this machine mapped them
    WallScene scene_;
    MPI_Comm node_ = MPI_COMM_NULL;
    uint64_t capacity_ = 0;
    std::vector<uint64_t> selection_block_;  // this process's own: its slots travel by broadcast
    std::optional<PublishedSelection> selection_;
    std::optional<MpiTransport> transport_;
    Membership membership_{};
    std::vector<std::string> hosts_;
    std::vector<std::vector<std::byte>> tiles_;
    std::vector<TraceEvent> coordinator_events_;
    ImageWriter writer_;
    WallRunResult result_;
};

// The job: the world's channel, on which each wall is announced.
std::optional<MpiWallChannel> g_job;

void announce(const MpiRunAnnouncement& next)
{
    MpiRunAnnouncement copy = next;
    g_job->broadcast(bytesOf(copy), "the next wall's announcement");
}

}  // namespace

void startMpiJob()
{
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
        int provided = 0;
        if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
            throw std::runtime_error("--transport mpi: MPI_Init failed");
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank != 0) failInput("--transport mpi: `tessera` is world rank 0; ranks 1..K are `tessera-worker --mpi` (launch/mpi-wall)");
    g_job.emplace(MPI_COMM_WORLD, std::chrono::hours(1));
}

void requireMpiWorkers(uint32_t workers, bool at_least)
{
    if (!g_job) throw std::logic_error("requireMpiWorkers: startMpiJob first");
    const int size = g_job->worldSize();
    if (size == 1)
        failInput("--transport mpi: not under mpirun; run `mpirun -np 1 tessera ... : -np {} tessera-worker --mpi` (launch/mpi-wall writes it)",
                  workers);
    if (at_least ? uint64_t(size) < uint64_t(workers) + 1 : uint64_t(size) != uint64_t(workers) + 1)
        failInput("--transport mpi: {} {}-worker wall needs {}{} MPI ranks (the coordinator and a rank per worker), not {}",
                  at_least ? "the largest" : "a", workers, at_least ? "at least " : "", workers + 1, size);
}

WallRunResult runMpiWall(const WallRunOptions& options, const SceneView& scene, const std::string& scene_name, const CameraPath& path,
                         bool survive_failures, const CopiedPiece& copied)
{
    if (!g_job) throw std::logic_error("runMpiWall: startMpiJob first");
    InterruptGuard signals;
    const uint32_t workers = options.layout.workers();
    if (workers + 1 > uint32_t(g_job->worldSize()))
        failInput("--transport mpi: a {}-worker wall in a job of {} worker ranks", workers, g_job->worldSize() - 1);
    announce({kMpiAnnouncementMagic, workers, 0, survive_failures ? 1u : 0u, 0});
    // Not freed afterwards, as the channel's are not (mpi_wall_channel.cpp).
    MPI_Comm comm = MPI_COMM_NULL;
    checkMpi(MPI_Comm_split(MPI_COMM_WORLD, 0, 0, &comm), "MPI_Comm_split");
    std::optional<MpiWallRun> run;
    try {
        run.emplace(comm, options, scene, scene_name, path, copied);
        return run->run();
    } catch (...) {
        if (run) run->abandon();
        throw;
    }
}

WallRunResult runMpiWall(const WallRunOptions& options, PreparedScene&& scene, const CameraPath& path)
{
    // The scene is copied into shared memory piece by piece; a mapped cache lets each go.
    PreparedScene owned = std::move(scene);
    auto copied = [&owned](std::span<const std::byte> piece) {
        if (owned.mapped) owned.mapped->file.release(piece);
    };
    return runMpiWall(options, owned.view(), owned.scene.name, path, false, copied);
}

void endMpiJob(int exit_code)
{
    int initialized = 0, finalized = 0;
    MPI_Initialized(&initialized);
    MPI_Finalized(&finalized);
    if (!initialized || finalized) return;
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    // Alone (not under mpirun) there is nobody to end: the job just finishes.
    if (exit_code != 0 && size > 1) MPI_Abort(MPI_COMM_WORLD, exit_code);
    if (g_job && size > 1) {
        announce({kMpiAnnouncementMagic, 1, 1, 0, 0});
        g_job.reset();
    }
    MPI_Finalize();
}

}  // namespace tessera
