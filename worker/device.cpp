#include "device.h"

#include <cstdlib>
#include <cstring>

#include <spdlog/spdlog.h>

#include "util/error.h"
#include "vk_check.h"

namespace tessera {

static constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

static bool hasInstanceExtension(const char* name)
{
    uint32_t count = 0;
    VK_CHECK(vkEnumerateInstanceExtensionProperties(nullptr, &count, nullptr));
    std::vector<VkExtensionProperties> extensions(count);
    VK_CHECK_ALLOW(vkEnumerateInstanceExtensionProperties(nullptr, &count, extensions.data()), VK_INCOMPLETE);
    for (const auto& e : extensions)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

static bool hasLayer(const char* name)
{
    uint32_t count = 0;
    VK_CHECK(vkEnumerateInstanceLayerProperties(&count, nullptr));
    std::vector<VkLayerProperties> layers(count);
    VK_CHECK_ALLOW(vkEnumerateInstanceLayerProperties(&count, layers.data()), VK_INCOMPLETE);
    for (const auto& l : layers)
        if (std::strcmp(l.layerName, name) == 0) return true;
    return false;
}

static VKAPI_ATTR VkBool32 VKAPI_CALL debugCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT, const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                   void* user)
{
    if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
        static_cast<std::atomic<uint64_t>*>(user)->fetch_add(1, std::memory_order_relaxed);
        spdlog::error("vulkan validation: {}", data->pMessage ? data->pMessage : "(no message)");
    } else {
        spdlog::debug("vulkan: {}", data->pMessage ? data->pMessage : "");
    }
    return VK_FALSE;
}

static VkDebugUtilsMessengerCreateInfoEXT messengerInfo(std::atomic<uint64_t>* counter)
{
    VkDebugUtilsMessengerCreateInfoEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    info.pfnUserCallback = debugCallback;
    info.pUserData = counter;
    return info;
}

static bool hasDeviceExtension(VkPhysicalDevice physical, const char* name)
{
    uint32_t count = 0;
    VK_CHECK(vkEnumerateDeviceExtensionProperties(physical, nullptr, &count, nullptr));
    std::vector<VkExtensionProperties> extensions(count);
    VK_CHECK_ALLOW(vkEnumerateDeviceExtensionProperties(physical, nullptr, &count, extensions.data()), VK_INCOMPLETE);
    for (const auto& e : extensions)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

static VkInstance createInstance(bool validation, bool debug_utils, bool presentation, std::atomic<uint64_t>* counter)
{
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "tessera";
    app.pEngineName = "tessera";
    app.apiVersion = VK_API_VERSION_1_3;

    std::vector<const char*> layers;
    std::vector<const char*> extensions;
    if (validation) layers.push_back(kValidationLayer);
    if (debug_utils) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    if (presentation) {
        extensions.push_back(VK_KHR_SURFACE_EXTENSION_NAME);
        extensions.push_back("VK_KHR_xcb_surface");
    }

    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pApplicationInfo = &app;
    info.enabledLayerCount = uint32_t(layers.size());
    info.ppEnabledLayerNames = layers.data();
    info.enabledExtensionCount = uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    // Also report what goes wrong inside vkCreateInstance itself.
    VkDebugUtilsMessengerCreateInfoEXT messenger = messengerInfo(counter);
    if (validation && debug_utils) info.pNext = &messenger;

    VkInstance instance = VK_NULL_HANDLE;
    if (VK_CHECK_ALLOW(vkCreateInstance(&info, nullptr, &instance), VK_ERROR_INCOMPATIBLE_DRIVER) != VK_SUCCESS)
        failDevice("no Vulkan driver found (Debian: mesa-vulkan-drivers provides lavapipe)");
    return instance;
}

static std::vector<VkPhysicalDevice> physicalDevices(VkInstance instance)
{
    uint32_t count = 0;
    VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
    std::vector<VkPhysicalDevice> devices(count);
    VK_CHECK_ALLOW(vkEnumeratePhysicalDevices(instance, &count, devices.data()), VK_INCOMPLETE);
    devices.resize(count);
    return devices;
}

// The graphics queue family, one with timestamps if there is one, and its timestampValidBits
// (0: the queue has no timestamps). UINT32_MAX when the device has no graphics queue.
static uint32_t graphicsQueueFamily(VkPhysicalDevice physical, uint32_t& timestamp_bits)
{
    uint32_t count = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, nullptr);
    std::vector<VkQueueFamilyProperties> families(count);
    vkGetPhysicalDeviceQueueFamilyProperties(physical, &count, families.data());
    timestamp_bits = 0;
    for (uint32_t i = 0; i < count; ++i)
        if ((families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) && families[i].timestampValidBits > 0) {
            timestamp_bits = families[i].timestampValidBits;
            return i;
        }
    for (uint32_t i = 0; i < count; ++i)
        if (families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) return i;
    return UINT32_MAX;
}

void createDevice(Device& result, const DeviceOptions& options)
{
    const char* env = std::getenv("TESSERA_VALIDATION");
    bool validation = options.validation || (env && std::strcmp(env, "1") == 0);
    if (validation && !hasLayer(kValidationLayer))
        failDevice("validation requested but {} is not installed (Debian: vulkan-validationlayers)", kValidationLayer);
    bool debug_utils = hasInstanceExtension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);

    if (options.presentation && (!hasInstanceExtension(VK_KHR_SURFACE_EXTENSION_NAME) || !hasInstanceExtension("VK_KHR_xcb_surface")))
        failDevice("--display x11: the Vulkan loader offers no VK_KHR_xcb_surface");
    result.validation = validation;
    result.presentation = options.presentation;
    result.instance = createInstance(validation, debug_utils, options.presentation, result.validation_messages.get());
    if (debug_utils) {
        auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(result.instance, "vkCreateDebugUtilsMessengerEXT"));
        VkDebugUtilsMessengerCreateInfoEXT info = messengerInfo(result.validation_messages.get());
        if (create) VK_CHECK(create(result.instance, &info, nullptr, &result.messenger));
        result.set_object_name = reinterpret_cast<PFN_vkSetDebugUtilsObjectNameEXT>(
            vkGetInstanceProcAddr(result.instance, "vkSetDebugUtilsObjectNameEXT"));
        result.begin_label = reinterpret_cast<PFN_vkCmdBeginDebugUtilsLabelEXT>(
            vkGetInstanceProcAddr(result.instance, "vkCmdBeginDebugUtilsLabelEXT"));
        result.end_label = reinterpret_cast<PFN_vkCmdEndDebugUtilsLabelEXT>(
            vkGetInstanceProcAddr(result.instance, "vkCmdEndDebugUtilsLabelEXT"));
    }

    std::vector<VkPhysicalDevice> devices = physicalDevices(result.instance);
    if (devices.empty()) failDevice("no Vulkan device found (Debian: mesa-vulkan-drivers provides lavapipe)");
    if (options.index >= devices.size())
        failInput("--device {}: only {} Vulkan device(s) present", options.index, devices.size());
    result.index = options.index;
    result.physical = devices[options.index];
    vkGetPhysicalDeviceProperties(result.physical, &result.properties);
    vkGetPhysicalDeviceMemoryProperties(result.physical, &result.memory);
    if (result.properties.apiVersion < VK_API_VERSION_1_3)
        failDevice("Vulkan device '{}' supports only Vulkan {}.{}; Tessera needs 1.3", result.properties.deviceName,
                   VK_API_VERSION_MAJOR(result.properties.apiVersion), VK_API_VERSION_MINOR(result.properties.apiVersion));

    VkPhysicalDeviceVulkan13Features supported13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
    VkPhysicalDeviceVulkan12Features supported12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    supported12.pNext = &supported13;
    VkPhysicalDeviceFeatures2 supported{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    supported.pNext = &supported12;
    vkGetPhysicalDeviceFeatures2(result.physical, &supported);
    if (!supported.features.multiDrawIndirect || !supported.features.drawIndirectFirstInstance ||
        !supported.features.shaderInt64 || !supported12.bufferDeviceAddress || !supported13.dynamicRendering ||
        !supported13.synchronization2)
        failDevice("Vulkan device '{}' lacks multiDrawIndirect, drawIndirectFirstInstance, shaderInt64, bufferDeviceAddress, "
                   "dynamicRendering or synchronization2",
                   result.properties.deviceName);
    VkPhysicalDeviceMaintenance4Properties maintenance4{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_4_PROPERTIES};
    VkPhysicalDeviceVulkan11Properties properties11{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_1_PROPERTIES};
    properties11.pNext = &maintenance4;
    VkPhysicalDeviceProperties2 properties2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    properties2.pNext = &properties11;
    vkGetPhysicalDeviceProperties2(result.physical, &properties2);
    result.max_allocation_bytes = properties11.maxMemoryAllocationSize;
    result.max_buffer_bytes = maintenance4.maxBufferSize;
    for (uint32_t h = 0; h < result.memory.memoryHeapCount; ++h)
        if (result.memory.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
            result.device_local_bytes = std::max<uint64_t>(result.device_local_bytes, result.memory.memoryHeaps[h].size);

    result.queue_family = graphicsQueueFamily(result.physical, result.timestamp_bits);
    if (result.queue_family == UINT32_MAX) failDevice("Vulkan device '{}' has no graphics queue", result.properties.deviceName);

    float priority = 1.0f;
    VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    queue_info.queueFamilyIndex = result.queue_family;
    queue_info.queueCount = 1;
    queue_info.pQueuePriorities = &priority;

    VkPhysicalDeviceVulkan13Features enabled13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
    enabled13.dynamicRendering = VK_TRUE;
    enabled13.synchronization2 = VK_TRUE;
    VkPhysicalDeviceVulkan12Features enabled12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES};
    enabled12.pNext = &enabled13;
    enabled12.bufferDeviceAddress = VK_TRUE;  // the shaders reach the page pool and frame records by address
    VkPhysicalDeviceFeatures2 enabled{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    enabled.pNext = &enabled12;
    enabled.features.multiDrawIndirect = VK_TRUE;
    enabled.features.drawIndirectFirstInstance = VK_TRUE;
    enabled.features.shaderInt64 = VK_TRUE;

    std::vector<const char*> device_extensions;
    if (options.presentation) {
        if (!hasDeviceExtension(result.physical, VK_KHR_SWAPCHAIN_EXTENSION_NAME))
            failDevice("--display x11: Vulkan device '{}' has no VK_KHR_swapchain", result.properties.deviceName);
        device_extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    }
    VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
    info.pNext = &enabled;
    info.queueCreateInfoCount = 1;
    info.pQueueCreateInfos = &queue_info;
    info.enabledExtensionCount = uint32_t(device_extensions.size());
    info.ppEnabledExtensionNames = device_extensions.data();
    VK_CHECK(vkCreateDevice(result.physical, &info, nullptr, &result.device));
    vkGetDeviceQueue(result.device, result.queue_family, 0, &result.queue);
    nameObject(result, VK_OBJECT_TYPE_QUEUE, result.queue, "tessera queue");
    spdlog::info("vulkan device {}: {}{}", result.index, result.properties.deviceName, validation ? " (validation on)" : "");
}

void destroyDevice(Device& device)
{
    if (device.device) {
        VK_CHECK(vkDeviceWaitIdle(device.device));
        vkDestroyDevice(device.device, nullptr);
    }
    if (device.messenger) {
        auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(device.instance, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy) destroy(device.instance, device.messenger, nullptr);
    }
    if (device.instance) vkDestroyInstance(device.instance, nullptr);
    device.device = VK_NULL_HANDLE;
    device.messenger = VK_NULL_HANDLE;
    device.instance = VK_NULL_HANDLE;
}

std::vector<std::string> listDevices()
{
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.apiVersion = VK_API_VERSION_1_3;
    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pApplicationInfo = &app;
    VkInstance instance = VK_NULL_HANDLE;
    if (VK_CHECK_ALLOW(vkCreateInstance(&info, nullptr, &instance), VK_ERROR_INCOMPATIBLE_DRIVER) != VK_SUCCESS)
        failDevice("no Vulkan driver found (Debian: mesa-vulkan-drivers provides lavapipe)");
    std::vector<std::string> names;
    for (VkPhysicalDevice d : physicalDevices(instance)) {
        VkPhysicalDeviceProperties p;
        vkGetPhysicalDeviceProperties(d, &p);
        names.emplace_back(p.deviceName);
    }
    vkDestroyInstance(instance, nullptr);
    return names;
}

void setObjectName(const Device& device, VkObjectType type, uint64_t handle, const std::string& name)
{
    if (!device.set_object_name || !device.device) return;
    VkDebugUtilsObjectNameInfoEXT info{VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT};
    info.objectType = type;
    info.objectHandle = handle;
    info.pObjectName = name.c_str();
    VK_CHECK(device.set_object_name(device.device, &info));
}

}  // namespace tessera
