#include "renderer.h"

#include <chrono>
#include <cstring>
#include <vector>

#include <spdlog/spdlog.h>

#include "config.h"
#include "device.h"
#include "gpu_scene.h"
#include "pipeline.h"
#include "resources.h"
#include "util/error.h"
#include "vk_check.h"

namespace tessera {

static constexpr VkClearColorValue kBackground{{0.62f, 0.70f, 0.78f, 1.0f}};

using Clock = std::chrono::steady_clock;
static double msSince(Clock::time_point start)
{
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

struct Renderer::Impl {
    Device device;
    MeshPipeline pipeline;
    CommandContext frame;
    VkDescriptorPool descriptor_pool = VK_NULL_HANDLE;
    VkDescriptorSet object_set = VK_NULL_HANDLE;
    VkQueryPool timestamps = VK_NULL_HANDLE;
    GpuScene gpu_scene;
    SceneView scene;
    bool has_scene = false;
    Buffer indirect;  // VkDrawIndexedIndirectCommand per drawn object, rewritten every frame
    Buffer readback;  // the region's pixels, tightly packed
    Image color;      // full-screen extent: see renderer.h
    Image depth;
    RenderStats stats;

    explicit Impl(const RendererOptions& options)
    {
        createDevice(device, DeviceOptions{options.device_index, options.validation});
        createMeshPipeline(pipeline, device);
        createCommandContext(frame, device, "frame commands");

        VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC, 1};
        VkDescriptorPoolCreateInfo pool{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        pool.maxSets = 1;
        pool.poolSizeCount = 1;
        pool.pPoolSizes = &size;
        VK_CHECK(vkCreateDescriptorPool(device.device, &pool, nullptr, &descriptor_pool));
        nameObject(device, VK_OBJECT_TYPE_DESCRIPTOR_POOL, descriptor_pool, "descriptor pool");
        VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        alloc.descriptorPool = descriptor_pool;
        alloc.descriptorSetCount = 1;
        alloc.pSetLayouts = &pipeline.set_layout;
        VK_CHECK(vkAllocateDescriptorSets(device.device, &alloc, &object_set));
        nameObject(device, VK_OBJECT_TYPE_DESCRIPTOR_SET, object_set, "object set");

        VkQueryPoolCreateInfo query{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
        query.queryType = VK_QUERY_TYPE_TIMESTAMP;
        query.queryCount = 2;
        VK_CHECK(vkCreateQueryPool(device.device, &query, nullptr, &timestamps));
        nameObject(device, VK_OBJECT_TYPE_QUERY_POOL, timestamps, "frame timestamps");
    }

    ~Impl()
    {
        if (device.device) vkDeviceWaitIdle(device.device);
        destroyGpuScene(gpu_scene, device);
        destroyBuffer(indirect, device);
        destroyBuffer(readback, device);
        destroyImage(color, device);
        destroyImage(depth, device);
        if (timestamps) vkDestroyQueryPool(device.device, timestamps, nullptr);
        if (descriptor_pool) vkDestroyDescriptorPool(device.device, descriptor_pool, nullptr);
        destroyCommandContext(frame, device);
        destroyMeshPipeline(pipeline, device);
        destroyDevice(device);
    }

    void setScene(const SceneView& view)
    {
        VK_CHECK(vkDeviceWaitIdle(device.device));
        destroyGpuScene(gpu_scene, device);
        destroyBuffer(indirect, device);
        createGpuScene(gpu_scene, device, frame, view);
        createBuffer(indirect, device, view.objects.size() * sizeof(VkDrawIndexedIndirectCommand),
                     VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, MemoryUse::Upload, "indirect draws");

        VkDescriptorBufferInfo buffer{gpu_scene.objects.buffer, 0,
                                      std::min<VkDeviceSize>(gpu_scene.objects.size,
                                                             VkDeviceSize(gpu_scene.chunk_objects) * sizeof(gpu::ObjectData))};
        VkWriteDescriptorSet write{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        write.dstSet = object_set;
        write.dstBinding = TESSERA_OBJECT_BINDING;
        write.descriptorCount = 1;
        write.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER_DYNAMIC;
        write.pBufferInfo = &buffer;
        vkUpdateDescriptorSets(device.device, 1, &write, 0, nullptr);
        scene = view;
        has_scene = true;
    }

    void ensureTargets(uint32_t width, uint32_t height)
    {
        if (color.extent.width == width && color.extent.height == height) return;
        VK_CHECK(vkDeviceWaitIdle(device.device));
        destroyImage(color, device);
        destroyImage(depth, device);
        destroyBuffer(readback, device);
        createImage(color, device, {width, height}, kColorFormat,
                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, VK_IMAGE_ASPECT_COLOR_BIT, "color target");
        createImage(depth, device, {width, height}, kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                    VK_IMAGE_ASPECT_DEPTH_BIT, "depth target");
        createBuffer(readback, device, VkDeviceSize(width) * height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::Readback,
                     "region readback");
    }

    // Writes one indirect command per object that may cover the region, grouped by object
    // chunk; returns where each chunk's commands start (chunk c: [starts[c], starts[c+1])).
    std::vector<uint32_t> cull(const glm::mat4& view_projection, uint32_t width, uint32_t height, const PixelRect& region)
    {
        auto* commands = static_cast<VkDrawIndexedIndirectCommand*>(indirect.data);
        uint32_t chunk_count = uint32_t((scene.objects.size() + gpu_scene.chunk_objects - 1) / gpu_scene.chunk_objects);
        std::vector<uint32_t> starts(chunk_count + 1, 0);
        uint32_t count = 0;
        stats.objects_drawn = stats.triangles_drawn = 0;
        for (uint32_t c = 0; c < chunk_count; ++c) {
            starts[c] = count;
            uint64_t begin = uint64_t(c) * gpu_scene.chunk_objects;
            uint64_t end = std::min<uint64_t>(begin + gpu_scene.chunk_objects, scene.objects.size());
            for (uint64_t i = begin; i < end; ++i) {
                const Object& object = scene.objects[i];
                if (!mayCover(projectBox(object.world_bounds, view_projection, width, height), region)) continue;
                const Mesh& mesh = scene.meshes[object.mesh];
                commands[count++] = {mesh.index_count, 1, uint32_t(mesh.first_index), int32_t(mesh.first_vertex),
                                     uint32_t(i - begin)};
                stats.triangles_drawn += mesh.triangleCount();
            }
        }
        starts[chunk_count] = count;
        stats.objects_drawn = count;
        return starts;
    }

    void label(VkCommandBuffer commands, const char* name)
    {
        if (!device.begin_label) return;
        VkDebugUtilsLabelEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT};
        info.pLabelName = name;
        device.begin_label(commands, &info);
    }
    void endLabel(VkCommandBuffer commands)
    {
        if (device.end_label) device.end_label(commands);
    }

    void recordDraws(VkCommandBuffer commands, const std::vector<uint32_t>& starts, const gpu::FrameConstants& constants)
    {
        vkCmdBindPipeline(commands, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline.pipeline);
        vkCmdPushConstants(commands, pipeline.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof(constants), &constants);
        VkDeviceSize zero = 0;
        vkCmdBindVertexBuffers(commands, TESSERA_VERTEX_BINDING, 1, &gpu_scene.vertices.buffer, &zero);
        vkCmdBindIndexBuffer(commands, gpu_scene.indices.buffer, 0, VK_INDEX_TYPE_UINT32);
        uint32_t max_draws = std::max(1u, device.properties.limits.maxDrawIndirectCount);
        for (size_t c = 0; c + 1 < starts.size(); ++c) {
            if (starts[c] == starts[c + 1]) continue;
            uint32_t offset = uint32_t(c * gpu_scene.chunk_objects * sizeof(gpu::ObjectData));
            vkCmdBindDescriptorSets(commands, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline.layout, TESSERA_OBJECT_SET, 1,
                                    &object_set, 1, &offset);
            for (uint32_t first = starts[c]; first < starts[c + 1]; first += max_draws) {
                uint32_t count = std::min(max_draws, starts[c + 1] - first);
                vkCmdDrawIndexedIndirect(commands, indirect.buffer, VkDeviceSize(first) * sizeof(VkDrawIndexedIndirectCommand),
                                         count, sizeof(VkDrawIndexedIndirectCommand));
            }
        }
    }

    ImageRgba8 render(const Camera& camera, uint32_t width, uint32_t height, const PixelRect& region)
    {
        auto start = Clock::now();
        if (!has_scene) failInput("render: no scene set");
        if (region.empty() || region.x + region.width > width || region.y + region.height > height)
            failInput("render: region {}x{}+{}+{} does not lie inside the {}x{} screen", region.width, region.height, region.x,
                      region.y, width, height);
        ensureTargets(width, height);

        gpu::FrameConstants constants{};
        constants.view_projection = viewProjection(camera, float(width) / float(height));
        constants.light_direction = glm::vec4(glm::normalize(glm::vec3(0.35f, 0.8f, 0.48f)), 0.0f);
        auto cull_start = Clock::now();
        std::vector<uint32_t> starts = cull(constants.view_projection, width, height, region);
        stats.cull_ms = msSince(cull_start);

        VkCommandBuffer commands = beginCommands(device, frame);
        vkCmdResetQueryPool(commands, timestamps, 0, 2);
        vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, timestamps, 0);
        label(commands, "region render");

        VkImageMemoryBarrier2 to_attachment[2] = {{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2},
                                                  {VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2}};
        to_attachment[0].srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_attachment[0].srcAccessMask = VK_ACCESS_2_TRANSFER_READ_BIT;
        to_attachment[0].dstStageMask = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
        to_attachment[0].dstAccessMask = VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT;
        to_attachment[0].oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        to_attachment[0].newLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
        to_attachment[0].image = color.image;
        to_attachment[0].subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        to_attachment[1].srcStageMask = VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT;
        to_attachment[1].srcAccessMask = VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
        to_attachment[1].dstStageMask = VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT;
        to_attachment[1].dstAccessMask = VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
        to_attachment[1].oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
        to_attachment[1].newLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
        to_attachment[1].image = depth.image;
        to_attachment[1].subresourceRange = {VK_IMAGE_ASPECT_DEPTH_BIT, 0, 1, 0, 1};
        VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        dependency.imageMemoryBarrierCount = 2;
        dependency.pImageMemoryBarriers = to_attachment;
        vkCmdPipelineBarrier2(commands, &dependency);

        VkRenderingAttachmentInfo color_attachment{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
        color_attachment.imageView = color.view;
        color_attachment.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
        color_attachment.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
        color_attachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
        color_attachment.clearValue.color = kBackground;
        VkRenderingAttachmentInfo depth_attachment{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
        depth_attachment.imageView = depth.view;
        depth_attachment.imageLayout = VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL;
        depth_attachment.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
        depth_attachment.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
        depth_attachment.clearValue.depthStencil = {0.0f, 0};  // reversed-Z: far is 0
        VkRect2D area{{int32_t(region.x), int32_t(region.y)}, {region.width, region.height}};
        VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
        rendering.renderArea = area;
        rendering.layerCount = 1;
        rendering.colorAttachmentCount = 1;
        rendering.pColorAttachments = &color_attachment;
        rendering.pDepthAttachment = &depth_attachment;
        vkCmdBeginRendering(commands, &rendering);
        VkViewport viewport{0.0f, 0.0f, float(width), float(height), 0.0f, 1.0f};  // the full screen, always
        vkCmdSetViewport(commands, 0, 1, &viewport);
        vkCmdSetScissor(commands, 0, 1, &area);
        recordDraws(commands, starts, constants);
        vkCmdEndRendering(commands);

        VkImageMemoryBarrier2 to_copy{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
        to_copy.srcStageMask = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
        to_copy.srcAccessMask = VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT;
        to_copy.dstStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_copy.dstAccessMask = VK_ACCESS_2_TRANSFER_READ_BIT;
        to_copy.oldLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
        to_copy.newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
        to_copy.image = color.image;
        to_copy.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        dependency.imageMemoryBarrierCount = 1;
        dependency.pImageMemoryBarriers = &to_copy;
        vkCmdPipelineBarrier2(commands, &dependency);

        VkBufferImageCopy copy{};
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageOffset = {int32_t(region.x), int32_t(region.y), 0};
        copy.imageExtent = {region.width, region.height, 1};
        vkCmdCopyImageToBuffer(commands, color.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback.buffer, 1, &copy);

        VkMemoryBarrier2 to_host{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
        to_host.srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT;
        to_host.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT;
        to_host.dstStageMask = VK_PIPELINE_STAGE_2_HOST_BIT;
        to_host.dstAccessMask = VK_ACCESS_2_HOST_READ_BIT;
        VkDependencyInfo host_dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        host_dependency.memoryBarrierCount = 1;
        host_dependency.pMemoryBarriers = &to_host;
        vkCmdPipelineBarrier2(commands, &host_dependency);
        endLabel(commands);
        vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, timestamps, 1);
        submitAndWait(device, frame);

        uint64_t ticks[2] = {0, 0};
        VK_CHECK(vkGetQueryPoolResults(device.device, timestamps, 0, 2, sizeof(ticks), ticks, sizeof(uint64_t),
                                       VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
        stats.gpu_ms = double(ticks[1] - ticks[0]) * double(device.properties.limits.timestampPeriod) * 1e-6;

        ImageRgba8 image(region.width, region.height);
        std::memcpy(image.pixels.data(), readback.data, image.pixels.size());
        stats.frame_ms = msSince(start);
        return image;
    }
};

Renderer::Renderer(const RendererOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Renderer::~Renderer() = default;
void Renderer::setScene(const SceneView& scene) { impl_->setScene(scene); }
ImageRgba8 Renderer::render(const Camera& camera, uint32_t screen_width, uint32_t screen_height, const PixelRect& region)
{
    return impl_->render(camera, screen_width, screen_height, region);
}
const RenderStats& Renderer::lastStats() const { return impl_->stats; }
bool Renderer::validationEnabled() const { return impl_->device.validation; }
uint64_t Renderer::validationMessages() const { return impl_->device.validation_messages->load(std::memory_order_relaxed); }
std::string Renderer::deviceName() const { return impl_->device.properties.deviceName; }
uint64_t Renderer::residentBytes() const { return impl_->gpu_scene.resident_bytes; }

}  // namespace tessera
