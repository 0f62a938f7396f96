#pragma once
// The one way Vulkan results are checked in Tessera.
//
// VK_CHECK(call) accepts only VK_SUCCESS; VK_CHECK_ALLOW(call, other) names the one other
// result the caller handles. Any other result logs the call, the result and where, and
// throws VulkanError: a worker's top level turns that into a non-zero exit the coordinator sees.

#include <stdexcept>

#include <vulkan/vulkan.h>

namespace tessera {

class VulkanError : public std::runtime_error {
public:
    VulkanError(const std::string& message, VkResult r) : std::runtime_error(message), result(r) {}
    VkResult result;
};

const char* vkResultName(VkResult result);
[[noreturn]] void failVulkan(const char* call, VkResult result, const char* file, int line);

}  // namespace tessera

#define VK_CHECK(call)                                                              \
    do {                                                                            \
        VkResult vk_check_result_ = (call);                                         \
        if (vk_check_result_ != VK_SUCCESS)                                         \
            ::tessera::failVulkan(#call, vk_check_result_, __FILE__, __LINE__);    \
    } while (0)

#define VK_CHECK_ALLOW(call, allowed)                                               \
    [&] {                                                                           \
        VkResult vk_check_result_ = (call);                                         \
        if (vk_check_result_ != VK_SUCCESS && vk_check_result_ != (allowed))        \
            ::tessera::failVulkan(#call, vk_check_result_, __FILE__, __LINE__);    \
        return vk_check_result_;                                                    \
    }()
