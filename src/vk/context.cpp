// Instance, validation messenger, device choice and the single graphics+compute queue.
#include "vk/context.h"

#include "vk/pipeline.h"

#include "core/error.h"
#include "vk/submit.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#if defined(__SANITIZE_ADDRESS__)
#include <dlfcn.h>
#endif

namespace nebel::vk {

const char* resultName(VkResult r) {
  switch (r) {
#define CASE(x) case x: return #x;
    CASE(VK_SUCCESS) CASE(VK_NOT_READY) CASE(VK_TIMEOUT) CASE(VK_INCOMPLETE)
    CASE(VK_ERROR_OUT_OF_HOST_MEMORY) CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY) CASE(VK_ERROR_INITIALIZATION_FAILED)
    CASE(VK_ERROR_DEVICE_LOST) CASE(VK_ERROR_MEMORY_MAP_FAILED) CASE(VK_ERROR_LAYER_NOT_PRESENT)
    CASE(VK_ERROR_EXTENSION_NOT_PRESENT) CASE(VK_ERROR_FEATURE_NOT_PRESENT) CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    CASE(VK_ERROR_TOO_MANY_OBJECTS) CASE(VK_ERROR_FORMAT_NOT_SUPPORTED) CASE(VK_ERROR_FRAGMENTED_POOL)
    CASE(VK_ERROR_OUT_OF_POOL_MEMORY) CASE(VK_ERROR_SURFACE_LOST_KHR) CASE(VK_ERROR_OUT_OF_DATE_KHR)
    CASE(VK_SUBOPTIMAL_KHR) CASE(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
#undef CASE
    default: return "VK_ERROR_UNKNOWN";
  }
}

void throwResult(const char* call, VkResult result, const char* file, int line) {
  std::string msg;
  if (result == VK_ERROR_OUT_OF_DEVICE_MEMORY || result == VK_ERROR_OUT_OF_HOST_MEMORY)
    msg = fmt::format("out of {} memory ({} in {})", result == VK_ERROR_OUT_OF_DEVICE_MEMORY ? "device" : "host",
                      resultName(result), call);
  else if (result == VK_ERROR_DEVICE_LOST)
    msg = fmt::format("the Vulkan device was lost ({} in {})", resultName(result), call);
  else
    msg = fmt::format("Vulkan call failed: {} returned {} ({}:{})", call, resultName(result), file, line);
  throw VulkanError(msg, result);
}

namespace {

const char* typeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

// Test hooks: NEBEL_LIMIT_STORAGE_BUFFER_RANGE=bytes and NEBEL_LIMIT_IMAGE_DIMENSION_3D=texels lower the
// device's maxStorageBufferRange and maxImageDimension3D (never raise them), so tests on lavapipe can
// reach the code paths of devices with small limits (mesh slabs, clamped tables and density images).
// Under AddressSanitizer (tools/test --sanitize): the Vulkan loader unloads the driver and the layers
// at vkDestroyInstance, so LeakSanitizer, running at exit, could not name the libraries that hold
// their one-time allocations, and tests/sanitize/lsan.supp could not suppress them by library. One
// extra reference each keeps them mapped. Nothing else changes; release builds do not do this.
void keepVulkanLibrariesMappedForLeakReports() {
#if defined(__SANITIZE_ADDRESS__)
  static const bool pinned = [] {
    for (const char* lib : {"libvulkan.so.1", "libvulkan_lvp.so", "libVkLayer_khronos_validation.so"})
      (void)dlopen(lib, RTLD_LAZY | RTLD_LOCAL | RTLD_NODELETE);
    return true;
  }();
  (void)pinned;
#endif
}

void lowerLimitsForTests(VkPhysicalDeviceLimits& limits) {
  auto lower = [](const char* name, uint32_t& limit) {
    const char* env = std::getenv(name);
    if (!env || !*env) return;
    char* end = nullptr;
    unsigned long long v = std::strtoull(env, &end, 10);
    if (*end != '\0' || v == 0) fail("{}={}: expected a positive integer", name, env);
    limit = uint32_t(std::min<unsigned long long>(v, limit));
  };
  lower("NEBEL_LIMIT_STORAGE_BUFFER_RANGE", limits.maxStorageBufferRange);
  lower("NEBEL_LIMIT_IMAGE_DIMENSION_3D", limits.maxImageDimension3D);
}

int typeScore(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower((unsigned char)c));
  return s;
}

bool hasLayer(const char* name) {
  uint32_t n = 0;
  vkEnumerateInstanceLayerProperties(&n, nullptr);
  std::vector<VkLayerProperties> layers(n);
  vkEnumerateInstanceLayerProperties(&n, layers.data());
  for (auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

VkInstance createBareInstance() {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.apiVersion = VK_API_VERSION_1_3;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  VkInstance inst = VK_NULL_HANDLE;
  VK_CHECK(vkCreateInstance(&ci, nullptr, &inst));
  return inst;
}

std::vector<VkPhysicalDevice> physicalDevices(VkInstance inst) {
  uint32_t n = 0;
  VK_CHECK(vkEnumeratePhysicalDevices(inst, &n, nullptr));
  std::vector<VkPhysicalDevice> devs(n);
  VK_CHECK(vkEnumeratePhysicalDevices(inst, &n, devs.data()));
  return devs;
}

DeviceSummary summarise(VkPhysicalDevice pd) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &driver};
  vkGetPhysicalDeviceProperties2(pd, &p2);
  DeviceSummary s;
  s.name = p2.properties.deviceName;
  s.type = typeName(p2.properties.deviceType);
  s.driver = std::string(driver.driverName) + " " + driver.driverInfo;
  s.apiVersion = p2.properties.apiVersion;
  return s;
}

// The first queue family with graphics and compute (and presentation, when asked), or -1.
int graphicsComputeFamily(VkInstance inst, VkPhysicalDevice pd, const ContextOptions& options) {
  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> families(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, families.data());
  for (uint32_t i = 0; i < nq; ++i)
    if ((families[i].queueFlags & (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) == (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT) &&
        (!options.canPresent || options.canPresent(inst, pd, i)))
      return int(i);
  return -1;
}

std::atomic<int> g_liveInstances{0};

}  // namespace

int Context::liveInstances() { return g_liveInstances.load(); }

std::vector<DeviceSummary> Context::listDevices() {
  struct Instance {
    VkInstance handle = createBareInstance();
    ~Instance() { vkDestroyInstance(handle, nullptr); }
  } inst;  // destroyed also when enumerating throws
  std::vector<DeviceSummary> out;
  for (VkPhysicalDevice pd : physicalDevices(inst.handle)) out.push_back(summarise(pd));
  return out;
}

VkBool32 VKAPI_PTR Context::messengerCallback(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                              VkDebugUtilsMessageTypeFlagsEXT,
                                              const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  auto* self = static_cast<Context*>(user);
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    self->validationMessages_++;
    std::fprintf(stderr, "nebel: validation %s: %s\n",
                 severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT ? "error" : "warning",
                 data && data->pMessage ? data->pMessage : "");
  }
  return VK_FALSE;
}

Context::Context(const ContextOptions& options) {
  keepVulkanLibrariesMappedForLeakReports();
  // A constructor that throws runs no destructor: whatever was created before the throw (instance,
  // messenger, device, pool; a --device that names no device fails after the instance exists) is
  // destroyed here. destroy() skips the handles still null.
  try {
    createInstance(options);
    chooseDevice(options);
    createDevice(options);
  } catch (...) {
    destroy();
    throw;
  }
  if (options.verbose)
    std::fprintf(stderr, "nebel: device %s (%s, %s), Vulkan %u.%u%s\n", summary.name.c_str(), summary.type.c_str(),
                 summary.driver.c_str(), VK_API_VERSION_MAJOR(summary.apiVersion), VK_API_VERSION_MINOR(summary.apiVersion),
                 validation_ ? (syncValidation_ ? ", validation + sync validation" : ", validation") : "");
}

// The instance, with the validation layer and its messenger when asked.
void Context::createInstance(const ContextOptions& options) {
  const char* env = std::getenv("NEBEL_VALIDATION");
  bool envSync = env && std::strcmp(env, "sync") == 0;
  validation_ = options.validation || options.syncValidation || (env && (std::strcmp(env, "1") == 0 || envSync));
  syncValidation_ = options.syncValidation || envSync;
  if (validation_ && !hasLayer("VK_LAYER_KHRONOS_validation"))
    throw VulkanError("validation requested but VK_LAYER_KHRONOS_validation is not installed (package vulkan-validationlayers)",
                      VK_ERROR_LAYER_NOT_PRESENT);

  std::vector<const char*> extensions = options.instanceExtensions;
  std::vector<const char*> layers;
  VkDebugUtilsMessengerCreateInfoEXT messengerInfo{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messengerInfo.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messengerInfo.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messengerInfo.pfnUserCallback = messengerCallback;
  messengerInfo.pUserData = this;
  VkValidationFeatureEnableEXT syncFeature = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = &syncFeature;

  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "nebel";
  app.apiVersion = VK_API_VERSION_1_3;
  VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ci.pApplicationInfo = &app;
  if (validation_) {
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    // Chained into instance creation, so messages from vkCreateInstance itself are counted too.
    ci.pNext = &messengerInfo;
    if (syncValidation_) messengerInfo.pNext = &features;
  }
  ci.enabledLayerCount = uint32_t(layers.size());
  ci.ppEnabledLayerNames = layers.data();
  ci.enabledExtensionCount = uint32_t(extensions.size());
  ci.ppEnabledExtensionNames = extensions.data();
  VK_CHECK(vkCreateInstance(&ci, nullptr, &instance));
  g_liveInstances++;
  if (validation_) {
    auto create = (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT");
    messengerInfo.pNext = nullptr;
    VK_CHECK(create(instance, &messengerInfo, nullptr, &messenger_));
  }
}

// Device choice: explicit --device (index or name substring), else the best type with Vulkan 1.3;
// its properties (limits lowered by the test hooks) and queue family.
void Context::chooseDevice(const ContextOptions& options) {
  std::vector<VkPhysicalDevice> devs = physicalDevices(instance);
  std::vector<DeviceSummary> sums;
  for (auto pd : devs) sums.push_back(summarise(pd));
  auto listing = [&] {
    std::string s;
    for (size_t i = 0; i < sums.size(); ++i) s += fmt::format("\n  {}: {} ({})", i, sums[i].name, sums[i].type);
    return s;
  };
  int chosen = -1;
  if (!options.device.empty()) {
    bool digits = std::all_of(options.device.begin(), options.device.end(), [](char c) { return std::isdigit((unsigned char)c); });
    if (digits) {
      size_t idx = std::stoul(options.device);
      if (idx < devs.size()) chosen = int(idx);
    } else {
      for (size_t i = 0; i < sums.size() && chosen < 0; ++i)
        if (lower(sums[i].name).find(lower(options.device)) != std::string::npos) chosen = int(i);
    }
    if (chosen < 0) fail("--device {}: no such Vulkan device; devices are:{}", options.device, listing());
    if (sums[size_t(chosen)].apiVersion < VK_API_VERSION_1_3)
      fail("--device {}: {} supports only Vulkan {}.{}; nebel needs 1.3", options.device, sums[size_t(chosen)].name,
           VK_API_VERSION_MAJOR(sums[size_t(chosen)].apiVersion), VK_API_VERSION_MINOR(sums[size_t(chosen)].apiVersion));
  } else {
    int best = -1;
    for (size_t i = 0; i < devs.size(); ++i) {
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(devs[i], &p);
      if (p.apiVersion < VK_API_VERSION_1_3) continue;
      if (options.canPresent && graphicsComputeFamily(instance, devs[i], options) < 0) continue;  // cannot show a window
      if (typeScore(p.deviceType) > best) best = typeScore(p.deviceType), chosen = int(i);
    }
    if (chosen < 0) fail("no Vulkan 1.3 device found (install mesa-vulkan-drivers for lavapipe); devices are:{}", listing());
  }
  physicalDevice = devs[size_t(chosen)];
  summary = sums[size_t(chosen)];
  vkGetPhysicalDeviceProperties(physicalDevice, &properties);
  lowerLimitsForTests(properties.limits);
  vkGetPhysicalDeviceMemoryProperties(physicalDevice, &memoryProperties);
  timestampPeriodNs = properties.limits.timestampPeriod;

  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> families(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice, &nq, families.data());
  bool found = false;
  for (uint32_t i = 0; i < nq && !found; ++i) {
    if ((families[i].queueFlags & (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) == (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) {
      queueFamily = i;
      found = true;
      timestampsSupported = families[i].timestampValidBits > 0;
    }
  }
  if (!found) fail("{}: no queue with graphics and compute", summary.name);
  if (options.canPresent) {
    int family = graphicsComputeFamily(instance, physicalDevice, options);
    if (family < 0) fail("{}: no graphics+compute queue can present to the window", summary.name);
    queueFamily = uint32_t(family);
    timestampsSupported = families[queueFamily].timestampValidBits > 0;
  }
}

// The logical device with the features nebel uses, its queue and command pool.
void Context::createDevice(const ContextOptions& options) {
  VkPhysicalDeviceVulkan13Features f13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  VkPhysicalDeviceVulkan12Features f12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &f13};
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &f12};
  vkGetPhysicalDeviceFeatures2(physicalDevice, &f2);
  if (!f13.dynamicRendering || !f13.synchronization2)
    fail("{}: needs dynamicRendering and synchronization2", summary.name);
  VkPhysicalDeviceVulkan13Features e13{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_3_FEATURES};
  e13.dynamicRendering = VK_TRUE;
  e13.synchronization2 = VK_TRUE;
  e13.maintenance4 = f13.maintenance4;
  VkPhysicalDeviceVulkan12Features e12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &e13};
  e12.hostQueryReset = f12.hostQueryReset;
  e12.scalarBlockLayout = f12.scalarBlockLayout;
  e12.shaderFloat16 = VK_FALSE;
  VkPhysicalDeviceFeatures2 e2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &e12};
  e2.features.fragmentStoresAndAtomics = f2.features.fragmentStoresAndAtomics;
  e2.features.shaderInt64 = f2.features.shaderInt64;
  e2.features.shaderFloat64 = f2.features.shaderFloat64;
  e2.features.depthClamp = f2.features.depthClamp;
  depthClampSupported = f2.features.depthClamp == VK_TRUE;

  std::vector<const char*> devExt = {VK_KHR_PUSH_DESCRIPTOR_EXTENSION_NAME};
  if (options.needSwapchain) devExt.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  float priority = 1.0f;
  VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qci.queueFamilyIndex = queueFamily;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &e2};
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  dci.enabledExtensionCount = uint32_t(devExt.size());
  dci.ppEnabledExtensionNames = devExt.data();
  VK_CHECK(vkCreateDevice(physicalDevice, &dci, nullptr, &device));
  vkGetDeviceQueue(device, queueFamily, 0, &queue);
  cmdPushDescriptorSet = (PFN_vkCmdPushDescriptorSetKHR)vkGetDeviceProcAddr(device, "vkCmdPushDescriptorSetKHR");
  NEBEL_CHECK(cmdPushDescriptorSet != nullptr);

  VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = queueFamily;
  VK_CHECK(vkCreateCommandPool(device, &pci, nullptr, &commandPool));
}

Context::~Context() { destroy(); }

void Context::destroy() noexcept {
  if (device) {
    vkDeviceWaitIdle(device);
    pipelines_.reset();
    if (commandPool) vkDestroyCommandPool(device, commandPool, nullptr);
    vkDestroyDevice(device, nullptr);
  }
  if (messenger_) {
    auto destroyMessenger =
        (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT");
    destroyMessenger(instance, messenger_, nullptr);
  }
  if (instance) {
    vkDestroyInstance(instance, nullptr);
    g_liveInstances--;
  }
  commandPool = VK_NULL_HANDLE;
  device = VK_NULL_HANDLE;
  messenger_ = VK_NULL_HANDLE;
  instance = VK_NULL_HANDLE;
}

PipelineCache& Context::pipelines() {
  std::lock_guard<std::mutex> lock(pipelinesMutex_);
  if (!pipelines_) pipelines_ = std::make_unique<PipelineCache>(*this);
  return *pipelines_;
}

void Context::submitOnce(const std::function<void(VkCommandBuffer)>& record) {
  Submitter submitter(*this);
  submitter.submit(record);
  submitter.wait();
}

VkResult Context::waitForFence(VkFence fence) {
  // Test hook: NEBEL_INJECT_DEVICE_LOST=k reports the k-th wait of the process (counted from 1) as a
  // lost device, after the work really completed (so the objects can still be destroyed cleanly).
  static const long lostAt = [] {
    const char* env = std::getenv("NEBEL_INJECT_DEVICE_LOST");
    return env ? std::strtol(env, nullptr, 10) : 0L;
  }();
  static std::atomic<long> waits{0};
  VkResult r = vkWaitForFences(device, 1, &fence, VK_TRUE, UINT64_MAX);
  if (r == VK_SUCCESS && lostAt > 0 && waits.fetch_add(1) + 1 == lostAt) r = VK_ERROR_DEVICE_LOST;
  return r;
}

uint32_t Context::findMemoryType(uint32_t typeBits, VkMemoryPropertyFlags required, VkMemoryPropertyFlags preferred) const {
  for (int pass = 0; pass < 2; ++pass) {
    VkMemoryPropertyFlags want = pass == 0 ? required | preferred : required;
    for (uint32_t i = 0; i < memoryProperties.memoryTypeCount; ++i)
      if ((typeBits & (1u << i)) && (memoryProperties.memoryTypes[i].propertyFlags & want) == want) return i;
  }
  throw VulkanError(fmt::format("no Vulkan memory type with flags {:#x}", required), VK_ERROR_OUT_OF_DEVICE_MEMORY);
}

void Context::trackAllocation(VkDeviceMemory memory, const char* name, VkDeviceSize bytes) {
  std::lock_guard lock(allocationsMutex_);
  allocations_[memory] = {name && *name ? name : "unnamed", bytes};
}

void Context::untrackAllocation(VkDeviceMemory memory) {
  std::lock_guard lock(allocationsMutex_);
  allocations_.erase(memory);
}

VkDeviceSize Context::liveDeviceBytes() const {
  std::lock_guard lock(allocationsMutex_);
  VkDeviceSize total = 0;
  for (const auto& [memory, allocation] : allocations_) total += allocation.second;
  return total;
}

std::map<std::string, VkDeviceSize> Context::liveDeviceBytesByName() const {
  std::lock_guard lock(allocationsMutex_);
  std::map<std::string, VkDeviceSize> byName;
  for (const auto& [memory, allocation] : allocations_) byName[allocation.first] += allocation.second;
  return byName;
}

}  // namespace nebel::vk
