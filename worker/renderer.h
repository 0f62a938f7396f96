#pragma once
// What a worker does with its GPU, behind an interface free of Vulkan types (the coordinator
// never includes a Vulkan header).
//
// A Renderer draws any pixel rectangle of a W x H screen, laid out as canvas blocks
// (scene/canvas.h). The region is drawn block by block: each part of it inside block b is
// rendered with b's projection and b's whole-block viewport into a block-sized attachment whose
// origin is b's origin, with render area and scissor set to the part. Every pixel therefore goes
// through exactly the arithmetic of the single-worker render of the same screen, so a region's
// pixels are bit for bit those of the same rectangle of the full frame, on any GPU; and the
// render targets are one block (two readback buffers of a block besides), whatever the screen.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "crowd/crowd_assets.h"
#include "lod/lod_selection.h"
#include "mesh_prefix.h"
#include "scene/camera.h"
#include "scene/canvas.h"
#include "scene/scene.h"
#include "scene/screen_rect.h"
#include "util/image.h"

namespace tessera {

struct Device;

struct RendererOptions {
    uint32_t device_index = 0;
    bool validation = false;     // also on with TESSERA_VALIDATION=1
    uint64_t device_memory = 0;  // the most device memory the renderer allocates, in bytes;
                                 // 0: the device's largest device-local heap
    bool presentation = false;   // the device also presents to X11 windows (tile_presenter.h)
    // The most triangles a frame's selection holds (the run's N; UINT64_MAX: full detail).
    // Device memory is taken for what such frames need, up to device_memory: the scene's
    // geometry once and the draw records of N triangles.
    uint64_t triangle_budget = UINT64_MAX;
};

struct RenderStats {
    uint64_t objects_drawn = 0;    // objects that survived culling against the region
    uint64_t triangles_drawn = 0;  // their selected triangles, as submitted
    uint64_t resident_bytes = 0;   // geometry pages resident after the frame
    uint64_t uploaded_bytes = 0;   // geometry streamed into device memory for the frame
    uint64_t selection_bytes = 0;  // the geometry the frame needs: what uploading it afresh would cost
    double cull_ms = 0.0;          // CPU: culling against the region and planning the frame
    double upload_ms = 0.0;        // CPU: streaming the missing geometry, writing the draw records
    bool device_timed = false;     // the device has timestamps: reform_ms and gpu_ms are measured
    double reform_ms = 0.0;        // device timestamps around mesh reformation, a crowd's skinning included
    double skin_ms = 0.0;          // of which the crowd's skinning
    double gpu_ms = 0.0;           // device timestamps around reformation, render pass and readback
    double frame_ms = 0.0;         // CPU wall time of the whole render() call
    // When its parts ran, on the steady clock (util/time.h), for the trace: culling from
    // begin_ns, streaming from upload_begin_ns, drawing and readback from draw_begin_ns.
    // The device's timestamps are placed from device_begin_ns, when the first block was
    // submitted: reformation then takes reform_ms and the whole device frame gpu_ms.
    int64_t begin_ns = 0, upload_begin_ns = 0, draw_begin_ns = 0, end_ns = 0, device_begin_ns = 0;
};

class Renderer {
public:
    explicit Renderer(const RendererOptions& options);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Takes the scene the renderer draws from. Nothing is uploaded yet: each frame streams
    // the geometry it lacks. The arrays behind `scene` must stay alive while the renderer
    // draws them.
    void setScene(const SceneView& scene);
    // For a scene with a crowd (scene.crowd_objects > 0; the caller places its instances in the
    // scene's objects before each frame): the characters' assets, and each instance's first pose
    // matrix, one per crowd object, rewritten by the caller with the objects. Both must stay
    // alive while the renderer draws. Call after setScene.
    void setCrowd(const CrowdAssetsView& assets, std::span<const uint32_t> pose_first);

    // Whether the frame `lod` selects for `region` fits the device memory budget (the
    // selected geometry of the objects covering the region, their reformed indices and draws).
    bool fits(const LodSelection& lod, const Canvas& canvas, const PixelRect& region);
    bool fits(const LodSelection& lod, uint32_t screen_width, uint32_t screen_height, const PixelRect& region)
    {
        return fits(lod, canvasFor(screen_width, screen_height), region);
    }

    // Renders `region` (inside the screen) of the `canvas` screen seen by `camera` with the
    // LODs of `lod` (selected for that camera and screen), or at full detail without one, into
    // `out` (resized to the region; its memory is reused from call to call). Throws
    // InputError when the frame does not fit the budget (see fits()).
    void render(const Camera& camera, const Canvas& canvas, const PixelRect& region, const LodSelection* lod,
                ImageRgba8& out);
    // The same, returning the region's pixels, on the canvas of a screen_width x screen_height screen.
    ImageRgba8 render(const Camera& camera, uint32_t screen_width, uint32_t screen_height, const PixelRect& region,
                      const LodSelection* lod = nullptr)
    {
        ImageRgba8 out;
        render(camera, canvasFor(screen_width, screen_height), region, lod, out);
        return out;
    }

    const RenderStats& lastStats() const;
    // The last frame's skinned vertices (a crowd's drawn instances, in object order, each its
    // vNum vertices): read back from the device, for checking the skinning against the CPU.
    std::vector<Vertex> skinnedVertices();
    // What of each mesh the device holds now (after the last frame): the last frame's need.
    std::span<const MeshPrefix> residentSet() const;
    uint64_t memoryBudget() const;    // bytes the renderer never allocates past
    uint64_t allocatedBytes() const;  // bytes of device memory it holds now
    bool validationEnabled() const;
    uint64_t validationMessages() const;
    std::string deviceName() const;
    // The Vulkan device, for the worker's other users of it (tile_presenter.h).
    Device& device();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
