#pragma once
// A scene's geometry resident on one device: vertex, index and object buffers.
// (The out-of-core issue replaces "all of it" by the LOD-selected, region-needed part.)

#include <cstdint>

#include "resources.h"
#include "scene/scene.h"

namespace tessera {

struct GpuScene {
    Buffer vertices;
    Buffer indices;
    Buffer objects;          // gpu::ObjectData per object, padded to whole chunks
    uint32_t chunk_objects = 0;  // objects one descriptor range can address
    uint64_t object_count = 0;
    uint64_t resident_bytes = 0;
};

// Uploads every mesh and object of `scene`. Throws InputError when the device cannot hold
// it or an offset overflows what an indirect draw can address.
void createGpuScene(GpuScene& result, const Device& device, CommandContext& context, const SceneView& scene);
void destroyGpuScene(GpuScene& scene, const Device& device);

}  // namespace tessera
