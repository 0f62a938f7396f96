#include "render_service_worker.h"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "renderer.h"
#include "tiled_render.h"
#include "transport/futex_wait.h"
#include "transport/shared_segment.h"
#include "util/error.h"
#include "util/text.h"
#include "util/time.h"
#include "wall/published_selection.h"
#include "wall/render_service.h"
#include "wall/run_control.h"
#include "wall/scene_segment.h"

namespace tessera {

namespace {

// How long a wait for the next request sleeps between checks that the coordinator still runs.
constexpr std::chrono::milliseconds kRequestWait{1000};

class RenderServiceWorker {
public:
    RenderServiceWorker(SharedSegment& segment, RenderServiceHeader& header, uint32_t coordinator_pid)
        : coordinator_pid_(coordinator_pid),
          segment_(segment),
          header_(header),
          scene_segment_(SharedSegment::open(terminatedText(header_.scene_segment, "scene segment"), SharedSegment::Access::ReadOnly)),
          scene_(readSceneSegment(scene_segment_.data(), scene_segment_.size())),
          selection_segment_(SharedSegment::open(terminatedText(header_.selection_segment, "selection segment"), SharedSegment::Access::ReadOnly)),
          selection_(selection_segment_.data(), selection_segment_.size(), scene_.view.objects.size()),
          renderer_(rendererOptions(header_))
    {
        if (scene_.view.crowd_objects > 0) throw std::runtime_error("render service: a scene with a crowd (the service draws static scenes)");
        renderer_.setScene(scene_.view);
        copyText(header_.device_name, renderer_.deviceName());
        // SYNC POINT release: pairs with the coordinator's acquire of the state; device_name before it.
        header_.worker_state.store(uint32_t(ServiceWorkerState::Ready), std::memory_order_release);
        wakeAll(header_.worker_state);
        spdlog::debug("render service ready on {}", renderer_.deviceName());
    }

    // Answers requests until a Stop. Throws when it cannot go on.
    void run()
    {
        for (uint32_t answered = 0;;) {
            waitForRequest(answered);
            ServiceRequest request = checkedRequest(header_);
            if (uint32_t(request.sequence) != answered + 1) throw std::runtime_error(fmt::format("render request {} after {}", request.sequence, answered));
            answered = uint32_t(request.sequence);
            if (request.kind == uint32_t(ServiceRequestKind::Stop)) return;
            answer(request, draw(request));
        }
    }

private:
    struct Drawn {
        ServiceAnswerStatus status = ServiceAnswerStatus::Ok;
        std::string message;
        uint32_t tiles = 0;
        uint64_t triangles = 0;
        double gpu_ms = 0.0;
        double frame_ms = 0.0;  // the worker's wall time for the whole request
    };

    static RendererOptions rendererOptions(const RenderServiceHeader& header)
    {
        RendererOptions options;
        options.validation = header.validation != 0;
        options.device_memory = header.device_memory;
        return options;
    }

    void waitForRequest(uint32_t answered)
    {
        for (;;) {
            // acquire: pairs with the coordinator's release store of the request's sequence.
            auto ready = [&] { return header_.request_sequence.load(std::memory_order_acquire) != answered; };
            if (waitUntil(header_.request_sequence, ready, kRequestWait, WaitContext{}) == WaitResult::Ok) return;
            if (uint32_t(getppid()) != coordinator_pid_) throw std::runtime_error("the coordinator has exited");
        }
    }

    Drawn draw(const ServiceRequest& request)
    {
        Drawn drawn;
        auto start = SteadyClock::now();
        try {
            if (request.with_selection) {
                selection_.read(request.sequence, scene_.view, request.width, request.height, lod_);
                TiledFrame frame = renderInTiles(renderer_, request.camera, request.width, request.height, lod_);
                image_ = std::move(frame.image);
                drawn.tiles = frame.tiles;
                drawn.triangles = frame.triangles_drawn;
                drawn.gpu_ms = frame.gpu_ms;
            } else {
                image_ = renderer_.render(request.camera, request.width, request.height, {0, 0, request.width, request.height});
                drawn.tiles = 1;
                drawn.triangles = renderer_.lastStats().triangles_drawn;
                drawn.gpu_ms = renderer_.lastStats().gpu_ms;
            }
        } catch (const InputError& e) {
            drawn.status = ServiceAnswerStatus::BadInput;
            drawn.message = e.what();
        }
        if (renderer_.validationMessages() > 0)
            throw std::runtime_error(fmt::format("{} Vulkan validation message(s) reported", renderer_.validationMessages()));
        drawn.frame_ms = msSince(start);
        return drawn;
    }

    void answer(const ServiceRequest& request, const Drawn& drawn)
    {
        ServiceAnswer& a = header_.answer;
        if (drawn.status == ServiceAnswerStatus::Ok) {
            auto* pixels = static_cast<std::byte*>(segment_.data()) + header_.image_offset;
            std::memcpy(pixels, image_.pixels.data(), image_.pixels.size());
        }
        a.sequence = request.sequence;
        a.status = uint32_t(drawn.status);
        a.tiles = drawn.tiles;
        a.triangles_drawn = drawn.triangles;
        a.gpu_ms = drawn.gpu_ms;
        a.frame_ms = drawn.frame_ms;
        copyText(a.message, drawn.message);
        // SYNC POINT release: pairs with the coordinator's acquire; the image and the answer before it.
        header_.answer_sequence.store(uint32_t(request.sequence), std::memory_order_release);
        wakeAll(header_.answer_sequence);
    }

    uint32_t coordinator_pid_;
    SharedSegment& segment_;
    RenderServiceHeader& header_;
    SharedSegment scene_segment_;
    MappedScene scene_;
    SharedSegment selection_segment_;
    PublishedSelection selection_;
    Renderer renderer_;
    LodSelection lod_;
    ImageRgba8 image_;
};

// Why the worker stops, for the coordinator, which reports it.
void reportFailure(RenderServiceHeader& header, ServiceAnswerStatus status, const std::string& message)
{
    copyText(header.answer.message, message);
    header.answer.status = uint32_t(status);
    // SYNC POINT release: pairs with the coordinator's acquire of the state; the message before it.
    header.worker_state.store(uint32_t(ServiceWorkerState::Failed), std::memory_order_release);
    wakeAll(header.worker_state);
}

}  // namespace

int runRenderService(const std::string& segment_name, uint32_t coordinator_pid)
{
    std::optional<SharedSegment> segment;
    RenderServiceHeader* header = nullptr;
    auto fail = [&](const std::exception& e, ServiceAnswerStatus status, int code) {
        spdlog::error("{}", e.what());
        if (header) reportFailure(*header, status, e.what());
        return code;
    };
    try {
        segment.emplace(SharedSegment::open(segment_name, SharedSegment::Access::ReadWrite));
        header = &checkedRenderService(segment->data(), segment->size());
        RenderServiceWorker worker(*segment, *header, coordinator_pid);
        worker.run();
        return kWorkerExitOk;
    } catch (const InputError& e) {
        return fail(e, ServiceAnswerStatus::BadInput, kWorkerExitBadInput);
    } catch (const DeviceError& e) {
        return fail(e, ServiceAnswerStatus::DeviceError, kWorkerExitDevice);
    } catch (const std::exception& e) {
        return fail(e, ServiceAnswerStatus::Failed, kWorkerExitFailed);
    }
}

}  // namespace tessera
