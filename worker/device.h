#pragma once
// The Vulkan instance and one logical device: what a worker owns of its GPU.

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

namespace tessera {

struct DeviceOptions {
    uint32_t index = 0;         // which physical device, in vkEnumeratePhysicalDevices order
    bool validation = false;    // Khronos validation layer; also on when TESSERA_VALIDATION=1
    bool presentation = false;  // X11 windows: VK_KHR_xcb_surface and VK_KHR_swapchain
};

struct Device {
    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    uint32_t queue_family = 0;
    uint32_t timestamp_bits = 0;  // the queue's timestampValidBits; 0: no timestamps, no device timings
    uint32_t index = 0;
    VkPhysicalDeviceProperties properties{};
    VkPhysicalDeviceMemoryProperties memory{};
    uint64_t device_local_bytes = 0;    // the largest device-local heap: the default memory budget
    uint64_t max_allocation_bytes = 0;  // maxMemoryAllocationSize
    uint64_t max_buffer_bytes = 0;      // maxBufferSize
    bool validation = false;
    bool presentation = false;
    PFN_vkSetDebugUtilsObjectNameEXT set_object_name = nullptr;
    PFN_vkCmdBeginDebugUtilsLabelEXT begin_label = nullptr;
    PFN_vkCmdEndDebugUtilsLabelEXT end_label = nullptr;
    // Warnings and errors reported by the validation layer; the tests require zero.
    std::unique_ptr<std::atomic<uint64_t>> validation_messages = std::make_unique<std::atomic<uint64_t>>(0);
    // Device memory allocated through createBuffer/createImage and not yet freed.
    std::unique_ptr<std::atomic<uint64_t>> allocated_bytes = std::make_unique<std::atomic<uint64_t>>(0);
};

// Creates instance, debug messenger and device. Throws InputError for a device index that
// does not exist, DeviceError when there is no Vulkan driver or device or the device lacks
// what Tessera needs (Vulkan 1.3, multi-draw indirect, buffer device addresses, 64-bit shader
// integers; with presentation, X11 surfaces and swapchains; the validation layer when asked
// for), VulkanError for failed calls.
void createDevice(Device& result, const DeviceOptions& options);
void destroyDevice(Device& device);

// The names of the physical devices present, in index order.
std::vector<std::string> listDevices();

// Names an object for captures and validation messages (no-op without debug utils).
void setObjectName(const Device& device, VkObjectType type, uint64_t handle, const std::string& name);

template <typename Handle>
void nameObject(const Device& device, VkObjectType type, Handle handle, const std::string& name)
{
    setObjectName(device, type, reinterpret_cast<uint64_t>(handle), name);
}

}  // namespace tessera
