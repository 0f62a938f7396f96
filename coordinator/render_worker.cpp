#include "render_worker.h"

#include <unistd.h>

#include <chrono>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "transport/futex_wait.h"
#include "util/error.h"
#include "util/text.h"
#include "wall/published_selection.h"
#include "wall/render_service.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"

namespace tessera {

namespace {

// Generous: a worker's start is a device and a pipeline; a frame at full detail of a big
// scene takes lavapipe tens of seconds. Past these the worker is taken to hang.
constexpr std::chrono::seconds kStartTimeout{120};
constexpr std::chrono::seconds kFrameTimeout{600};

RenderServiceHeader& headerOf(SharedSegment& segment) { return *std::launder(static_cast<RenderServiceHeader*>(segment.data())); }

}  // namespace

RenderWorker::RenderWorker(const SceneView& scene, const std::string& scene_name, const RenderWorkerOptions& options)
    : objects_(scene.objects.size())
{
    if (scene.crowd_objects > 0) throw std::invalid_argument("RenderWorker: a scene with a crowd");
    size_t scene_bytes = sceneSegmentBytes(scene, scene_name);
    scene_.emplace(segments_.create(uniqueSegmentName("scene"), scene_bytes));
    writeSceneSegment(scene_->data(), scene_->size(), scene, scene_name);

    uint64_t capacity = PublishedSelection::capacityFor(objects_, kFullDetail);
    selection_.emplace(segments_.create(uniqueSegmentName("selection"), PublishedSelection::bytesFor(capacity)));
    PublishedSelection::initialize(selection_->data(), selection_->size(), objects_, capacity);

    size_t bytes = renderServiceBytes(options.max_width, options.max_height);
    service_.emplace(segments_.create(uniqueSegmentName("service"), bytes));
    RenderServiceHeader& header = initializeRenderService(service_->data(), bytes, options.max_width, options.max_height);
    header.device_memory = options.device_memory;
    copyName(header.scene_segment, scene_->name(), "segment");
    copyName(header.selection_segment, selection_->name(), "segment");

    spdlog::level::level_enum level = std::max(spdlog::get_level(), spdlog::level::warn);
    processes_.start(executableDirectory() + "/tessera-worker",
                     {"--serve", service_->name(), "--coordinator", std::to_string(getpid()), "--log-level",
                      std::string(spdlog::level::to_string_view(level).data())},
                     0, 0);
    // acquire: pairs with the worker's release store of its state (device_name before it).
    auto ready = [&] { return header.worker_state.load(std::memory_order_acquire) != uint32_t(ServiceWorkerState::Starting); };
    if (waitUntil(header.worker_state, ready, kStartTimeout, WaitContext{nullptr, [&] { watch("starting"); }}) != WaitResult::Ok)
        failed(fmt::format("did not start in {} s", kStartTimeout.count()));
    if (header.worker_state.load(std::memory_order_acquire) != uint32_t(ServiceWorkerState::Ready)) failed("starting");
    device_name_ = terminatedText(header.device_name, "device");
    spdlog::debug("render worker on {}", device_name_);
}

RenderWorker::~RenderWorker()
{
    if (usable_ && processes_.pid(0, 0) != 0 && !processes_.reaped(0, 0)) {
        RenderServiceHeader& header = headerOf(*service_);
        header.request.kind = uint32_t(ServiceRequestKind::Stop);
        header.request.sequence = ++sequence_;
        // SYNC POINT release: pairs with the worker's acquire of the request's sequence.
        header.request_sequence.store(uint32_t(sequence_), std::memory_order_release);
        wakeAll(header.request_sequence);
        processes_.waitAll(std::chrono::seconds(5));
    }
    processes_.killAll();
}

RenderedFrame RenderWorker::render(const Camera& camera, uint32_t w, uint32_t h, const LodSelection* lod)
{
    if (!usable_) throw std::logic_error("RenderWorker::render after the worker failed");
    RenderServiceHeader& header = headerOf(*service_);
    if (w == 0 || h == 0 || w > header.max_width || h > header.max_height)
        throw std::invalid_argument(fmt::format("RenderWorker: a {}x{} frame from a worker for {}x{}", w, h, header.max_width, header.max_height));
    ++sequence_;
    if (lod) PublishedSelection(selection_->data(), selection_->size(), objects_).publish(sequence_, *lod);
    ServiceRequest& request = header.request;
    request.kind = uint32_t(ServiceRequestKind::Frame);
    request.width = w;
    request.height = h;
    request.with_selection = lod ? 1 : 0;
    request.camera = camera;
    request.sequence = sequence_;
    // SYNC POINT release: pairs with the worker's acquire; the request and the selection before it.
    header.request_sequence.store(uint32_t(sequence_), std::memory_order_release);
    wakeAll(header.request_sequence);

    // acquire: pairs with the worker's release store of the answer's sequence.
    auto answered = [&] { return header.answer_sequence.load(std::memory_order_acquire) == uint32_t(sequence_); };
    if (waitUntil(header.answer_sequence, answered, kFrameTimeout, WaitContext{nullptr, [&] { watch("drawing"); }}) != WaitResult::Ok)
        failed(fmt::format("drew nothing for {} s", kFrameTimeout.count()));
    ServiceAnswer answer;
    std::memcpy(&answer, &header.answer, sizeof answer);
    if (answer.sequence != sequence_ || answer.status > uint32_t(ServiceAnswerStatus::Failed) || answer.tiles == 0 ||
        !(answer.gpu_ms >= 0.0) || !(answer.frame_ms >= 0.0))
        failed("answering with a damaged answer");
    std::string message = terminatedText(answer.message, "answer message");
    if (answer.status == uint32_t(ServiceAnswerStatus::BadInput)) throw InputError(message);
    if (answer.status != uint32_t(ServiceAnswerStatus::Ok)) failed("drawing");
    RenderedFrame frame{ImageRgba8(w, h), answer.tiles, answer.triangles_drawn, answer.gpu_ms, answer.frame_ms};
    std::memcpy(frame.image.pixels.data(), static_cast<const std::byte*>(service_->data()) + header.image_offset, frame.image.pixels.size());
    return frame;
}

// Called between sleeps of every wait: a Ctrl-C, or the worker's exit, ends the wait.
void RenderWorker::watch(const std::string& doing)
{
    if (interruptRequested()) {
        usable_ = false;
        throw Interrupted("interrupted");
    }
    if (std::optional<WorkerExit> exit = processes_.pollExit()) failed(doing, exit);
    if (headerOf(*service_).worker_state.load(std::memory_order_acquire) == uint32_t(ServiceWorkerState::Failed)) failed(doing);
}

void RenderWorker::failed(const std::string& doing, std::optional<WorkerExit> exit)
{
    usable_ = false;
    RenderServiceHeader& header = headerOf(*service_);
    if (header.worker_state.load(std::memory_order_acquire) == uint32_t(ServiceWorkerState::Failed)) {
        std::string message(header.answer.message, strnlen(header.answer.message, sizeof header.answer.message));
        if (header.answer.status == uint32_t(ServiceAnswerStatus::BadInput)) throw InputError(message);
        if (header.answer.status == uint32_t(ServiceAnswerStatus::DeviceError)) throw DeviceError(message);
        throw std::runtime_error(fmt::format("the render worker failed while {}: {}", doing, message));
    }
    if (!exit) exit = processes_.killAndReap(0, 0);
    throw std::runtime_error(fmt::format("the render worker (pid {}) {} while {}", exit ? exit->pid : 0,
                                         exit ? exit->describe() : "stopped", doing));
}

}  // namespace tessera
