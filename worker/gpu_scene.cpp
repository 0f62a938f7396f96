#include "gpu_scene.h"

#include <algorithm>
#include <bit>
#include <vector>

#include <spdlog/spdlog.h>

#include "config.h"
#include "util/error.h"

namespace tessera {

static gpu::ObjectData objectData(const Object& object)
{
    gpu::ObjectData data;
    glm::mat4 rows = glm::transpose(object.transform);
    for (int r = 0; r < 3; ++r) data.model_rows[r] = rows[r];
    data.color = glm::vec4(float(object.color & 0xff), float((object.color >> 8) & 0xff), float((object.color >> 16) & 0xff),
                           float(object.color >> 24)) / 255.0f;
    return data;
}

static void upload(const Device& device, CommandContext& context, Buffer& staging, Buffer& dst, const void* data,
                   VkDeviceSize size)
{
    if (size > 0) uploadToBuffer(device, context, staging, dst, 0, data, size);
}

void createGpuScene(GpuScene& result, const Device& device, CommandContext& context, const SceneView& scene)
{
    for (const Mesh& mesh : scene.meshes) {
        if (mesh.first_vertex > uint64_t(INT32_MAX) || mesh.first_index + mesh.index_count > uint64_t(UINT32_MAX))
            failInput("scene geometry exceeds what one indirect draw can address (2^31 vertices, 2^32 indices)");
    }
    // One descriptor range addresses at most maxStorageBufferRange bytes (128 MiB on lavapipe):
    // objects are drawn in chunks of a power-of-two count that fits, so offsets stay aligned.
    uint64_t max_range_objects = device.properties.limits.maxStorageBufferRange / sizeof(gpu::ObjectData);
    result.chunk_objects = uint32_t(std::bit_floor(std::min<uint64_t>(max_range_objects, 1u << 20)));
    result.object_count = scene.objects.size();
    uint64_t chunks = (result.object_count + result.chunk_objects - 1) / result.chunk_objects;
    uint64_t padded_objects = chunks > 1 ? chunks * result.chunk_objects : result.object_count;

    std::vector<gpu::ObjectData> objects(padded_objects);
    for (size_t i = 0; i < scene.objects.size(); ++i) objects[i] = objectData(scene.objects[i]);

    VkDeviceSize vertex_bytes = scene.vertices.size_bytes(), index_bytes = scene.indices.size_bytes();
    VkDeviceSize object_bytes = objects.size() * sizeof(gpu::ObjectData);
    const VkBufferUsageFlags dst = VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    createBuffer(result.vertices, device, vertex_bytes, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | dst, MemoryUse::DeviceLocal,
                 "scene vertices");
    createBuffer(result.indices, device, index_bytes, VK_BUFFER_USAGE_INDEX_BUFFER_BIT | dst, MemoryUse::DeviceLocal,
                 "scene indices");
    createBuffer(result.objects, device, object_bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | dst, MemoryUse::DeviceLocal,
                 "scene objects");

    Buffer staging;
    bool needs_staging = !result.vertices.data || !result.indices.data || !result.objects.data;
    if (needs_staging) createBuffer(staging, device, 64ull << 20, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryUse::Upload, "upload staging");
    upload(device, context, staging, result.vertices, scene.vertices.data(), vertex_bytes);
    upload(device, context, staging, result.indices, scene.indices.data(), index_bytes);
    upload(device, context, staging, result.objects, objects.data(), object_bytes);
    if (needs_staging) destroyBuffer(staging, device);

    result.resident_bytes = vertex_bytes + index_bytes + object_bytes;
    spdlog::debug("uploaded {:.1f} MiB of geometry ({} objects, chunks of {})", double(result.resident_bytes) / double(1 << 20),
                  result.object_count, result.chunk_objects);
}

void destroyGpuScene(GpuScene& scene, const Device& device)
{
    destroyBuffer(scene.vertices, device);
    destroyBuffer(scene.indices, device);
    destroyBuffer(scene.objects, device);
    scene = GpuScene{};
}

}  // namespace tessera
