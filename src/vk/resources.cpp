// Buffers, images, barriers and timestamp queries.
#include "vk/resources.h"

#include "core/error.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>

namespace nebel::vk {

namespace {

// Test hook: NEBEL_FAIL_ALLOCATION_AT=k makes the k-th device memory allocation of the process (Buffer
// and Image, counted from 1) fail with VK_ERROR_OUT_OF_DEVICE_MEMORY without calling the driver, so
// tests can check that every allocation failure ends cleanly (tests/cli: Cli.AllocationFailure...).
VkResult allocateMemory(Context& ctx, const VkMemoryAllocateInfo& info, VkDeviceMemory* memory) {
  static const long failAt = [] {
    const char* env = std::getenv("NEBEL_FAIL_ALLOCATION_AT");
    return env ? std::strtol(env, nullptr, 10) : 0L;
  }();
  static std::atomic<long> count{0};
  if (failAt > 0 && count.fetch_add(1) + 1 == failAt) return VK_ERROR_OUT_OF_DEVICE_MEMORY;
  return vkAllocateMemory(ctx.device, &info, nullptr, memory);
}

[[noreturn]] void allocationFailed(VkResult r, const char* what, const char* name, VkDeviceSize bytes) {
  const std::string label = name && *name ? fmt::format("{} '{}'", what, name) : std::string(what);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
    throw VulkanError(fmt::format("out of {} memory allocating {} ({} bytes)",
                                  r == VK_ERROR_OUT_OF_DEVICE_MEMORY ? "device" : "host", label, bytes),
                      r);
  throw VulkanError(fmt::format("allocating {} ({} bytes) failed: {}", label, bytes, resultName(r)), r);
}

// The device's limits on one allocation, as the driver states them (not the lowered test copies in
// Context::properties, which steer slabs and clamps: a buffer within the real limit is valid).
// Test hook: NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE=bytes lowers maxMemoryAllocationSize, so tests on
// lavapipe reach the check with small scenes (tests/cli/test_limits.cpp).
struct AllocationLimits {
  VkDeviceSize maxAllocation = 0;
  VkDeviceSize maxStorageRange = 0;
};

AllocationLimits allocationLimits(const Context& ctx) {
  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &m3};
  vkGetPhysicalDeviceProperties2(ctx.physicalDevice, &p2);
  AllocationLimits l{m3.maxMemoryAllocationSize, p2.properties.limits.maxStorageBufferRange};
  if (const char* env = std::getenv("NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE"); env && *env) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(env, &end, 10);
    if (*end != '\0' || v == 0) fail("NEBEL_LIMIT_MEMORY_ALLOCATION_SIZE={}: expected a positive integer", env);
    l.maxAllocation = std::min<VkDeviceSize>(l.maxAllocation, v);
  }
  return l;
}

std::string allocationLabel(const char* what, const char* name) {
  return name && *name ? fmt::format("{} '{}'", what, name) : std::string(what);
}

// Memory sizes for people: "4.00 GiB (4294967296 bytes)".
std::string bytesText(VkDeviceSize b) {
  if (b >= (VkDeviceSize(1) << 30)) return fmt::format("{:.2f} GiB ({} bytes)", double(b) / double(1 << 30), b);
  if (b >= (VkDeviceSize(1) << 20)) return fmt::format("{:.1f} MiB ({} bytes)", double(b) / double(1 << 20), b);
  return fmt::format("{} bytes", b);
}

// Every allocation is checked here before the driver sees it: beyond maxMemoryAllocationSize or its
// heap, drivers fail (or, lavapipe, crash later in shader code), and the validation layer reports
// VUID-vkAllocateMemory-pAllocateInfo-01713. `what` names the allocation (or the user's key).
void checkAllocation(const Context& ctx, VkDeviceSize bytes, uint32_t memoryType, const std::string& what) {
  const AllocationLimits l = allocationLimits(ctx);
  const std::string device = ctx.properties.deviceName;
  if (bytes > l.maxAllocation)
    fail("{}: needs {} in one allocation; the device '{}' allows at most {} (maxMemoryAllocationSize)", what,
         bytesText(bytes), device, bytesText(l.maxAllocation));
  const VkDeviceSize heap = ctx.memoryProperties.memoryHeaps[ctx.memoryProperties.memoryTypes[memoryType].heapIndex].size;
  if (bytes > heap)
    fail("{}: needs {}; the device '{}' has a memory heap of {}", what, bytesText(bytes), device, bytesText(heap));
  // All allocations together (every heap's, so conservative where there are several): beyond the heap
  // a driver fails or, like lavapipe, takes it from the host until the machine runs out (200 volumes).
  const VkDeviceSize held = ctx.liveDeviceBytes();
  if (held + bytes > heap)
    fail("{}: needs {} with {} of device memory already held; the device '{}' has a memory heap of {}", what,
         bytesText(bytes), bytesText(held), device, bytesText(heap));
}

// Bytes a texel of the formats nebel makes images of (0: another format, judged after creation only).
VkDeviceSize texelBytes(VkFormat f) {
  switch (f) {
    case VK_FORMAT_R8G8B8A8_UNORM: case VK_FORMAT_R8G8B8A8_SRGB: case VK_FORMAT_B8G8R8A8_UNORM:
    case VK_FORMAT_B8G8R8A8_SRGB: case VK_FORMAT_R32_SFLOAT: case VK_FORMAT_R32_UINT: case VK_FORMAT_D32_SFLOAT:
      return 4;
    case VK_FORMAT_R16G16B16A16_SFLOAT: case VK_FORMAT_R32G32_SFLOAT: return 8;
    case VK_FORMAT_R32G32B32A32_SFLOAT: return 16;
    default: return 0;
  }
}

// An image against the device before vkCreateImage: its dimension limits, and its size (texels x
// texel bytes, a lower bound of what the driver asks) against maxMemoryAllocationSize and the
// format's maxResourceSize (beyond it vkCreateImage draws a validation message).
void checkImageExtent(const Context& ctx, VkImageType type, VkFormat format, VkExtent3D e, VkImageUsageFlags usage,
                      const std::string& what) {
  const VkPhysicalDeviceLimits& lim = ctx.properties.limits;
  const uint32_t maxSide = type == VK_IMAGE_TYPE_3D ? lim.maxImageDimension3D
                           : type == VK_IMAGE_TYPE_2D ? lim.maxImageDimension2D
                                                      : lim.maxImageDimension1D;
  const char* limitName = type == VK_IMAGE_TYPE_3D ? "maxImageDimension3D"
                          : type == VK_IMAGE_TYPE_2D ? "maxImageDimension2D"
                                                     : "maxImageDimension1D";
  if (e.width == 0 || e.height == 0 || e.depth == 0)
    fail("{}: an image of {}x{}x{} texels is empty", what, e.width, e.height, e.depth);
  if (std::max({e.width, e.height, e.depth}) > maxSide)
    fail("{}: an image of {}x{}{} texels; the device '{}' allows at most {} a side ({})", what, e.width, e.height,
         type == VK_IMAGE_TYPE_3D ? fmt::format("x{}", e.depth) : std::string(), ctx.properties.deviceName, maxSide,
         limitName);
  const VkDeviceSize bytes = VkDeviceSize(e.width) * e.height * e.depth * texelBytes(format);
  const VkDeviceSize maxAllocation = allocationLimits(ctx).maxAllocation;
  if (bytes > maxAllocation)
    fail("{}: needs {} in one allocation; the device '{}' allows at most {} (maxMemoryAllocationSize)", what,
         bytesText(bytes), ctx.properties.deviceName, bytesText(maxAllocation));
  VkImageFormatProperties fp{};
  if (vkGetPhysicalDeviceImageFormatProperties(ctx.physicalDevice, format, type, VK_IMAGE_TILING_OPTIMAL, usage, 0, &fp) ==
          VK_SUCCESS &&
      bytes > fp.maxResourceSize)
    fail("{}: needs {}; the device '{}' allows at most {} for an image of this format (maxResourceSize)", what,
         bytesText(bytes), ctx.properties.deviceName, bytesText(fp.maxResourceSize));
}

VkImageCreateInfo imageInfo(VkImageType type, VkFormat format, VkExtent3D extent, VkImageUsageFlags usage) {
  VkImageCreateInfo ci{VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO};
  ci.imageType = type;
  ci.format = format;
  ci.extent = extent;
  ci.mipLevels = 1;
  ci.arrayLayers = 1;
  ci.samples = VK_SAMPLE_COUNT_1_BIT;
  ci.tiling = VK_IMAGE_TILING_OPTIMAL;
  ci.usage = usage;
  ci.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
  return ci;
}

// One allocation for `req` from memory type `type`, counted in the context's device-memory tally; a
// failure throws naming what it was for (a "buffer" or an "image") and its size.
VkDeviceMemory allocateTracked(Context& ctx, const VkMemoryRequirements& req, uint32_t type, const char* what,
                               const char* name) {
  VkMemoryAllocateInfo ai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkResult r = allocateMemory(ctx, ai, &memory);
  if (r != VK_SUCCESS) allocationFailed(r, what, name, req.size);
  ctx.trackAllocation(memory, name, req.size);
  return memory;
}

}  // namespace

Buffer::Buffer(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, bool hostVisible, const char* name)
    : ctx_(&ctx), size_(size) {
  try {  // on any failure, release what was created (the destructor does not run for a throwing constructor)
    const std::string what = allocationLabel("buffer", name);
    const AllocationLimits limits = allocationLimits(ctx);
    if (size > limits.maxAllocation)  // before vkCreateBuffer: a driver may refuse or misreport a huge size
      fail("{}: needs {} in one allocation; the device '{}' allows at most {} (maxMemoryAllocationSize)", what,
           bytesText(size), ctx.properties.deviceName, bytesText(limits.maxAllocation));
    // Storage buffers are bound whole: a descriptor's range must be within maxStorageBufferRange.
    if ((usage & VK_BUFFER_USAGE_STORAGE_BUFFER_BIT) && size > limits.maxStorageRange)
      fail("{}: a storage buffer of {}; the device '{}' allows at most {} (maxStorageBufferRange)", what, bytesText(size),
           ctx.properties.deviceName, bytesText(limits.maxStorageRange));
    VkBufferCreateInfo bi{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bi.size = std::max<VkDeviceSize>(size, 16);
    bi.usage = usage;
    VK_CHECK(vkCreateBuffer(ctx.device, &bi, nullptr, &buffer_));
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx.device, buffer_, &req);
    uint32_t type = hostVisible
        ? ctx.findMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                             VK_MEMORY_PROPERTY_HOST_CACHED_BIT)
        : ctx.findMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    checkAllocation(ctx, req.size, type, what);
    memory_ = allocateTracked(ctx, req, type, "buffer", name);
    VK_CHECK(vkBindBufferMemory(ctx.device, buffer_, memory_, 0));
    if (hostVisible) VK_CHECK(vkMapMemory(ctx.device, memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
  } catch (...) {
    reset();
    throw;
  }
}

Buffer& Buffer::operator=(Buffer&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(ctx_, o.ctx_);
    std::swap(buffer_, o.buffer_);
    std::swap(memory_, o.memory_);
    std::swap(size_, o.size_);
    std::swap(mapped_, o.mapped_);
  }
  return *this;
}

void Buffer::reset() {
  if (!ctx_) return;
  if (buffer_) vkDestroyBuffer(ctx_->device, buffer_, nullptr);
  if (memory_) {
    ctx_->untrackAllocation(memory_);
    vkFreeMemory(ctx_->device, memory_, nullptr);
  }
  buffer_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  mapped_ = nullptr;
  size_ = 0;
  ctx_ = nullptr;
}

Image::Image(Context& ctx, VkImageType type, VkFormat format, VkExtent3D extent, VkImageUsageFlags usage,
             VkImageAspectFlags aspect, const char* name)
    : ctx_(&ctx), format_(format), extent_(extent), aspect_(aspect) {
  try {  // on any failure, release what was created (the destructor does not run for a throwing constructor)
    const std::string what = allocationLabel("image", name);
    checkImageExtent(ctx, type, format, extent, usage, what);
    const VkImageCreateInfo ci = imageInfo(type, format, extent, usage);
    VK_CHECK(vkCreateImage(ctx.device, &ci, nullptr, &image_));
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(ctx.device, image_, &req);
    const uint32_t memoryType = ctx.findMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    checkAllocation(ctx, req.size, memoryType, what);
    memory_ = allocateTracked(ctx, req, memoryType, "image", name);
    VK_CHECK(vkBindImageMemory(ctx.device, image_, memory_, 0));
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = image_;
    vi.viewType = type == VK_IMAGE_TYPE_3D ? VK_IMAGE_VIEW_TYPE_3D : VK_IMAGE_VIEW_TYPE_2D;
    vi.format = format;
    vi.subresourceRange = {aspect, 0, 1, 0, 1};
    VK_CHECK(vkCreateImageView(ctx.device, &vi, nullptr, &view_));
  } catch (...) {
    reset();
    throw;
  }
}

Image& Image::operator=(Image&& o) noexcept {
  if (this != &o) {
    reset();
    std::swap(ctx_, o.ctx_);
    std::swap(image_, o.image_);
    std::swap(view_, o.view_);
    std::swap(memory_, o.memory_);
    std::swap(format_, o.format_);
    std::swap(extent_, o.extent_);
    std::swap(aspect_, o.aspect_);
  }
  return *this;
}

void Image::reset() {
  if (!ctx_) return;
  if (view_) vkDestroyImageView(ctx_->device, view_, nullptr);
  if (image_) vkDestroyImage(ctx_->device, image_, nullptr);
  if (memory_) {
    ctx_->untrackAllocation(memory_);
    vkFreeMemory(ctx_->device, memory_, nullptr);
  }
  view_ = VK_NULL_HANDLE;
  image_ = VK_NULL_HANDLE;
  memory_ = VK_NULL_HANDLE;
  ctx_ = nullptr;
}

void checkImageFits(Context& ctx, VkImageType type, VkFormat format, VkExtent3D extent, VkImageUsageFlags usage,
                    const std::string& what) {
  checkImageExtent(ctx, type, format, extent, usage, what);
  // The driver's own size (alignment, tiling) without allocating: create the image, ask, destroy it.
  const VkImageCreateInfo ci = imageInfo(type, format, extent, usage);
  VkImage image = VK_NULL_HANDLE;
  VK_CHECK(vkCreateImage(ctx.device, &ci, nullptr, &image));
  VkMemoryRequirements req;
  vkGetImageMemoryRequirements(ctx.device, image, &req);
  vkDestroyImage(ctx.device, image, nullptr);
  checkAllocation(ctx, req.size, ctx.findMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT), what);
}

Buffer uploadBuffer(Context& ctx, const void* data, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name) {
  Buffer dst(ctx, bytes, usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, name);
  if (bytes == 0) return dst;
  Buffer staging(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, "staging");
  std::memcpy(staging.mapped(), data, size_t(bytes));
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    VkBufferCopy copy{0, 0, bytes};
    vkCmdCopyBuffer(cmd, staging.handle(), dst.handle(), 1, &copy);
  });
  return dst;
}

void readBuffer(Context& ctx, VkBuffer buffer, VkDeviceSize bytes, void* dst, const char* name) {
  if (bytes == 0) return;
  Buffer staging(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, name);
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    VkBufferCopy copy{0, 0, bytes};
    vkCmdCopyBuffer(cmd, buffer, staging.handle(), 1, &copy);
  });
  std::memcpy(dst, staging.mapped(), size_t(bytes));
}

namespace {
Image uploadImage(Context& ctx, VkImageType type, VkFormat format, VkExtent3D extent, const void* texels,
                  VkDeviceSize bytes, const char* name) {
  Image img(ctx, type, format, extent, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
            VK_IMAGE_ASPECT_COLOR_BIT, name);
  Buffer staging(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, "staging");
  std::memcpy(staging.mapped(), texels, size_t(bytes));
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    imageBarrier(cmd, img, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE, 0,
                 VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = extent;
    vkCmdCopyBufferToImage(cmd, staging.handle(), img.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    // Sampled by shaders from now on.
    imageBarrier(cmd, img, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                 VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                 VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });
  return img;
}
}  // namespace

Image uploadImage2D(Context& ctx, VkFormat format, uint32_t width, uint32_t height, const void* texels,
                    VkDeviceSize bytes, const char* name) {
  return uploadImage(ctx, VK_IMAGE_TYPE_2D, format, {width, height, 1}, texels, bytes, name);
}

Image uploadImage3D(Context& ctx, VkFormat format, VkExtent3D extent, const void* texels, VkDeviceSize bytes,
                    const char* name) {
  return uploadImage(ctx, VK_IMAGE_TYPE_3D, format, extent, texels, bytes, name);
}

void beginRendering(VkCommandBuffer cmd, const Image& color, const VkClearColorValue* clear, const Image& depth,
                    VkImageLayout depthLayout, bool clearDepth) {
  const Image* colors[] = {&color};
  beginRendering(cmd, colors, clear, depth, depthLayout, clearDepth);
}

void beginRendering(VkCommandBuffer cmd, std::span<const Image* const> colors, const VkClearColorValue* clear,
                    const Image& depth, VkImageLayout depthLayout, bool clearDepth) {
  std::vector<VkRenderingAttachmentInfo> colorAtts(colors.size(), {VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO});
  for (size_t k = 0; k < colors.size(); ++k) {
    VkRenderingAttachmentInfo& colorAtt = colorAtts[k];
    colorAtt.imageView = colors[k]->view();
    colorAtt.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    colorAtt.loadOp = clear ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD;
    colorAtt.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    if (clear) colorAtt.clearValue.color = *clear;
  }
  bool readOnly = depthLayout == VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL;
  VkRenderingAttachmentInfo depthAtt{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  depthAtt.imageView = depth.view();
  depthAtt.imageLayout = depthLayout;
  depthAtt.loadOp = clearDepth && !readOnly ? VK_ATTACHMENT_LOAD_OP_CLEAR : VK_ATTACHMENT_LOAD_OP_LOAD;
  depthAtt.storeOp = readOnly ? VK_ATTACHMENT_STORE_OP_NONE : VK_ATTACHMENT_STORE_OP_STORE;
  depthAtt.clearValue.depthStencil = {0.0f, 0};  // reversed Z: 0 is the far plane
  VkExtent3D ext = colors.front()->extent();
  VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
  ri.renderArea = {{0, 0}, {ext.width, ext.height}};
  ri.layerCount = 1;
  ri.colorAttachmentCount = uint32_t(colorAtts.size());
  ri.pColorAttachments = colorAtts.data();
  ri.pDepthAttachment = &depthAtt;
  vkCmdBeginRendering(cmd, &ri);
  VkViewport vp{0.0f, 0.0f, float(ext.width), float(ext.height), 0.0f, 1.0f};
  VkRect2D scissor{{0, 0}, {ext.width, ext.height}};
  vkCmdSetViewport(cmd, 0, 1, &vp);
  vkCmdSetScissor(cmd, 0, 1, &scissor);
}

Sampler::Sampler(Context& ctx, VkFilter filter, VkSamplerAddressMode address) : ctx_(&ctx) {
  VkSamplerCreateInfo si{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  si.magFilter = filter;
  si.minFilter = filter;
  si.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
  si.addressModeU = si.addressModeV = si.addressModeW = address;
  si.maxLod = 0.0f;
  VK_CHECK(vkCreateSampler(ctx.device, &si, nullptr, &sampler_));
}

Sampler::~Sampler() {
  if (sampler_) vkDestroySampler(ctx_->device, sampler_, nullptr);
}

Sampler& Sampler::operator=(Sampler&& o) noexcept {
  if (this != &o) {
    if (sampler_) vkDestroySampler(ctx_->device, sampler_, nullptr);
    ctx_ = o.ctx_;
    sampler_ = o.sampler_;
    o.sampler_ = VK_NULL_HANDLE;
  }
  return *this;
}

void imageBarrier(VkCommandBuffer cmd, const Image& image, VkImageLayout from, VkImageLayout to,
                  VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                  VkAccessFlags2 dstAccess) {
  imageBarrier(cmd, image.handle(), image.aspect(), from, to, srcStage, srcAccess, dstStage, dstAccess);
}

void imageBarrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect, VkImageLayout from, VkImageLayout to,
                  VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                  VkAccessFlags2 dstAccess) {
  VkImageMemoryBarrier2 b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER_2};
  b.srcStageMask = srcStage;
  b.srcAccessMask = srcAccess;
  b.dstStageMask = dstStage;
  b.dstAccessMask = dstAccess;
  b.oldLayout = from;
  b.newLayout = to;
  b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
  b.image = image;
  b.subresourceRange = {aspect, 0, 1, 0, 1};
  VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  di.imageMemoryBarrierCount = 1;
  di.pImageMemoryBarriers = &b;
  vkCmdPipelineBarrier2(cmd, &di);
}

void memoryBarrier(VkCommandBuffer cmd, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
                   VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess) {
  VkMemoryBarrier2 b{VK_STRUCTURE_TYPE_MEMORY_BARRIER_2};
  b.srcStageMask = srcStage;
  b.srcAccessMask = srcAccess;
  b.dstStageMask = dstStage;
  b.dstAccessMask = dstAccess;
  VkDependencyInfo di{VK_STRUCTURE_TYPE_DEPENDENCY_INFO};
  di.memoryBarrierCount = 1;
  di.pMemoryBarriers = &b;
  vkCmdPipelineBarrier2(cmd, &di);
}

PassTimer::PassTimer(Context& ctx, uint32_t passesPerPool) : ctx_(&ctx), poolQueries_(std::max(passesPerPool, 1u) * 2) {}

PassTimer::~PassTimer() {
  for (VkQueryPool pool : pools_) vkDestroyQueryPool(ctx_->device, pool, nullptr);
}

void PassTimer::reset(VkCommandBuffer cmd) {
  names_.clear();
  for (VkQueryPool pool : pools_) vkCmdResetQueryPool(cmd, pool, 0, poolQueries_);
}

// A frame with more passes than the pools hold (hundreds of volumes) gets another pool, reset in this
// command buffer before its first timestamp and kept for later frames, so any number of passes is timed.
void PassTimer::begin(VkCommandBuffer cmd, const std::string& name) {
  names_.push_back(name);
  if (!ctx_ || !ctx_->timestampsSupported) return;
  const size_t query = names_.size() * 2 - 2;
  if (query / poolQueries_ >= pools_.size()) {
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = poolQueries_;
    VkQueryPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateQueryPool(ctx_->device, &qi, nullptr, &pool));
    pools_.push_back(pool);
    vkCmdResetQueryPool(cmd, pool, 0, poolQueries_);
  }
  vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pools_[query / poolQueries_], uint32_t(query % poolQueries_));
}

void PassTimer::end(VkCommandBuffer cmd) {
  if (pools_.empty()) return;
  const size_t query = names_.size() * 2 - 1;
  vkCmdWriteTimestamp2(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, pools_[query / poolQueries_], uint32_t(query % poolQueries_));
}

std::vector<std::pair<std::string, double>> PassTimer::read() {
  std::vector<std::pair<std::string, double>> out;
  if (names_.empty()) return out;
  std::vector<uint64_t> ticks(names_.size() * 2, 0);
  for (size_t first = 0, p = 0; first < ticks.size() && p < pools_.size(); first += poolQueries_, ++p) {
    const size_t n = std::min<size_t>(poolQueries_, ticks.size() - first);
    VK_CHECK(vkGetQueryPoolResults(ctx_->device, pools_[p], 0, uint32_t(n), n * sizeof(uint64_t), ticks.data() + first,
                                   sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  }
  for (size_t i = 0; i < names_.size(); ++i)
    out.emplace_back(names_[i], double(ticks[2 * i + 1] - ticks[2 * i]) * ctx_->timestampPeriodNs * 1e-6);
  return out;
}

}  // namespace nebel::vk
