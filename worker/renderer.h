#pragma once
// What a worker does with its GPU, behind an interface free of Vulkan types (the coordinator
// never includes a Vulkan header).
//
// A Renderer draws any pixel rectangle of the full W x H screen. The region is rendered
// with the full-screen projection and the full-screen viewport into attachments laid out in
// full-screen pixel coordinates, with render area and scissor set to the region: every pixel
// goes through exactly the arithmetic of a full-screen render, so a region's pixels are bit
// for bit those of the same rectangle of the full frame, on any GPU. (A viewport shifted by
// the region origin would round the viewport transform differently and move sub-pixel
// vertex positions; see docs/architecture.md.)

#include <cstdint>
#include <memory>
#include <string>

#include "scene/camera.h"
#include "scene/scene.h"
#include "scene/screen_rect.h"
#include "util/image.h"

namespace tessera {

struct RendererOptions {
    uint32_t device_index = 0;
    bool validation = false;  // also on with TESSERA_VALIDATION=1
};

struct RenderStats {
    uint64_t objects_drawn = 0;    // objects that survived culling against the region
    uint64_t triangles_drawn = 0;  // their triangles, as submitted
    double cull_ms = 0.0;          // CPU: culling and writing the indirect commands
    double gpu_ms = 0.0;           // device timestamps around the render pass and readback
    double frame_ms = 0.0;         // CPU wall time of the whole render() call
};

class Renderer {
public:
    explicit Renderer(const RendererOptions& options);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Uploads the scene's geometry. The arrays behind `scene` must stay alive while the
    // renderer draws them (culling reads the objects' bounds on the CPU).
    void setScene(const SceneView& scene);

    // Renders `region` (inside the screen) of a screen_width x screen_height frame seen by
    // `camera`, and returns the region's pixels.
    ImageRgba8 render(const Camera& camera, uint32_t screen_width, uint32_t screen_height, const PixelRect& region);

    const RenderStats& lastStats() const;
    bool validationEnabled() const;
    uint64_t validationMessages() const;
    std::string deviceName() const;
    uint64_t residentBytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace tessera
