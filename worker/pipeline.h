#pragma once
// The mesh pipeline: one graphics pipeline drawing every object with its ObjectData.

#include <vulkan/vulkan.h>

#include "device.h"

namespace tessera {

inline constexpr VkFormat kColorFormat = VK_FORMAT_R8G8B8A8_UNORM;
inline constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;

struct MeshPipeline {
    VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
};

void createMeshPipeline(MeshPipeline& result, const Device& device);
void destroyMeshPipeline(MeshPipeline& pipeline, const Device& device);

}  // namespace tessera
