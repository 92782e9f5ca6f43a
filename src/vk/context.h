// The Vulkan instance and device: Vulkan 1.3 with dynamic rendering and synchronization2, push
// descriptors; the Khronos validation layer (optionally with synchronization validation) whose
// messenger is chained into instance creation, so every message, even at creation, is counted.
#pragma once

#include "vk/vk.h"

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace nebel::vk {

class PipelineCache;

struct ContextOptions {
  std::string device;        // "" = best (discrete > integrated > virtual > cpu), else a name substring or index
  bool validation = false;   // also on when NEBEL_VALIDATION=1 (NEBEL_VALIDATION=sync adds synchronization validation)
  bool syncValidation = false;
  bool verbose = false;
  std::vector<const char*> instanceExtensions;  // e.g. from glfwGetRequiredInstanceExtensions
  bool needSwapchain = false;
  // Windowed use (nebel view): when set, only a device whose graphics+compute queue family can present
  // qualifies (e.g. glfwGetPhysicalDevicePresentationSupport). Headless use leaves it empty.
  std::function<bool(VkInstance, VkPhysicalDevice, uint32_t queueFamily)> canPresent;
};

struct DeviceSummary {
  std::string name;
  std::string type;  // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;
  uint32_t apiVersion = 0;
};

class Context {
 public:
  explicit Context(const ContextOptions& options);
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;  // graphics + compute
  uint32_t queueFamily = 0;
  VkCommandPool commandPool = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties{};
  VkPhysicalDeviceMemoryProperties memoryProperties{};
  DeviceSummary summary;
  double timestampPeriodNs = 1.0;
  bool timestampsSupported = false;
  bool depthClampSupported = false;  // enabled when the device has it (the fog passes use it)

  // Validation messages (warnings and errors) seen so far; tests fail when it is non-zero.
  uint32_t validationMessageCount() const { return validationMessages_.load(); }
  bool validationEnabled() const { return validation_; }

  // Records with `record`, submits, waits. For set-up work and readbacks.
  void submitOnce(const std::function<void(VkCommandBuffer)>& record);
  // vkWaitForFences without a timeout; every wait for submitted work goes through it.
  VkResult waitForFence(VkFence fence);

  uint32_t findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred = 0) const;

  static std::vector<DeviceSummary> listDevices();
  // Instances Contexts have created and not yet destroyed (tests/gpu/test_context.cpp: a constructor
  // that throws leaves none behind).
  static int liveInstances();

  // Device memory held now by Buffer and Image allocations, by their names (nebel render --stats
  // device_bytes): what a scene costs. Buffer and Image record and release their allocations.
  void trackAllocation(VkDeviceMemory memory, const char* name, VkDeviceSize bytes);
  void untrackAllocation(VkDeviceMemory memory);
  VkDeviceSize liveDeviceBytes() const;
  std::map<std::string, VkDeviceSize> liveDeviceBytesByName() const;

  PFN_vkCmdPushDescriptorSetKHR cmdPushDescriptorSet = nullptr;

  // The pipelines shared by everything drawn on this device (vk/pipeline.h), destroyed with it.
  PipelineCache& pipelines();

 private:
  std::unique_ptr<PipelineCache> pipelines_;
  std::mutex pipelinesMutex_;
  void createInstance(const ContextOptions& options);
  void chooseDevice(const ContextOptions& options);
  void createDevice(const ContextOptions& options);
  void destroy() noexcept;  // what exists, in reverse order; the destructor and a failed constructor
  static VkBool32 VKAPI_PTR messengerCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT types,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  std::atomic<uint32_t> validationMessages_{0};
  bool validation_ = false;
  bool syncValidation_ = false;
  mutable std::mutex allocationsMutex_;  // the viewer builds renderers on a worker thread
  std::unordered_map<VkDeviceMemory, std::pair<std::string, VkDeviceSize>> allocations_;
};

}  // namespace nebel::vk
