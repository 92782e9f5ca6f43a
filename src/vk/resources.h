// Move-only owners of buffers and images (each allocation is its own VkDeviceMemory: nebel makes a
// handful per scene, not thousands; each is checked against the device's limits first), sync2 barrier helpers, and per-pass timestamp queries.
#pragma once

#include "vk/context.h"

#include <cstring>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace nebel::vk {

class Buffer {
 public:
  Buffer() = default;
  // hostVisible: mapped, coherent (uploads, readbacks, small per-frame data); else device-local.
  Buffer(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, bool hostVisible, const char* name = "");
  ~Buffer() { reset(); }
  Buffer(Buffer&& o) noexcept { *this = std::move(o); }
  Buffer& operator=(Buffer&& o) noexcept;
  void reset();

  VkBuffer handle() const { return buffer_; }
  VkDeviceSize size() const { return size_; }
  void* mapped() const { return mapped_; }
  template <typename T>
  void write(const T* data, size_t count, size_t offsetBytes = 0) { std::memcpy(static_cast<char*>(mapped_) + offsetBytes, data, count * sizeof(T)); }

 private:
  Context* ctx_ = nullptr;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkDeviceSize size_ = 0;
  void* mapped_ = nullptr;
};

class Image {
 public:
  Image() = default;
  Image(Context& ctx, VkImageType type, VkFormat format, VkExtent3D extent, VkImageUsageFlags usage,
        VkImageAspectFlags aspect, const char* name = "");
  ~Image() { reset(); }
  Image(Image&& o) noexcept { *this = std::move(o); }
  Image& operator=(Image&& o) noexcept;
  void reset();

  VkImage handle() const { return image_; }
  VkImageView view() const { return view_; }
  VkFormat format() const { return format_; }
  VkExtent3D extent() const { return extent_; }
  VkImageAspectFlags aspect() const { return aspect_; }

 private:
  Context* ctx_ = nullptr;
  VkImage image_ = VK_NULL_HANDLE;
  VkImageView view_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkExtent3D extent_{};
  VkImageAspectFlags aspect_ = 0;
};

// Buffer and Image check every allocation against the device before allocating (maxMemoryAllocationSize,
// the heap, maxStorageBufferRange for storage buffers, maxImageDimension1D/2D/3D) and throw a UserError
// naming the allocation. checkImageFits is the same check for an image not yet made, for callers that
// know the user's key (`--width/--height`, `quality.preint_table`): `what` starts the message.
void checkImageFits(Context& ctx, VkImageType type, VkFormat format, VkExtent3D extent, VkImageUsageFlags usage,
                    const std::string& what);

// Uploads `bytes` into a new device-local buffer through a staging buffer (one-shot submit).
Buffer uploadBuffer(Context& ctx, const void* data, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name = "");

// Copies the first `bytes` of a buffer (TRANSFER_SRC) into `dst` through a staging buffer, waiting for it.
void readBuffer(Context& ctx, VkBuffer buffer, VkDeviceSize bytes, void* dst, const char* name = "readback");

// A sampled 2D image from tightly packed texels (one-shot upload), left in SHADER_READ_ONLY_OPTIMAL.
Image uploadImage2D(Context& ctx, VkFormat format, uint32_t width, uint32_t height, const void* texels,
                    VkDeviceSize bytes, const char* name = "");
// The same for a 3D image (sampled by compute and fragment shaders).
Image uploadImage3D(Context& ctx, VkFormat format, VkExtent3D extent, const void* texels, VkDeviceSize bytes,
                    const char* name = "");

class Sampler {
 public:
  Sampler() = default;
  Sampler(Context& ctx, VkFilter filter, VkSamplerAddressMode address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE);
  ~Sampler();
  Sampler(Sampler&& o) noexcept { *this = std::move(o); }
  Sampler& operator=(Sampler&& o) noexcept;
  VkSampler handle() const { return sampler_; }

 private:
  Context* ctx_ = nullptr;
  VkSampler sampler_ = VK_NULL_HANDLE;
};

// Begins dynamic rendering into `color` (cleared to `clear` if given, else loaded) and `depth` (cleared
// to the far plane 0 when its layout is DEPTH_ATTACHMENT_OPTIMAL and clearDepth, read-only when its layout
// is DEPTH_READ_ONLY_OPTIMAL), and sets the viewport and scissor to the whole target.
void beginRendering(VkCommandBuffer cmd, const Image& color, const VkClearColorValue* clear, const Image& depth,
                    VkImageLayout depthLayout, bool clearDepth);
// The same into several colour targets of one size at once (attachments 0, 1, ... in their order).
void beginRendering(VkCommandBuffer cmd, std::span<const Image* const> colors, const VkClearColorValue* clear,
                    const Image& depth, VkImageLayout depthLayout, bool clearDepth);

void imageBarrier(VkCommandBuffer cmd, const Image& image, VkImageLayout from, VkImageLayout to,
                  VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                  VkAccessFlags2 dstAccess);
// The same for an image nebel does not own (a swapchain's), one mip level and layer of `aspect`.
void imageBarrier(VkCommandBuffer cmd, VkImage image, VkImageAspectFlags aspect, VkImageLayout from, VkImageLayout to,
                  VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess, VkPipelineStageFlags2 dstStage,
                  VkAccessFlags2 dstAccess);
void memoryBarrier(VkCommandBuffer cmd, VkPipelineStageFlags2 srcStage, VkAccessFlags2 srcAccess,
                   VkPipelineStageFlags2 dstStage, VkAccessFlags2 dstAccess);
// Colour attachment writes before later blending that reads them (passes composited one over another).
inline void colorFeedbackBarrier(VkCommandBuffer cmd) {
  memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
}

// Timestamps around named passes; results in milliseconds after the submission completed. Any number
// of passes a frame: query pools of `passesPerPool` passes are added as a frame needs them. begin() and
// reset() record outside a render pass instance (a new pool is reset where it is first used).
class PassTimer {
 public:
  PassTimer() = default;
  PassTimer(Context& ctx, uint32_t passesPerPool);
  ~PassTimer();
  PassTimer(const PassTimer&) = delete;
  PassTimer& operator=(const PassTimer&) = delete;
  void reset(VkCommandBuffer cmd);
  void begin(VkCommandBuffer cmd, const std::string& name);
  void end(VkCommandBuffer cmd);
  // (name, ms) per pass recorded since reset.
  std::vector<std::pair<std::string, double>> read();

 private:
  Context* ctx_ = nullptr;
  uint32_t poolQueries_ = 0;
  std::vector<VkQueryPool> pools_;
  std::vector<std::string> names_;
};

}  // namespace nebel::vk
