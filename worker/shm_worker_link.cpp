#include "shm_worker_link.h"

#include <unistd.h>

#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "transport/shared_segment.h"
#include "transport/shm_transport.h"
#include "util/text.h"
#include "wall_worker.h"
#include "worker_link.h"

namespace tessera {

namespace {

std::span<std::byte> bytesOf(SharedSegment& segment) { return {static_cast<std::byte*>(segment.data()), segment.size()}; }

SharedSegment openControl(const std::string& name)
{
    SharedSegment segment = SharedSegment::open(name, SharedSegment::Access::ReadWrite);
    if (segment.size() < sizeof(RunControl)) throw std::runtime_error(fmt::format("{}: too small for a run control block", name));
    // The names of the other segments are read before the worker checks the rest.
    const RunDescription& run = static_cast<const RunControl*>(segment.data())->run;
    if (run.magic != kRunControlMagic || run.version != kRunControlVersion)
        throw std::runtime_error(fmt::format("{}: not a Tessera run control block of this version", name));
    return segment;
}

// A segment named in the control block; its name is checked before use.
SharedSegment openNamed(const char (&name)[128], const char* what, SharedSegment::Access access)
{
    return SharedSegment::open(terminatedText(name, what), access);
}

std::optional<SharedSegment> openOptional(const char (&name)[128], const char* what, SharedSegment::Access access)
{
    if (terminatedText(name, what).empty()) return std::nullopt;
    return openNamed(name, what, access);
}

class ShmWorkerLink final : public WorkerLink {
public:
    ShmWorkerLink(const std::string& control_segment, uint32_t rank, uint32_t incarnation, uint32_t coordinator_pid)
        : coordinator_pid_(coordinator_pid),
          control_segment_(openControl(control_segment)),
          source_("segment " + control_segment),
          control_(static_cast<RunControl*>(control_segment_.data())),
          scene_(openNamed(control_->run.scene_segment, "scene segment", SharedSegment::Access::ReadOnly)),
          crowd_(openOptional(control_->run.crowd_segment, "crowd segment", SharedSegment::Access::ReadOnly)),
          selection_(openNamed(control_->run.selection_segment, "selection segment", SharedSegment::Access::ReadOnly)),
          exchange_(openNamed(control_->run.exchange_segment, "exchange segment", SharedSegment::Access::ReadWrite)),
          display_(openNamed(control_->run.display_segment, "display segment", SharedSegment::Access::ReadWrite)),
          trace_(openOptional(control_->run.trace_segment, "trace segment", SharedSegment::Access::ReadWrite)),
          transport_(exchange_.data(), exchange_.size(), rank, incarnation, &control_->published.epoch, [this] { checkCoordinator(); })
    {
        if (transport_.ranks() != control_->run.workers)
            throw std::runtime_error(fmt::format("the exchange has {} ranks for {} workers", transport_.ranks(), control_->run.workers));
    }

    RunControl& control() override { return *control_; }
    const char* controlSource() const override { return source_.c_str(); }
    std::span<const std::byte> sceneBlock() override { return bytesOf(scene_); }
    std::span<const std::byte> crowdBlock() override { return crowd_ ? bytesOf(*crowd_) : std::span<std::byte>{}; }
    // Read-only mappings: the worker only reads them, whatever the span's type says.
    std::span<std::byte> selectionBlock() override { return bytesOf(selection_); }
    std::span<std::byte> displayBlock() override { return bytesOf(display_); }
    std::span<std::byte> traceBlock() override { return trace_ ? bytesOf(*trace_) : std::span<std::byte>{}; }
    Transport& transport() override { return transport_; }
    void beat() override { transport_.beat(); }
    bool aborted() override { return transport_.aborted(); }

    bool currentState(PublishedState& state, uint64_t& sequence) override
    {
        state = readState(control_->published, sequence);
        return sequence != 0;
    }

    // As long as the coordinator shows signs of life (a linger, a wait for restarts), without
    // a time limit.
    PublishedState nextState(uint64_t& sequence) override
    {
        uint64_t seen = sequence;
        for (;;) {
            uint64_t beat = control_->published.coordinator_beat.load(std::memory_order_relaxed);
            try {
                transport_.waitFor([&] { return control_->published.sequence.load(std::memory_order_acquire) != seen; },
                                   "the coordinator's next frame");
                return readState(control_->published, sequence);
            } catch (const SyncError&) {
                if (transport_.aborted() || control_->published.coordinator_beat.load(std::memory_order_relaxed) == beat) throw;
            }
        }
    }

    // The peers' reports are in the control segment already, and the coordinator maps the
    // display buffers.
    void shareReports(const Membership&, uint64_t) override {}
    void frameShown(const PublishedState&, std::span<const uint32_t>) override {}

private:
    // A worker whose coordinator is gone must not wait for it (PR_SET_PDEATHSIG covers most
    // cases; this covers a coordinator that died before the worker set it).
    void checkCoordinator() const
    {
        if (uint32_t(getppid()) != coordinator_pid_) throw std::runtime_error("the coordinator has exited");
    }

    uint32_t coordinator_pid_;
    SharedSegment control_segment_;
    std::string source_;
    RunControl* control_;
    SharedSegment scene_;
    std::optional<SharedSegment> crowd_;
    SharedSegment selection_;
    SharedSegment exchange_;
    SharedSegment display_;
    std::optional<SharedSegment> trace_;
    ShmTransport transport_;
};

}  // namespace

int runShmWallWorker(const std::string& control_segment, uint32_t rank, uint32_t incarnation, uint32_t coordinator_pid)
{
    std::optional<ShmWorkerLink> link;
    try {
        link.emplace(control_segment, rank, incarnation, coordinator_pid);
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return kWorkerExitFailed;
    }
    return runWallWorker(*link, rank, incarnation);
}

}  // namespace tessera
