#include "renderer.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "config.h"
#include "device.h"
#include "device_geometry.h"
#include "pipeline.h"
#include "resources.h"
#include "util/error.h"
#include "util/time.h"
#include "vk_check.h"

namespace tessera {

using Clock = SteadyClock;

static constexpr VkClearColorValue kBackground{{0.62f, 0.70f, 0.78f, 1.0f}};

// One global memory barrier: `src` work's writes made visible to `dst` work.
static void recordMemoryBarrier(VkCommandBuffer commands, VkPipelineStageFlags2 src_stage, VkAccessFlags2 src_access,
                                VkPipelineStageFlags2 dst_stage, VkAccessFlags2 dst_access)
{
    VkMemoryBarrier2 barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
    barrier.srcStageMask = src_stage;
    barrier.srcAccessMask = src_access;
    barrier.dstStageMask = dst_stage;
    barrier.dstAccessMask = dst_access;
    VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
    dependency.memoryBarrierCount = 1;
    dependency.pMemoryBarriers = &barrier;
    vkCmdPipelineBarrier2(commands, &dependency);
}

struct Renderer::Impl {
    Device device;
    Pipeline mesh_pipeline;
    Pipeline reform_pipeline;
    Pipeline skin_pipeline;
    CommandContext frame[2];  // block passes alternate between them, so readback overlaps drawing
    CommandContext upload;    // staging copies, where the pool is not host-visible
    VkQueryPool timestamps = VK_NULL_HANDLE;
    DeviceGeometry geometry;
    SceneView scene;
    bool has_scene = false;
    CrowdFrame crowd;  // when the scene has a crowd
    std::vector<uint32_t> character_of_mesh;
    uint64_t budget = 0;
    uint64_t triangle_budget = UINT64_MAX;
    uint32_t canvas_blocks = 0;  // of the canvas the targets and geometry were made for
    Buffer readback[2];  // a block's part of the region, tightly packed; one per frame context
    Image color;         // one canvas block: see renderer.h
    Image depth;
    ThreadPool pool{1};
    LodSelection full_detail;  // what render() draws without a selection
    FrameDemand demand;
    RenderStats stats;

    explicit Impl(const RendererOptions& options)
    {
        createDevice(device, DeviceOptions{options.device_index, options.validation, options.presentation});
        budget = options.device_memory ? options.device_memory : device.device_local_bytes;
        triangle_budget = options.triangle_budget;
        createMeshPipeline(mesh_pipeline, device);
        createReformPipeline(reform_pipeline, device);
        createSkinPipeline(skin_pipeline, device);
        createCommandContext(frame[0], device, "frame commands 0");
        createCommandContext(frame[1], device, "frame commands 1");
        createCommandContext(upload, device, "upload commands");
        // Device timings where the queue has timestamps; without them reform_ms and gpu_ms stay 0.
        if (device.timestamp_bits > 0) {
            VkQueryPoolCreateInfo query{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
            query.queryType = VK_QUERY_TYPE_TIMESTAMP;
            query.queryCount = 5;
            VK_CHECK(vkCreateQueryPool(device.device, &query, nullptr, &timestamps));
            nameObject(device, VK_OBJECT_TYPE_QUERY_POOL, timestamps, "frame timestamps");
        }
    }

    ~Impl()
    {
        if (device.device) vkDeviceWaitIdle(device.device);
        destroyTargets();
        if (timestamps) vkDestroyQueryPool(device.device, timestamps, nullptr);
        destroyCommandContext(upload, device);
        destroyCommandContext(frame[1], device);
        destroyCommandContext(frame[0], device);
        destroyPipeline(skin_pipeline, device);
        destroyPipeline(reform_pipeline, device);
        destroyPipeline(mesh_pipeline, device);
        destroyDevice(device);
    }

    void destroyTargets()
    {
        destroyDeviceGeometry(geometry, device);
        destroyBuffer(readback[0], device);
        destroyBuffer(readback[1], device);
        destroyImage(color, device);
        destroyImage(depth, device);
    }

    void setScene(const SceneView& view)
    {
        VK_CHECK(vkDeviceWaitIdle(device.device));
        destroyTargets();
        scene = view;
        has_scene = true;
        crowd = CrowdFrame{};
    }

    void setCrowd(const CrowdAssetsView& assets, std::span<const uint32_t> pose_first)
    {
        if (!has_scene || pose_first.size() != scene.crowd_objects)
            throw std::logic_error("setCrowd: set the scene with its crowd first");
        VK_CHECK(vkDeviceWaitIdle(device.device));
        destroyTargets();
        character_of_mesh.assign(scene.meshes.size(), kNoCharacter);
        for (uint32_t c = 0; c < assets.characters.size(); ++c) character_of_mesh[assets.characters[c].mesh] = c;
        crowd = CrowdFrame{assets, pose_first, character_of_mesh};
    }

    // The render targets (one canvas block) and, in what the budget leaves, the device
    // geometry: made when the block size changes (which drops what was resident).
    void ensureTargets(const Canvas& canvas)
    {
        if (!has_scene) throw std::logic_error("render: no scene set");
        uint32_t width = canvas.block_width, height = canvas.block_height;
        const uint32_t blocks = canvas.columns * canvas.rows;  // the draw records are sized for them
        if (color.extent.width == width && color.extent.height == height && blocks == canvas_blocks) return;
        canvas_blocks = blocks;
        VK_CHECK(vkDeviceWaitIdle(device.device));
        destroyTargets();
        uint64_t before = device.allocated_bytes->load(std::memory_order_relaxed);
        createImage(color, device, {width, height}, kColorFormat,
                    VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, VK_IMAGE_ASPECT_COLOR_BIT, "color target");
        createImage(depth, device, {width, height}, kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                    VK_IMAGE_ASPECT_DEPTH_BIT, "depth target");
        for (int i = 0; i < 2; ++i)
            createBuffer(readback[i], device, VkDeviceSize(width) * height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                         MemoryUse::Readback, "block readback " + std::to_string(i));
        uint64_t targets = device.allocated_bytes->load(std::memory_order_relaxed) - before;
        if (targets >= budget) {
            destroyTargets();
            failInput("device memory budget {:.1f} MiB: the {}x{} canvas-block render targets alone take {:.1f} MiB",
                      double(budget) / double(1 << 20), width, height, double(targets) / double(1 << 20));
        }
        if (scene.crowd_objects > 0 && crowd.pose_first.empty()) throw std::logic_error("render: a crowd without its characters (setCrowd)");
        createDeviceGeometry(geometry, device, scene, budget - targets, triangle_budget, blocks,
                             scene.crowd_objects > 0 ? &crowd.assets : nullptr);
    }

    const LodSelection& fullDetail(const Camera& camera, const Canvas& canvas)
    {
        selectLod(scene, camera, canvas.width, canvas.height, kFullDetail, pool, full_detail);
        return full_detail;
    }

    bool fits(const LodSelection& lod, const Canvas& canvas, const PixelRect& region)
    {
        ensureTargets(canvas);
        planFrame(scene, lod, canvas, region, demand);
        return tessera::fits(geometry, demand);
    }

    void label(VkCommandBuffer commands, const std::string& name)
    {
        if (!device.begin_label) return;
        VkDebugUtilsLabelEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_LABEL_EXT};
        info.pLabelName = name.c_str();
        device.begin_label(commands, &info);
    }
    void endLabel(VkCommandBuffer commands)
    {
        if (device.end_label) device.end_label(commands);
    }

    // One workgroup per chunk of `pipeline`'s work (skinning, reformation), with `constants`;
    // nothing when there are none. Groups past 65535 go into y.
    void dispatchChunks(VkCommandBuffer commands, const Pipeline& pipeline, const char* name, const void* constants,
                        uint32_t constant_bytes, uint32_t chunk_count)
    {
        if (chunk_count == 0) return;
        label(commands, name);
        vkCmdBindPipeline(commands, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline.pipeline);
        vkCmdPushConstants(commands, pipeline.layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, constant_bytes, constants);
        uint32_t x = std::min<uint32_t>(chunk_count, TESSERA_MAX_GROUPS_X);
        vkCmdDispatch(commands, x, (chunk_count + x - 1) / x, 1);
        endLabel(commands);
    }

    // With `queries`, queries 4 and 3 mark the start and the end of the skinning.
    void recordReformation(VkCommandBuffer commands, uint32_t chunk_count, uint32_t skin_chunk_count, VkQueryPool queries)
    {
        // Geometry copied in by the upload context (or the host) before this submission, and
        // last frame's draws reading the output pages and skinned vertices that these
        // dispatches overwrite.
        VkMemoryBarrier2 before{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
        before.srcStageMask = VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT | VK_PIPELINE_STAGE_2_INDEX_INPUT_BIT |
                              VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT;
        before.srcAccessMask = VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_WRITE_BIT;
        before.dstStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT;
        before.dstAccessMask = VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT;
        VkDependencyInfo dependency{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
        dependency.memoryBarrierCount = 1;
        dependency.pMemoryBarriers = &before;
        vkCmdPipelineBarrier2(commands, &dependency);

        if (queries) vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, queries, 4);
        const gpu::SkinConstants skin{geometry.pool.address,    geometry.page_table.address, geometry.jobs.address,
                                      geometry.skin_chunks.address, geometry.skin.address,  geometry.poses.address,
                                      geometry.skinned.address,     skin_chunk_count};
        dispatchChunks(commands, skin_pipeline, "crowd skinning", &skin, sizeof(skin), skin_chunk_count);
        if (queries) vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, queries, 3);
        const gpu::ReformConstants reform{geometry.pool.address, geometry.page_table.address, geometry.jobs.address,
                                          geometry.chunks.address, chunk_count};
        dispatchChunks(commands, reform_pipeline, "mesh reformation", &reform, sizeof(reform), chunk_count);

        VkMemoryBarrier2 after{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
        after.srcStageMask = VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT | VK_PIPELINE_STAGE_2_HOST_BIT;
        after.srcAccessMask = VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT | VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_HOST_WRITE_BIT;
        after.dstStageMask = VK_PIPELINE_STAGE_2_INDEX_INPUT_BIT | VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT |
                             VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT;
        after.dstAccessMask = VK_ACCESS_2_INDEX_READ_BIT | VK_ACCESS_2_VERTEX_ATTRIBUTE_READ_BIT |
                              VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT;
        dependency.pMemoryBarriers = &after;
        vkCmdPipelineBarrier2(commands, &dependency);
    }

    // Draws [first_draw, first_draw + draw_count), those from first_crowd_draw on from the
    // skinned vertices.
    void recordDraws(VkCommandBuffer commands, uint32_t first_draw, uint32_t draw_count, uint32_t first_crowd_draw,
                     const gpu::FrameConstants& constants)
    {
        if (draw_count == 0) return;
        vkCmdBindPipeline(commands, VK_PIPELINE_BIND_POINT_GRAPHICS, mesh_pipeline.pipeline);
        vkCmdPushConstants(commands, mesh_pipeline.layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof(constants), &constants);
        VkDeviceSize zero = 0;
        // Reformed indices are pool positions of vertices: the pool is both buffers; a crowd
        // instance's are positions in the skinned vertices.
        vkCmdBindIndexBuffer(commands, geometry.pool.buffer, 0, VK_INDEX_TYPE_UINT32);
        const uint32_t end = first_draw + draw_count, crowd_from = std::clamp(first_crowd_draw, first_draw, end);
        if (crowd_from > first_draw) {
            vkCmdBindVertexBuffers(commands, TESSERA_VERTEX_BINDING, 1, &geometry.pool.buffer, &zero);
            drawIndirect(commands, first_draw, crowd_from - first_draw);
        }
        if (end > crowd_from) {
            vkCmdBindVertexBuffers(commands, TESSERA_VERTEX_BINDING, 1, &geometry.skinned.buffer, &zero);
            drawIndirect(commands, crowd_from, end - crowd_from);
        }
    }

    void drawIndirect(VkCommandBuffer commands, uint32_t first_draw, uint32_t draw_count)
    {
        uint32_t max_draws = std::max(1u, device.properties.limits.maxDrawIndirectCount);
        for (uint32_t first = 0; first < draw_count; first += max_draws) {
            uint32_t count = std::min(max_draws, draw_count - first);
            vkCmdDrawIndexedIndirect(commands, geometry.indirect.buffer,
                                     VkDeviceSize(first_draw + first) * sizeof(VkDrawIndexedIndirectCommand), count,
                                     sizeof(VkDrawIndexedIndirectCommand));
        }
    }

    // One block's part of the region: a render pass into the block-sized targets, whose
    // origin is the block's, with the block's projection and whole-block viewport, then the
    // part copied to `out`'s readback buffer.
    void recordBlockPass(VkCommandBuffer commands, const CanvasBlock& block, uint32_t first_draw, uint32_t draw_count,
                         uint32_t first_crowd_draw, gpu::FrameConstants constants, const glm::mat4& view_projection, const Canvas& canvas,
                         const Buffer& out)
    {
        const PixelRect origin = canvas.nominalBlock(block.column, block.row);
        label(commands, fmt::format("block {},{}", block.column, block.row));
        constants.view_projection = blockProjection(view_projection, canvas, block.column, block.row);

        // The previous pass (maybe in the other context's submission) copied from the colour
        // target and tested against the depth target: both are written again here.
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
        const PixelRect& part = block.part;
        VkRect2D area{{int32_t(part.x - origin.x), int32_t(part.y - origin.y)}, {part.width, part.height}};
        VkRenderingInfo rendering{VK_STRUCTURE_TYPE_RENDERING_INFO};
        rendering.renderArea = area;
        rendering.layerCount = 1;
        rendering.colorAttachmentCount = 1;
        rendering.pColorAttachments = &color_attachment;
        rendering.pDepthAttachment = &depth_attachment;
        vkCmdBeginRendering(commands, &rendering);
        VkViewport viewport{0.0f, 0.0f, float(origin.width), float(origin.height), 0.0f, 1.0f};  // the whole block, always
        vkCmdSetViewport(commands, 0, 1, &viewport);
        vkCmdSetScissor(commands, 0, 1, &area);
        recordDraws(commands, first_draw, draw_count, first_crowd_draw, constants);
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
        copy.imageOffset = {area.offset.x, area.offset.y, 0};
        copy.imageExtent = {part.width, part.height, 1};
        vkCmdCopyImageToBuffer(commands, color.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, out.buffer, 1, &copy);

        recordMemoryBarrier(commands, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                            VK_ACCESS_2_HOST_READ_BIT);
        endLabel(commands);
    }

    std::vector<Vertex> skinnedVertices()
    {
        std::vector<Vertex> out(demand.skinned_vertices);
        if (out.empty()) return out;
        // The skinned vertices may live where the host cannot map them: copied out once, for checks.
        Buffer readback_buffer;
        createBuffer(readback_buffer, device, out.size() * sizeof(Vertex), VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryUse::Readback,
                     "skinned vertices readback");
        VkCommandBuffer commands = beginCommands(device, upload);
        recordMemoryBarrier(commands, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                            VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
        VkBufferCopy copy{0, 0, out.size() * sizeof(Vertex)};
        vkCmdCopyBuffer(commands, geometry.skinned.buffer, readback_buffer.buffer, 1, &copy);
        recordMemoryBarrier(commands, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                            VK_ACCESS_2_HOST_READ_BIT);
        submitAndWait(device, upload);
        std::memcpy(out.data(), readback_buffer.data, out.size() * sizeof(Vertex));
        destroyBuffer(readback_buffer, device);
        return out;
    }

    // Copies a block's part, read back into `from`, to its place in the region's image.
    static void copyOut(const Buffer& from, const PixelRect& part, const PixelRect& region, ImageRgba8& out)
    {
        const auto* pixels = static_cast<const uint8_t*>(from.data);
        size_t row_bytes = size_t(part.width) * 4;
        for (uint32_t y = 0; y < part.height; ++y)
            std::memcpy(out.row(part.y - region.y + y) + size_t(part.x - region.x) * 4, pixels + y * row_bytes, row_bytes);
    }

    void render(const Camera& camera, const Canvas& canvas, const PixelRect& region, const LodSelection* lod, ImageRgba8& out)
    {
        auto start = Clock::now();
        stats.begin_ns = steadyNs();
        // The caller's mistakes, not the user's: the wall and the render service check what they pass.
        if (!has_scene) throw std::logic_error("render: no scene set");
        if (region.empty() || region.right() > canvas.width || region.bottom() > canvas.height)
            throw std::invalid_argument(fmt::format("render: region {}x{}+{}+{} does not lie inside the {}x{} screen", region.width,
                                                    region.height, region.x, region.y, canvas.width, canvas.height));
        ensureTargets(canvas);
        const LodSelection& selection = lod ? *lod : fullDetail(camera, canvas);

        gpu::FrameConstants constants{};
        const glm::mat4 view_projection = viewProjection(camera, float(canvas.width) / float(canvas.height));
        constants.light_direction = glm::vec4(glm::normalize(glm::vec3(0.35f, 0.8f, 0.48f)), 0.0f);
        constants.jobs = geometry.jobs.address;
        auto cull_start = Clock::now();
        planFrame(scene, selection, canvas, region, demand);
        stats.cull_ms = msSince(cull_start);
        if (!tessera::fits(geometry, demand))
            failInput("the frame needs {:.1f} MiB of device geometry ({} objects, {} triangles) but the {:.1f} MiB budget "
                      "leaves {:.1f} MiB: lower --budget or raise --device-memory",
                      double((demand.geometry_pages + demand.output_pages) * kPageBytes) / double(1 << 20), demand.objects.size(),
                      demand.triangles, double(budget) / double(1 << 20),
                      double(uint64_t(geometry.residency.poolPages()) * kPageBytes) / double(1 << 20));
        auto upload_start = Clock::now();
        stats.upload_begin_ns = steadyNs();
        StreamStats streamed = streamFrame(geometry, device, upload, scene, selection, demand,
                                           scene.crowd_objects > 0 ? &crowd : nullptr);
        stats.upload_ms = msSince(upload_start);
        stats.objects_drawn = streamed.jobs;
        stats.triangles_drawn = demand.triangles;
        stats.uploaded_bytes = streamed.uploaded_bytes;
        stats.selection_bytes = demand.bytes;
        stats.resident_bytes = geometry.residency.residentBytes();

        if (out.width != region.width || out.height != region.height) {
            out.width = region.width;
            out.height = region.height;
            out.pixels.resize(region.area() * 4);
        }
        stats.draw_begin_ns = steadyNs();
        // Blocks alternate between two command contexts and readback buffers: block i is
        // drawn while block i - 1's pixels are copied out.
        const size_t blocks = demand.blocks.size();
        for (size_t i = 0; i < blocks; ++i) {
            CommandContext& context = frame[i % 2];
            if (i >= 2) {
                waitForCommands(device, context);
                copyOut(readback[i % 2], demand.blocks[i - 2].part, region, out);
            }
            VkCommandBuffer commands = beginCommands(device, context);
            if (i == 0) {
                if (timestamps) {
                    vkCmdResetQueryPool(commands, timestamps, 0, 5);
                    vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_TOP_OF_PIPE_BIT, timestamps, 0);
                }
                recordReformation(commands, streamed.chunks, streamed.skin_chunks, timestamps);
                if (timestamps) vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, timestamps, 1);
            }
            uint32_t first = streamed.block_first_draw[i], count = streamed.block_first_draw[i + 1] - first;
            recordBlockPass(commands, demand.blocks[i], first, count, streamed.block_first_crowd_draw[i], constants,
                            view_projection, canvas, readback[i % 2]);
            if (timestamps && i + 1 == blocks) vkCmdWriteTimestamp2(commands, VK_PIPELINE_STAGE_2_BOTTOM_OF_PIPE_BIT, timestamps, 2);
            if (i == 0) stats.device_begin_ns = steadyNs();
            submitCommands(device, context);
        }
        for (size_t i = blocks >= 2 ? blocks - 2 : 0; i < blocks; ++i) {
            waitForCommands(device, frame[i % 2]);
            copyOut(readback[i % 2], demand.blocks[i].part, region, out);
        }
        finishFrame(geometry);

        stats.device_timed = timestamps != VK_NULL_HANDLE;
        if (timestamps) {
            uint64_t ticks[5] = {0, 0, 0, 0, 0};
            VK_CHECK(vkGetQueryPoolResults(device.device, timestamps, 0, 5, sizeof(ticks), ticks, sizeof(uint64_t),
                                           VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
            // Only the low timestamp_bits count: differences wrap around at 2^bits.
            const uint64_t mask = device.timestamp_bits >= 64 ? ~uint64_t(0) : (uint64_t(1) << device.timestamp_bits) - 1;
            const double period = double(device.properties.limits.timestampPeriod) * 1e-6;
            stats.reform_ms = double((ticks[1] - ticks[0]) & mask) * period;
            stats.skin_ms = double((ticks[3] - ticks[4]) & mask) * period;
            stats.gpu_ms = double((ticks[2] - ticks[0]) & mask) * period;
        }
        stats.frame_ms = msSince(start);
        stats.end_ns = steadyNs();
    }
};

Renderer::Renderer(const RendererOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Renderer::~Renderer() = default;
void Renderer::setScene(const SceneView& scene) { impl_->setScene(scene); }
void Renderer::setCrowd(const CrowdAssetsView& assets, std::span<const uint32_t> pose_first)
{
    impl_->setCrowd(assets, pose_first);
}
bool Renderer::fits(const LodSelection& lod, const Canvas& canvas, const PixelRect& region)
{
    return impl_->fits(lod, canvas, region);
}
void Renderer::render(const Camera& camera, const Canvas& canvas, const PixelRect& region, const LodSelection* lod,
                      ImageRgba8& out)
{
    impl_->render(camera, canvas, region, lod, out);
}
const RenderStats& Renderer::lastStats() const { return impl_->stats; }
std::vector<Vertex> Renderer::skinnedVertices() { return impl_->skinnedVertices(); }
bool Renderer::validationEnabled() const { return impl_->device.validation; }
uint64_t Renderer::validationMessages() const { return impl_->device.validation_messages->load(std::memory_order_relaxed); }
std::string Renderer::deviceName() const { return impl_->device.properties.deviceName; }
Device& Renderer::device() { return impl_->device; }
std::span<const MeshPrefix> Renderer::residentSet() const { return impl_->geometry.residency.residentSet(); }
uint64_t Renderer::memoryBudget() const { return impl_->budget; }
uint64_t Renderer::allocatedBytes() const { return impl_->device.allocated_bytes->load(std::memory_order_relaxed); }

}  // namespace tessera
