// Surface formats, present modes, swapchain (re)creation, acquire and present.
#include "vk/swapchain.h"

#include "core/error.h"

#include <algorithm>

namespace nebel::vk {

Swapchain::Swapchain(Context& ctx, VkSurfaceKHR surface) : ctx_(ctx), surface_(surface) {
  VkBool32 supported = VK_FALSE;
  VK_CHECK(vkGetPhysicalDeviceSurfaceSupportKHR(ctx.physicalDevice, ctx.queueFamily, surface_, &supported));
  if (!supported) {
    vkDestroySurfaceKHR(ctx.instance, surface_, nullptr);
    fail("{}: its queue cannot present to this window", ctx.summary.name);
  }

  uint32_t n = 0;
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physicalDevice, surface_, &n, nullptr));
  std::vector<VkSurfaceFormatKHR> formats(n);
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(ctx.physicalDevice, surface_, &n, formats.data()));
  if (formats.empty()) {
    vkDestroySurfaceKHR(ctx.instance, surface_, nullptr);
    fail("{}: the window's surface offers no formats", ctx.summary.name);
  }
  // sRGB formats first (the hardware encodes), then 8-bit UNORM (the present shader encodes).
  const VkFormat preferred[] = {VK_FORMAT_B8G8R8A8_SRGB, VK_FORMAT_R8G8B8A8_SRGB, VK_FORMAT_B8G8R8A8_UNORM,
                                VK_FORMAT_R8G8B8A8_UNORM};
  bool chosen = false;
  for (VkFormat want : preferred) {
    for (const VkSurfaceFormatKHR& f : formats)
      if (f.format == want && f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) {
        format_ = f.format;
        colorSpace_ = f.colorSpace;
        chosen = true;
        break;
      }
    if (chosen) break;
  }
  if (!chosen) {
    vkDestroySurfaceKHR(ctx.instance, surface_, nullptr);
    fail("{}: the window's surface offers no 8-bit RGBA format in the sRGB colour space", ctx.summary.name);
  }
  srgb_ = format_ == VK_FORMAT_B8G8R8A8_SRGB || format_ == VK_FORMAT_R8G8B8A8_SRGB;

  // FIFO (vsync) is always there; MAILBOX keeps latency low where offered.
  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physicalDevice, surface_, &n, nullptr));
  std::vector<VkPresentModeKHR> modes(n);
  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(ctx.physicalDevice, surface_, &n, modes.data()));
  presentMode_ = VK_PRESENT_MODE_FIFO_KHR;
  if (std::find(modes.begin(), modes.end(), VK_PRESENT_MODE_MAILBOX_KHR) != modes.end())
    presentMode_ = VK_PRESENT_MODE_MAILBOX_KHR;

  VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
  VK_CHECK(vkCreateSemaphore(ctx.device, &si, nullptr, &acquired_));
}

Swapchain::~Swapchain() {
  vkDeviceWaitIdle(ctx_.device);
  destroyImages();
  if (swapchain_) vkDestroySwapchainKHR(ctx_.device, swapchain_, nullptr);
  if (acquired_) vkDestroySemaphore(ctx_.device, acquired_, nullptr);
  if (surface_) vkDestroySurfaceKHR(ctx_.instance, surface_, nullptr);
}

void Swapchain::destroyImages() {
  for (VkImageView v : views_) vkDestroyImageView(ctx_.device, v, nullptr);
  for (VkSemaphore s : rendered_) vkDestroySemaphore(ctx_.device, s, nullptr);
  views_.clear();
  rendered_.clear();
  images_.clear();
}

bool Swapchain::recreate(uint32_t width, uint32_t height) {
  VK_CHECK(vkDeviceWaitIdle(ctx_.device));
  VkSurfaceCapabilitiesKHR caps;
  VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(ctx_.physicalDevice, surface_, &caps));
  VkExtent2D extent;
  if (caps.currentExtent.width != UINT32_MAX) {
    extent = caps.currentExtent;
  } else {
    extent.width = std::clamp(width, caps.minImageExtent.width, caps.maxImageExtent.width);
    extent.height = std::clamp(height, caps.minImageExtent.height, caps.maxImageExtent.height);
  }
  if (extent.width == 0 || extent.height == 0 || width == 0 || height == 0) return false;  // minimised: wait

  uint32_t count = caps.minImageCount + 1;
  if (caps.maxImageCount > 0) count = std::min(count, caps.maxImageCount);
  usage_ = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT;
  if (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) usage_ |= VK_IMAGE_USAGE_TRANSFER_SRC_BIT;  // captures
  VkCompositeAlphaFlagBitsKHR alpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
  if (!(caps.supportedCompositeAlpha & alpha)) {
    for (VkCompositeAlphaFlagBitsKHR a : {VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR, VK_COMPOSITE_ALPHA_PRE_MULTIPLIED_BIT_KHR,
                                          VK_COMPOSITE_ALPHA_POST_MULTIPLIED_BIT_KHR})
      if (caps.supportedCompositeAlpha & a) {
        alpha = a;
        break;
      }
  }

  VkSwapchainCreateInfoKHR ci{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
  ci.surface = surface_;
  ci.minImageCount = count;
  ci.imageFormat = format_;
  ci.imageColorSpace = colorSpace_;
  ci.imageExtent = extent;
  ci.imageArrayLayers = 1;
  ci.imageUsage = usage_;
  ci.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  ci.preTransform = (caps.supportedTransforms & VK_SURFACE_TRANSFORM_IDENTITY_BIT_KHR) ? VK_SURFACE_TRANSFORM_IDENTITY_BIT_KHR
                                                                                        : caps.currentTransform;
  ci.compositeAlpha = alpha;
  ci.presentMode = presentMode_;
  ci.clipped = VK_TRUE;
  ci.oldSwapchain = swapchain_;
  VkSwapchainKHR fresh = VK_NULL_HANDLE;
  VK_CHECK(vkCreateSwapchainKHR(ctx_.device, &ci, nullptr, &fresh));
  destroyImages();
  if (swapchain_) vkDestroySwapchainKHR(ctx_.device, swapchain_, nullptr);
  swapchain_ = fresh;
  extent_ = extent;

  uint32_t n = 0;
  VK_CHECK(vkGetSwapchainImagesKHR(ctx_.device, swapchain_, &n, nullptr));
  images_.resize(n);
  VK_CHECK(vkGetSwapchainImagesKHR(ctx_.device, swapchain_, &n, images_.data()));
  for (VkImage image : images_) {
    VkImageViewCreateInfo vi{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
    vi.image = image;
    vi.viewType = VK_IMAGE_VIEW_TYPE_2D;
    vi.format = format_;
    vi.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    VkImageView view;
    VK_CHECK(vkCreateImageView(ctx_.device, &vi, nullptr, &view));
    views_.push_back(view);
    VkSemaphoreCreateInfo si{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    VkSemaphore s;
    VK_CHECK(vkCreateSemaphore(ctx_.device, &si, nullptr, &s));
    rendered_.push_back(s);
  }
  ++generation_;
  return true;
}

Swapchain::Status Swapchain::acquire(uint32_t& index) {
  NEBEL_CHECK(swapchain_ != VK_NULL_HANDLE, "acquire without a swapchain");
  VkResult r = vkAcquireNextImageKHR(ctx_.device, swapchain_, UINT64_MAX, acquired_, VK_NULL_HANDLE, &index);
  if (r == VK_ERROR_OUT_OF_DATE_KHR) return Status::OutOfDate;
  if (r == VK_SUBOPTIMAL_KHR) return Status::Suboptimal;
  VK_CHECK(r);
  return Status::Ok;
}

Swapchain::Status Swapchain::present(uint32_t index) {
  VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
  pi.waitSemaphoreCount = 1;
  pi.pWaitSemaphores = &rendered_[index];
  pi.swapchainCount = 1;
  pi.pSwapchains = &swapchain_;
  pi.pImageIndices = &index;
  VkResult r = vkQueuePresentKHR(ctx_.queue, &pi);
  if (r == VK_ERROR_OUT_OF_DATE_KHR) return Status::OutOfDate;
  if (r == VK_SUBOPTIMAL_KHR) return Status::Suboptimal;
  VK_CHECK(r);
  return Status::Ok;
}

}  // namespace nebel::vk
