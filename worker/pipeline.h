#pragma once
// The pipelines of a frame: reformation (compute: the selected prefixes' indices, remapped
// to pool positions), skinning (compute: a crowd instance's selected vertices posed) and the
// mesh pipeline (draws every chunk with its object's DrawJob). All
// take everything through push constants and buffer device addresses: no descriptor sets.

#include <vulkan/vulkan.h>

#include "device.h"

namespace tessera {

inline constexpr VkFormat kColorFormat = VK_FORMAT_R8G8B8A8_UNORM;
inline constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;

struct Pipeline {
    VkPipelineLayout layout = VK_NULL_HANDLE;
    VkPipeline pipeline = VK_NULL_HANDLE;
};

void createMeshPipeline(Pipeline& result, const Device& device);
void createReformPipeline(Pipeline& result, const Device& device);
// The crowd's skinning (compute: each selected vertex of an instance blended by its pose block).
void createSkinPipeline(Pipeline& result, const Device& device);
void destroyPipeline(Pipeline& pipeline, const Device& device);

}  // namespace tessera
