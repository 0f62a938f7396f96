#include "resources.h"

#include <algorithm>

#include "util/error.h"
#include "vk_check.h"

namespace tessera {

static uint32_t findMemoryType(const Device& device, uint32_t type_bits, VkMemoryPropertyFlags required,
                               VkMemoryPropertyFlags preferred)
{
    for (VkMemoryPropertyFlags want : {required | preferred, required}) {
        for (uint32_t i = 0; i < device.memory.memoryTypeCount; ++i) {
            if ((type_bits & (1u << i)) && (device.memory.memoryTypes[i].propertyFlags & want) == want) return i;
        }
    }
    return UINT32_MAX;
}

static VkDeviceMemory allocate(const Device& device, const VkMemoryRequirements& requirements, MemoryUse use,
                               const std::string& name, bool& host_visible, bool device_address = false)
{
    VkMemoryPropertyFlags required = 0, preferred = 0;
    switch (use) {
    case MemoryUse::DeviceLocal:
        required = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
        break;
    case MemoryUse::Upload:
        required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        break;
    case MemoryUse::Readback:
        required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
        preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
        break;
    }
    uint32_t type = findMemoryType(device, requirements.memoryTypeBits, required, preferred);
    if (type == UINT32_MAX) failDevice("{}: no suitable Vulkan memory type on '{}'", name, device.properties.deviceName);
    const VkMemoryType& memory_type = device.memory.memoryTypes[type];
    VkDeviceSize heap = device.memory.memoryHeaps[memory_type.heapIndex].size;
    if (requirements.size > heap)
        failDevice("{}: needs {:.2f} GiB of device memory but '{}' has a {:.2f} GiB heap", name,
                   double(requirements.size) / double(1ull << 30), device.properties.deviceName, double(heap) / double(1ull << 30));
    host_visible = memory_type.propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT;

    VkMemoryAllocateFlagsInfo flags{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
    flags.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
    VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    if (device_address) info.pNext = &flags;
    info.allocationSize = requirements.size;
    info.memoryTypeIndex = type;
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkResult r = vkAllocateMemory(device.device, &info, nullptr, &memory);
    if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
        failDevice("{}: {:.2f} GiB does not fit in the memory of '{}' ({})", name, double(requirements.size) / double(1ull << 30),
                   device.properties.deviceName, vkResultName(r));
    VK_CHECK(r);
    nameObject(device, VK_OBJECT_TYPE_DEVICE_MEMORY, memory, name + " memory");
    device.allocated_bytes->fetch_add(requirements.size, std::memory_order_relaxed);
    return memory;
}

void createBuffer(Buffer& result, const Device& device, VkDeviceSize size, VkBufferUsageFlags usage, MemoryUse use,
                  const std::string& name)
{
    size = std::max<VkDeviceSize>(size, 16);
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = size;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VK_CHECK(vkCreateBuffer(device.device, &info, nullptr, &result.buffer));
    nameObject(device, VK_OBJECT_TYPE_BUFFER, result.buffer, name);

    VkMemoryRequirements requirements;
    vkGetBufferMemoryRequirements(device.device, result.buffer, &requirements);
    bool host_visible = false;
    try {
        result.memory = allocate(device, requirements, use, name, host_visible,
                                 (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) != 0);
    } catch (...) {
        vkDestroyBuffer(device.device, result.buffer, nullptr);
        result.buffer = VK_NULL_HANDLE;
        throw;
    }
    VK_CHECK(vkBindBufferMemory(device.device, result.buffer, result.memory, 0));
    result.size = size;
    result.allocated = requirements.size;
    if (usage & VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT) {
        VkBufferDeviceAddressInfo address{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
        address.buffer = result.buffer;
        result.address = vkGetBufferDeviceAddress(device.device, &address);
    }
    if (host_visible) VK_CHECK(vkMapMemory(device.device, result.memory, 0, VK_WHOLE_SIZE, 0, &result.data));
}

void destroyBuffer(Buffer& buffer, const Device& device)
{
    if (buffer.buffer) vkDestroyBuffer(device.device, buffer.buffer, nullptr);
    if (buffer.memory) {
        vkFreeMemory(device.device, buffer.memory, nullptr);
        device.allocated_bytes->fetch_sub(buffer.allocated, std::memory_order_relaxed);
    }
    buffer = Buffer{};
}

void createImage(Image& result, const Device& device, VkExtent2D extent, VkFormat format, VkImageUsageFlags usage,
                 VkImageAspectFlags aspect, const std::string& name)
{
    uint32_t max_dimension = device.properties.limits.maxImageDimension2D;
    if (extent.width > max_dimension || extent.height > max_dimension)
        failDevice("{}: {}x{} pixels exceeds the device's largest image ({} pixels a side)", name, extent.width, extent.height,
                   max_dimension);
    VkImageCreateInfo info{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {extent.width, extent.height, 1};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = VK_SAMPLE_COUNT_1_BIT;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    VK_CHECK(vkCreateImage(device.device, &info, nullptr, &result.image));
    nameObject(device, VK_OBJECT_TYPE_IMAGE, result.image, name);

    VkMemoryRequirements requirements;
    vkGetImageMemoryRequirements(device.device, result.image, &requirements);
    bool host_visible = false;
    result.memory = allocate(device, requirements, MemoryUse::DeviceLocal, name, host_visible);
    result.allocated = requirements.size;
    VK_CHECK(vkBindImageMemory(device.device, result.image, result.memory, 0));

    VkImageViewCreateInfo view{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    view.image = result.image;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = format;
    view.subresourceRange = {aspect, 0, 1, 0, 1};
    VK_CHECK(vkCreateImageView(device.device, &view, nullptr, &result.view));
    nameObject(device, VK_OBJECT_TYPE_IMAGE_VIEW, result.view, name + " view");
    result.format = format;
    result.extent = extent;
}

void destroyImage(Image& image, const Device& device)
{
    if (image.view) vkDestroyImageView(device.device, image.view, nullptr);
    if (image.image) vkDestroyImage(device.device, image.image, nullptr);
    if (image.memory) {
        vkFreeMemory(device.device, image.memory, nullptr);
        device.allocated_bytes->fetch_sub(image.allocated, std::memory_order_relaxed);
    }
    image = Image{};
}

void createCommandContext(CommandContext& result, const Device& device, const std::string& name)
{
    VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = device.queue_family;
    VK_CHECK(vkCreateCommandPool(device.device, &pool, nullptr, &result.pool));
    nameObject(device, VK_OBJECT_TYPE_COMMAND_POOL, result.pool, name + " pool");

    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = result.pool;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(device.device, &alloc, &result.commands));
    nameObject(device, VK_OBJECT_TYPE_COMMAND_BUFFER, result.commands, name);

    VkFenceCreateInfo fence{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VK_CHECK(vkCreateFence(device.device, &fence, nullptr, &result.fence));
    nameObject(device, VK_OBJECT_TYPE_FENCE, result.fence, name + " fence");
}

void destroyCommandContext(CommandContext& context, const Device& device)
{
    if (context.fence) vkDestroyFence(device.device, context.fence, nullptr);
    if (context.pool) vkDestroyCommandPool(device.device, context.pool, nullptr);
    context = CommandContext{};
}

VkCommandBuffer beginCommands(const Device&, CommandContext& context)
{
    VK_CHECK(vkResetCommandBuffer(context.commands, 0));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(context.commands, &begin));
    return context.commands;
}

void submitAndWait(const Device& device, CommandContext& context)
{
    submitCommands(device, context);
    waitForCommands(device, context);
}

void submitCommands(const Device& device, CommandContext& context)
{
    VK_CHECK(vkEndCommandBuffer(context.commands));
    VkCommandBufferSubmitInfo command{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
    command.commandBuffer = context.commands;
    VkSubmitInfo2 submit{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
    submit.commandBufferInfoCount = 1;
    submit.pCommandBufferInfos = &command;
    VK_CHECK(vkQueueSubmit2(device.queue, 1, &submit, context.fence));
}

void waitForCommands(const Device& device, CommandContext& context)
{
    VK_CHECK(vkWaitForFences(device.device, 1, &context.fence, VK_TRUE, UINT64_MAX));
    VK_CHECK(vkResetFences(device.device, 1, &context.fence));
}

}  // namespace tessera

