#include "mpi_worker_link.h"

#include <mpi.h>
#include <sys/mman.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "transport/exchange_segment.h"
#include "transport/mpi_check.h"
#include "transport/mpi_segment_share.h"
#include "transport/mpi_transport.h"
#include "transport/shared_segment.h"
#include "util/logging.h"
#include "util/text.h"
#include "util/time.h"
#include "wall/display_surface.h"
#include "wall/mpi_wall_channel.h"
#include "source/cached_scene.h"
#include "source/scene_spec.h"
#include "wall/published_selection.h"
#include "wall/scene_segment.h"
#include "wall/trace_segment.h"
#include "wall_worker.h"
#include "worker_link.h"

namespace tessera {

namespace {

using namespace std::chrono_literals;

// The coordinator loads and prepares the scene before it broadcasts the run: that may take
// long for a big one, so the first wait is long too.
constexpr std::chrono::milliseconds kStartTimeout = 3600s;
// How long a failed worker waits for the coordinator to end the run before it ends it itself.
constexpr std::chrono::seconds kFailureGrace{10};

// A block of this process's own: zero pages until touched (a worker's copy of a K-tile display
// surface holds K tiles, of which it writes its own).
class PrivateBlock {
public:
    explicit PrivateBlock(size_t bytes) : bytes_(bytes)
    {
        if (bytes == 0) return;
        void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
        if (p == MAP_FAILED) throw std::runtime_error(fmt::format("cannot reserve {:.1f} MiB of memory", double(bytes) / (1 << 20)));
        data_ = static_cast<std::byte*>(p);
    }
    ~PrivateBlock()
    {
        if (data_) munmap(data_, bytes_);
    }
    PrivateBlock(const PrivateBlock&) = delete;
    PrivateBlock& operator=(const PrivateBlock&) = delete;
    std::span<std::byte> bytes() { return {data_, data_ ? bytes_ : 0}; }

private:
    std::byte* data_ = nullptr;
    size_t bytes_;
};

// The start message, checked before its sizes are used.
MpiRunStart checkedStart(const MpiRunStart& start, uint32_t worker)
{
    auto fail = [](const std::string& why) { throw std::runtime_error("the coordinator's run start: " + why); };
    if (start.magic != kMpiRunStartMagic) fail("not a Tessera run start of this version");
    if (start.run.workers == 0 || start.run.workers > kMaxWorkers || worker >= start.run.workers)
        fail(fmt::format("worker {} of {} workers", worker, start.run.workers));
    if (start.scene_objects == 0 || start.selection_capacity == 0 ||
        start.selection_capacity > PublishedSelection::capacityFor(start.scene_objects, UINT64_MAX))
        fail(fmt::format("a selection of {} records for {} objects", start.selection_capacity, start.scene_objects));
    if (start.trace_capacity > (uint64_t(1) << 24)) fail(fmt::format("{} trace events a worker", start.trace_capacity));
    // What this link sizes its blocks and waits by; the worker checks the rest of the run.
    if (start.run.tile_width == 0 || start.run.tile_height == 0 || start.run.tile_width > 65536 || start.run.tile_height > 65536)
        fail(fmt::format("tiles of {}x{}", start.run.tile_width, start.run.tile_height));
    if (start.run.timeout_ms <= 0) fail("a timeout of 0");
    if (start.crowd > 1) fail(fmt::format("crowd {}", start.crowd));
    if (start.scene_from_file > 1) fail(fmt::format("scene from file {}", start.scene_from_file));
    if (start.machine_rings > 1) fail(fmt::format("machine rings {}", start.machine_rings));
    if (start.ranks_per_node > kMaxWorkers + 1) fail(fmt::format("simulated machines of {} ranks", start.ranks_per_node));
    terminatedText(start.scene_file, "scene file");
    terminatedText(start.scene_name, "scene name");
    return start;
}

class MpiWorkerLink final : public WorkerLink {
public:
    // `comm`: the wall's communicator (the coordinator its rank 0), on which this process is `rank`.
    MpiWorkerLink(MPI_Comm comm, int rank)
        : comm_(comm),
          worker_(uint32_t(rank - 1)),
          channel_(comm, kStartTimeout, [this] { checkAbort(); }),
          start_(receiveStart()),
          control_(sizeof(RunControl)),
          node_(wallNodeCommunicator(comm_, start_.ranks_per_node)),
          scene_(sceneCopy()),
          crowd_(start_.crowd ? std::optional(shareSegment(comm_, node_, nullptr, "crowd", machine_segments_)) : std::nullopt),
          machine_rings_(start_.machine_rings ? std::optional(machineRings()) : std::nullopt),
          selection_(PublishedSelection::bytesFor(start_.selection_capacity)),
          display_(DisplaySurface::bytesFor(start_.run.workers, start_.run.tile_width, start_.run.tile_height)),
          trace_(start_.trace_capacity ? TraceSegment::bytesFor(start_.run.workers, start_.trace_capacity) : 0)
    {
        // Every process of this machine has mapped its copies: the names can go, so that a job
        // ended by a kill leaves nothing in /dev/shm (the mappings stay).
        checkMpi(MPI_Barrier(node_), "MPI_Barrier");
        machine_segments_.removeAll();
        channel_.setTimeout(std::chrono::milliseconds(start_.run.timeout_ms));
        RunControl* control = new (control_.bytes().data()) RunControl{};
        control->run = start_.run;
        if (control->run.balance_threads == 0) control->run.balance_threads = defaultBalanceThreads();
        for (uint32_t w = 0; w < start_.run.workers; ++w) {
            WorkerReport& report = control->reports[w][0];
            report.rank = w;
            report.incarnation = 0;
            report.magic = kWorkerReportMagic;
        }
        PublishedSelection::initialize(selection_.bytes().data(), selection_.bytes().size(), start_.scene_objects, start_.selection_capacity);
        selection_copy_.emplace(selection_.bytes().data(), selection_.bytes().size(), start_.scene_objects);
        DisplaySurface::initialize(display_.bytes().data(), display_.bytes().size(), start_.run.workers, start_.run.tile_width,
                                   start_.run.tile_height);
        display_view_.emplace(display_.bytes().data(), display_.bytes().size(), start_.run.workers, start_.run.tile_width,
                              start_.run.tile_height);
        if (start_.trace_capacity) {
            TraceSegment::initialize(trace_.bytes().data(), trace_.bytes().size(), start_.run.workers, start_.trace_capacity);
            TraceSegment(trace_.bytes().data(), trace_.bytes().size(), start_.run.workers).prepareSlot(worker_, 0);
        }
        transport_.emplace(comm_, start_.run.workers, worker_, std::chrono::milliseconds(start_.run.timeout_ms),
                           std::function<uint64_t()>{}, std::function<void()>{}, node_);
        if (machine_rings_) transport_->useMachineRings(machine_rings_->data(), machine_rings_->size());
        reports_.resize(start_.run.workers);
    }

    RunControl& control() override { return *reinterpret_cast<RunControl*>(control_.bytes().data()); }
    const char* controlSource() const override { return "the coordinator's run start"; }
    std::span<const std::byte> sceneBlock() override { return {static_cast<const std::byte*>(scene_.data()), scene_.size()}; }
    std::span<const std::byte> crowdBlock() override
    {
        return crowd_ ? std::span<const std::byte>(static_cast<const std::byte*>(crowd_->data()), crowd_->size()) : std::span<const std::byte>{};
    }
    std::span<std::byte> selectionBlock() override { return selection_.bytes(); }
    std::span<std::byte> displayBlock() override { return display_.bytes(); }
    std::span<std::byte> traceBlock() override { return trace_.bytes(); }
    Transport& transport() override { return *transport_; }
    void beat() override {}  // nobody watches a heartbeat across machines: the waits time out
    bool aborted() override { return transport_ && transport_->aborted(); }

    bool currentState(PublishedState&, uint64_t&) override { return false; }

    PublishedState nextState(uint64_t& sequence) override
    {
        if (!said_hello_) sayHello();
        MpiFrameOrder order{};
        channel_.broadcast(bytesOf(order), "the coordinator's next frame");
        if (order.selection_bytes > selection_.bytes().size())
            throw std::runtime_error(fmt::format("frame {}: a selection of {} bytes", order.state.frame, order.selection_bytes));
        if (order.selection_bytes > 0) {
            received_slot_.resize(order.selection_bytes);
            channel_.broadcast(received_slot_, "the frame's selection");
            selection_copy_->copySlot(order.state.frame, received_slot_);
        }
        publishState(control().published, order.state);
        ++sequence;
        return order.state;
    }

    void shareReports(const Membership& membership, uint64_t frame) override
    {
        RunControl& c = control();
        channel_.allgatherWorkers(bytesOf(c.reports[worker_][0].frames[frame % 2]),
                                  {reinterpret_cast<std::byte*>(reports_.data()), reports_.size() * sizeof(FrameReport)},
                                  "the workers' frame reports");
        // Read like any peer's report: peerReport checks its frame and epoch before use.
        for (uint32_t w = 0; w < membership.ranks; ++w)
            if (w != worker_) c.reports[w][0].frames[frame % 2] = reports_[w];
    }

    void frameShown(const PublishedState& state, std::span<const uint32_t> tiles) override
    {
        // Posted, not waited for: the coordinator receives them after the display barrier.
        const FrameReport& report = control().reports[worker_][0].frames[state.frame % 2];
        post(MpiWallTag::Report, bytesOf(report));
        if (!state.save) return;
        const size_t tile_bytes = size_t(start_.run.tile_width) * start_.run.tile_height * 4;
        for (uint32_t t : tiles) post(MpiWallTag::Tile, {reinterpret_cast<const std::byte*>(display_view_->buffer(t, state.display_parity[t])), tile_bytes});
    }

    // After the frame loop: this worker's trace events to the coordinator, every post
    // completed (MPI_Finalize must not find any in flight).
    void finish()
    {
        if (start_.trace_capacity) {
            TraceSegment traces(trace_.bytes().data(), trace_.bytes().size(), start_.run.workers);
            const TraceSlotHeader* slot = traces.slot(worker_, 0);
            std::span<const TraceEvent> events = slot ? traces.events(*slot) : std::span<const TraceEvent>{};
            int64_t ping = 0;
            channel_.receive(0, MpiWallTag::ClockPing, bytesOf(ping), "the coordinator's clock ping");
            MpiTraceHead head{steadyNs(), slot ? slot->dropped.load(std::memory_order_relaxed) : 0, events.size(), uint32_t(getpid()), 0};
            channel_.send(0, MpiWallTag::ClockPing, bytesOf(head), "the answer to the clock ping");
            post(MpiWallTag::Trace, {reinterpret_cast<const std::byte*>(events.data()), events.size_bytes()});
        }
        completePosts();
    }

    // Tells the coordinator why this worker cannot go on (waited for until MPI has it).
    void sendFailure(int exit_code, const std::string& message)
    {
        MpiWorkerFailure failure{};
        failure.magic = kMpiFailureMagic;
        failure.worker = worker_;
        failure.exit_code = exit_code;
        copyProcessorName(failure.host);
        copyText(failure.message, message);
        try {
            channel_.send(0, MpiWallTag::Failure, bytesOf(failure), "this worker's failure");
        } catch (const std::exception& e) {
            spdlog::error("could not tell the coordinator: {}", e.what());
        }
    }

    ~MpiWorkerLink() override
    {
        // Posts a failed wall left unfinished: MPI may still read their bytes, so they live
        // as long as the process.
        static std::vector<Post> unfinished;
        for (Post& p : posts_) unfinished.push_back(std::move(p));
        if (node_ != MPI_COMM_NULL) MPI_Comm_free(&node_);
    }

private:
    MPI_Comm channelComm() { return channel_.comm(); }

    // This machine's cores shared among its workers (the coordinator, when here, not counted).
    uint32_t defaultBalanceThreads() const
    {
        int size = 0, first = 0, first_world = 0;
        checkMpi(MPI_Comm_size(node_, &size), "MPI_Comm_size");
        MPI_Group node_group = MPI_GROUP_NULL, world_group = MPI_GROUP_NULL;
        checkMpi(MPI_Comm_group(node_, &node_group), "MPI_Comm_group");
        checkMpi(MPI_Comm_group(comm_, &world_group), "MPI_Comm_group");
        checkMpi(MPI_Group_translate_ranks(node_group, 1, &first, world_group, &first_world), "MPI_Group_translate_ranks");
        MPI_Group_free(&node_group);
        MPI_Group_free(&world_group);
        const uint32_t workers_here = uint32_t(std::max(1, size - (first_world == 0 ? 1 : 0)));
        return std::max(1u, std::thread::hardware_concurrency() / workers_here);
    }

    MpiRunStart receiveStart()
    {
        MpiRunStart start{};
        channel_.broadcast(bytesOf(start), "the coordinator's run start");
        return checkedStart(start, worker_);
    }

    // This machine's copy of the scene: broadcast from the coordinator, or read by the
    // machine's leader from the cache file the coordinator names.
    SharedSegment sceneCopy()
    {
        if (!start_.scene_from_file) return shareSegment(comm_, node_, nullptr, "scene", machine_segments_);
        std::optional<SharedSegment> characters;
        if (start_.crowd) characters.emplace(shareSegment(comm_, node_, nullptr, "characters", machine_segments_));
        return shareWithinMachine(node_, [&] { return sceneFromFile(characters ? &*characters : nullptr); });
    }

    SharedSegment sceneFromFile(const SharedSegment* characters)
    {
        const std::string file = terminatedText(start_.scene_file, "scene file");
        const std::string name = terminatedText(start_.scene_name, "scene name");
        spdlog::info("reading the scene from {} for this machine", file);
        SceneCachePolicy policy;
        policy.map_geometry = true;
        PreparedScene prepared = prepareScene(parseSceneSpec(file), policy);
        // Its spans are checked to lie inside the block; its meshes, once in this machine's
        // scene segment, are checked with everything else when each worker reads it.
        const SceneView extra = characters ? viewSceneSegment(characters->data(), characters->size()).view : SceneView{};
        const size_t bytes = sceneSegmentBytes(prepared.view(), name, extra);
        if (bytes != start_.scene_bytes)
            throw std::runtime_error(fmt::format("{} on this machine is not the coordinator's scene ({} bytes in memory against {})", file,
                                                 bytes, start_.scene_bytes));
        SharedSegment segment = machine_segments_.create(uniqueSegmentName("scene"), bytes);
        writeSceneSegment(segment.data(), segment.size(), prepared.view(), name, {}, extra);
        if (sceneSegmentHash(segment.data(), segment.size()) != start_.scene_hash)
            throw std::runtime_error(fmt::format("{} on this machine is not the coordinator's scene (its bytes differ)", file));
        return segment;
    }

    // The exchange block of this machine's workers (the fast path within a machine), made by
    // their first and mapped by the others, read-write: each writes its own slot's rings.
    SharedSegment machineRings()
    {
        // The workers of this machine, grouped as node_ groups the wall (simulated machines too).
        MPI_Comm workers = MPI_COMM_NULL;
        if (start_.ranks_per_node == 0)
            checkMpi(MPI_Comm_split_type(channel_.workersComm(), MPI_COMM_TYPE_SHARED, int(worker_), MPI_INFO_NULL, &workers),
                     "MPI_Comm_split_type");
        else
            checkMpi(MPI_Comm_split(channel_.workersComm(), int((worker_ + 1) / start_.ranks_per_node), int(worker_), &workers),
                     "MPI_Comm_split");
        const uint32_t k = start_.run.workers;
        const uint64_t ring = ringBytesFor(k, uint64_t(start_.run.tile_width) * start_.run.tile_height * 4);
        SharedSegment shared = shareWithinMachine(
            workers,
            [&] {
                SharedSegment block = machine_segments_.create(uniqueSegmentName("exchange"), ExchangeSegment::bytesFor(k, ring));
                ExchangeSegment::initialize(block.data(), block.size(), k, ring, std::chrono::milliseconds(start_.run.timeout_ms));
                ExchangeSegment segment(block.data(), block.size());
                for (uint32_t w = 0; w < k; ++w) segment.prepareSlot(w, 0);
                return block;
            },
            SharedSegment::Access::ReadWrite);
        checkMpi(MPI_Comm_free(&workers), "MPI_Comm_free");
        return shared;
    }

    void checkAbort()
    {
        if (transport_ && transport_->aborted()) throw SyncError("the run was aborted");
    }

    void sayHello()
    {
        MpiWorkerHello hello{};
        hello.magic = kMpiHelloMagic;
        hello.worker = worker_;
        hello.pid = uint32_t(getpid());
        const WorkerReport& report = control().reports[worker_][0];
        std::memcpy(hello.device_name, report.device_name, sizeof hello.device_name);
        copyProcessorName(hello.host);
        post(MpiWallTag::Hello, bytesOf(hello));
        said_hello_ = true;
    }

    struct Post {
        std::vector<std::byte> bytes;
        MPI_Request request = MPI_REQUEST_NULL;
    };

    void post(MpiWallTag tag, std::span<const std::byte> bytes)
    {
        completePosts(false);
        Post& p = posts_.emplace_back();
        p.bytes.assign(bytes.begin(), bytes.end());
        checkMpi(MPI_Isend(p.bytes.data(), int(p.bytes.size()), MPI_BYTE, 0, int(tag), channelComm(), &p.request), "MPI_Isend");
    }

    // Drops the posts MPI is done with; with `wait`, waits for all (within the run's timeout).
    void completePosts(bool wait = true)
    {
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(start_.run.timeout_ms);
        for (;;) {
            std::erase_if(posts_, [](Post& p) {
                int done = 0;
                checkMpi(MPI_Test(&p.request, &done, MPI_STATUS_IGNORE), "MPI_Test");
                return done != 0;
            });
            if (!wait || posts_.empty()) return;
            checkAbort();
            if (std::chrono::steady_clock::now() > deadline) throw SyncError("timed out sending to the coordinator");
            std::this_thread::sleep_for(200us);
        }
    }

    MPI_Comm comm_;
    uint32_t worker_;
    MpiWallChannel channel_;
    MpiRunStart start_;
    PrivateBlock control_;
    MPI_Comm node_;
    SegmentOwner machine_segments_;  // the copies this process leads for its machine, until all mapped them
    SharedSegment scene_;
    std::optional<SharedSegment> crowd_;
    std::optional<SharedSegment> machine_rings_;  // the machine's exchange block (MpiRunStart::machine_rings)
    PrivateBlock selection_;
    std::optional<PublishedSelection> selection_copy_;
    PrivateBlock display_;
    std::optional<DisplaySurface> display_view_;
    PrivateBlock trace_;
    std::optional<MpiTransport> transport_;
    std::vector<FrameReport> reports_;  // the last all-gather, by worker
    std::vector<std::byte> received_slot_;
    std::vector<Post> posts_;
    bool said_hello_ = false;
};

// One wall of the job on its communicator; returns this worker's exit code for it, and throws
// when its start failed. A failure is told to the coordinator, which ends the job or, with
// `survive` (a study), that wall alone.
int runMpiWall(MPI_Comm wall, int rank, bool survive)
{
    // Its start is collective calls that cannot be abandoned: a failure there ends the job.
    std::optional<MpiWorkerLink> link;
    link.emplace(wall, rank);
    int code = kWorkerExitOk;
    std::string message;
    try {
        code = runWallWorker(*link, uint32_t(rank - 1), 0);
        const WorkerReport& report = link->control().reports[rank - 1][0];
        message.assign(report.message, strnlen(report.message, sizeof report.message));
        if (code == kWorkerExitOk) link->finish();
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        code = kWorkerExitFailed;
        message = e.what();
    }
    // An abort by someone else is theirs to report.
    if (code != kWorkerExitOk && code != kWorkerExitAborted) link->sendFailure(code, message);
    if (code == kWorkerExitAborted && survive) return kWorkerExitOk;
    return code;
}

}  // namespace

int runMpiWallWorker(const std::string& log_level)
{
    int provided = 0;
    if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return kWorkerExitFailed;
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    initLogging(fmt::format("worker {}", rank - 1), log_level);
    if (rank == 0) {
        spdlog::error("tessera-worker --mpi is a worker rank: world rank 0 is `tessera render --transport mpi`");
        MPI_Abort(MPI_COMM_WORLD, kWorkerExitBadInput);
        return kWorkerExitBadInput;
    }
    int code = kWorkerExitOk;
    try {
        // The walls of the job, one after another, each announced on the world's channel.
        MpiWallChannel job(MPI_COMM_WORLD, kStartTimeout);
        for (;;) {
            MpiRunAnnouncement next{};
            job.broadcast(bytesOf(next), "the coordinator's next wall");
            if (next.magic != kMpiAnnouncementMagic || next.workers == 0 || next.workers >= uint32_t(job.worldSize()))
                throw std::runtime_error(fmt::format("the coordinator's announcement of a wall of {} workers", next.workers));
            if (next.stop) break;
            MPI_Comm wall = MPI_COMM_NULL;
            checkMpi(MPI_Comm_split(MPI_COMM_WORLD, uint32_t(rank) <= next.workers ? 0 : MPI_UNDEFINED, rank, &wall), "MPI_Comm_split");
            if (wall == MPI_COMM_NULL) continue;  // this wall has fewer workers than the job has
            // Not freed afterwards, as the channel's are not (mpi_wall_channel.cpp).
            code = runMpiWall(wall, rank, next.survive_failures != 0);
            if (code != kWorkerExitOk && next.survive_failures == 0) break;
            code = kWorkerExitOk;
        }
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        code = kWorkerExitFailed;
    }
    if (code != kWorkerExitOk) {
        // The coordinator ends the job once it has this worker's failure (or its own); the
        // worker waits for that, and ends the job itself should it not come.
        std::this_thread::sleep_for(kFailureGrace);
        MPI_Abort(MPI_COMM_WORLD, code);
        return code;
    }
    MPI_Finalize();
    return kWorkerExitOk;
}

}  // namespace tessera
