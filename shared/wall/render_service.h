#pragma once
// The render service's segment: how a command of the coordinator that needs pictures (the
// benches) has a worker process draw them, so that no device is ever opened in the
// coordinator and a driver crash takes down only the worker.
//
// The coordinator owns the scene (a scene segment, wall/scene_segment.h), the camera and the
// LOD selection (a selection segment, wall/published_selection.h); it starts one
// `tessera-worker --serve SEGMENT` and asks it for frames, one request at a time:
//
//   RenderServiceHeader  written by the coordinator before the worker starts, read-only after
//   ServiceRequest       the coordinator's: written while no request is outstanding
//   ServiceAnswer        the worker's: written while a request is outstanding
//   the image            the worker's: the answered frame's W x H RGBA8 pixels, row by row
//
// Orders: the coordinator writes the request (and the selection of frame `sequence`), then
// stores `request_sequence` (release), and wakes it; the worker loads it (acquire: pairs with
// that store), reads the request, draws, writes the image and the answer, then stores
// `answer_sequence` (release) and wakes it; the coordinator loads that (acquire: pairs with the
// worker's store) before it reads the answer or the image. `worker_state` is the worker's:
// Ready (release) once its device and scene are set up, Failed (release) after writing the
// answer's message when it cannot go on; the coordinator loads it with acquire.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "scene/camera.h"

namespace tessera {

inline constexpr uint64_t kRenderServiceMagic = 0x31565253'53455454ull;  // "TTESSRV1"
inline constexpr uint32_t kRenderServiceVersion = 1;

enum class ServiceRequestKind : uint32_t { Frame = 0, Stop = 1 };
enum class ServiceWorkerState : uint32_t { Starting = 0, Ready = 1, Failed = 2 };
enum class ServiceAnswerStatus : uint32_t {
    Ok = 0,
    BadInput = 1,     // the request cannot be drawn as asked (InputError); the worker goes on
    DeviceError = 2,  // the device cannot do it (util/error.h DeviceError)
    Failed = 3,       // anything else; the worker stops
};

struct ServiceRequest {
    uint32_t kind;  // ServiceRequestKind
    uint32_t width, height;  // the screen, at most the header's max_width x max_height
    // 1: draw the selection the selection segment holds for frame `sequence`, in the fewest of
    // 1, 4, 16, ... tiles whose geometry fits the device; 0: everything at full detail in one.
    uint32_t with_selection;
    Camera camera;
    uint64_t sequence;  // the request's number: 1, 2, 3, ...
};

struct ServiceAnswer {
    uint64_t sequence;  // the request it answers
    uint32_t status;    // ServiceAnswerStatus
    uint32_t tiles;     // how many the frame was drawn in
    uint64_t triangles_drawn;
    double gpu_ms;      // the device's timestamps, summed over the tiles (0 without timestamps)
    double frame_ms;    // the worker's wall time for the whole frame
    char message[512];  // terminated: why the request failed
};

struct RenderServiceHeader {
    uint64_t magic;
    uint32_t version;
    uint32_t validation;  // 1: the Khronos validation layer, and any message it prints fails the worker
    uint32_t max_width, max_height;
    uint64_t image_offset;   // from the start of the segment, 64-byte aligned
    uint64_t image_bytes;    // max_width * max_height * 4
    uint64_t device_memory;  // bytes the worker's renderer may take; 0: what the device reports
    char scene_segment[128];      // terminated names
    char selection_segment[128];
    char device_name[128];  // the worker's, written before it stores Ready
    ServiceRequest request;
    ServiceAnswer answer;
    std::atomic<uint32_t> request_sequence;  // low 32 bits of request.sequence
    std::atomic<uint32_t> answer_sequence;   // low 32 bits of answer.sequence
    std::atomic<uint32_t> worker_state;      // ServiceWorkerState
};
static_assert(std::is_standard_layout_v<RenderServiceHeader> && std::is_trivially_destructible_v<RenderServiceHeader>);
static_assert(std::atomic<uint32_t>::is_always_lock_free);

// Bytes of a segment for frames up to max_width x max_height (each 1 to 32768).
size_t renderServiceBytes(uint32_t max_width, uint32_t max_height);
// Lays the header out in `memory` (renderServiceBytes(...) bytes, zeroed); names must fit.
RenderServiceHeader& initializeRenderService(void* memory, size_t bytes, uint32_t max_width, uint32_t max_height);
// The worker's view of a segment it mapped: checks the magic, the version, the sizes against
// `bytes`, the names' termination; throws std::runtime_error naming what is wrong.
RenderServiceHeader& checkedRenderService(void* memory, size_t bytes);
// A request copied out of the header, checked against it: a known kind, a screen inside the
// capacity, a finite camera. Throws std::runtime_error otherwise.
ServiceRequest checkedRequest(const RenderServiceHeader& header);

}  // namespace tessera
