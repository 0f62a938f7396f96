#pragma once
// Buffers and images as plain structs with create/destroy pairs.

#include <string>

#include <vulkan/vulkan.h>

#include "device.h"

namespace tessera {

struct Buffer {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    void* data = nullptr;  // persistently mapped when the memory is host-visible
    VkDeviceSize allocated = 0;  // bytes of device memory behind it
    VkDeviceAddress address = 0;  // with VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT
};

// Memory preference for a buffer.
enum class MemoryUse {
    DeviceLocal,  // geometry: device-local; mapped too where the device allows (UMA, ReBAR)
    Upload,       // staging and per-frame data written by the CPU
    Readback,     // what the CPU reads back: host-visible, cached where possible
};

// Creates a buffer (with a device address when `usage` asks for one); throws DeviceError when
// the device cannot hold `size` bytes in one allocation (naming the need and the limit),
// VulkanError for failed calls. Every allocation is counted in Device::allocated_bytes.
void createBuffer(Buffer& result, const Device& device, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use,
                  const std::string& name);
void destroyBuffer(Buffer& buffer, const Device& device);

struct Image {
    VkImage image = VK_NULL_HANDLE;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkImageView view = VK_NULL_HANDLE;
    VkFormat format = VK_FORMAT_UNDEFINED;
    VkExtent2D extent{};
    VkDeviceSize allocated = 0;
};

void createImage(Image& result, const Device& device, VkExtent2D extent, VkFormat format, VkImageUsageFlags usage,
                 VkImageAspectFlags aspect, const std::string& name);
void destroyImage(Image& image, const Device& device);

// One-shot command recording on the device's queue, waited for before returning.
struct CommandContext {
    VkCommandPool pool = VK_NULL_HANDLE;
    VkCommandBuffer commands = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
};
void createCommandContext(CommandContext& result, const Device& device, const std::string& name);
void destroyCommandContext(CommandContext& context, const Device& device);
VkCommandBuffer beginCommands(const Device& device, CommandContext& context);
void submitAndWait(const Device& device, CommandContext& context);
// submitAndWait in two halves, so that the CPU can work while the device runs a submission.
void submitCommands(const Device& device, CommandContext& context);
void waitForCommands(const Device& device, CommandContext& context);

}  // namespace tessera
