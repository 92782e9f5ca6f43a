// The window's side of Vulkan: a surface (owned), its swapchain, image acquisition and presentation,
// and re-creation for a new framebuffer size. Used only by `nebel view`; headless rendering never
// creates one. The swapchain is sRGB (B8G8R8A8_SRGB or R8G8B8A8_SRGB where the surface offers one):
// shaders write display-linear values and the format encodes them.
#pragma once

#include "vk/context.h"

#include <cstdint>
#include <vector>

namespace nebel::vk {

class Swapchain {
 public:
  // Takes ownership of `surface` (destroyed with the swapchain). Checks that ctx's queue can present to it.
  Swapchain(Context& ctx, VkSurfaceKHR surface);
  ~Swapchain();
  Swapchain(const Swapchain&) = delete;
  Swapchain& operator=(const Swapchain&) = delete;

  // (Re)creates the swapchain for a framebuffer of width x height pixels (the surface's current extent
  // wins where it has one). Returns false, creating nothing, while the extent is zero (a minimised
  // window): the caller waits for a non-zero size. Waits for the device to be idle first.
  bool recreate(uint32_t width, uint32_t height);
  bool valid() const { return swapchain_ != VK_NULL_HANDLE; }

  enum class Status { Ok, Suboptimal, OutOfDate };
  // Acquires the next image; on Ok or Suboptimal, `index` is set and acquiredSemaphore() will be signalled.
  // OutOfDate: nothing was acquired; recreate.
  Status acquire(uint32_t& index);
  // Presents image `index` after renderedSemaphore(index) is signalled.
  Status present(uint32_t index);

  VkSemaphore acquiredSemaphore() const { return acquired_; }
  VkSemaphore renderedSemaphore(uint32_t index) const { return rendered_[index]; }
  VkFormat format() const { return format_; }
  bool srgb() const { return srgb_; }  // the format encodes sRGB on write
  VkExtent2D extent() const { return extent_; }
  uint32_t imageCount() const { return uint32_t(images_.size()); }
  VkImage image(uint32_t i) const { return images_[i]; }
  VkImageView view(uint32_t i) const { return views_[i]; }
  VkImageUsageFlags usage() const { return usage_; }
  uint64_t generation() const { return generation_; }  // incremented by every successful recreate

 private:
  void destroyImages();

  Context& ctx_;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkColorSpaceKHR colorSpace_ = VK_COLOR_SPACE_SRGB_NONLINEAR_KHR;
  bool srgb_ = false;
  VkPresentModeKHR presentMode_ = VK_PRESENT_MODE_FIFO_KHR;
  VkImageUsageFlags usage_ = 0;
  VkExtent2D extent_{0, 0};
  std::vector<VkImage> images_;
  std::vector<VkImageView> views_;
  std::vector<VkSemaphore> rendered_;  // one per image: reused only once that image is acquired again
  VkSemaphore acquired_ = VK_NULL_HANDLE;  // one frame in flight: its wait has completed before reuse
  uint64_t generation_ = 0;
};

}  // namespace nebel::vk
