// Vulkan results are checked by VK_CHECK, which is never compiled out and names the call and the
// VkResult. Device loss and out-of-memory become VulkanError, a clean user-facing failure.
#pragma once

#include <vulkan/vulkan.h>

#include <stdexcept>
#include <string>

namespace nebel::vk {

const char* resultName(VkResult result);

class VulkanError : public std::runtime_error {
 public:
  VulkanError(const std::string& message, VkResult result) : std::runtime_error(message), result(result) {}
  VkResult result;
};

[[noreturn]] void throwResult(const char* call, VkResult result, const char* file, int line);

}  // namespace nebel::vk

#define VK_CHECK(call)                                                                   \
  do {                                                                                   \
    VkResult vkCheckResult_ = (call);                                                    \
    if (vkCheckResult_ < 0) ::nebel::vk::throwResult(#call, vkCheckResult_, __FILE__, __LINE__); \
  } while (0)
