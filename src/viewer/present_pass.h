// The present pass: the Renderer's RGBA32F target mapped into a swapchain image with PNG output's display
// mapping (glsl/present.frag: tonemap.cpp line by line), or the loading screen; and the capture of the
// presented pixels before the panel (--present-out).
#pragma once

#include "core/scene.h"
#include "vk/pipeline.h"
#include "vk/resources.h"
#include "vk/swapchain.h"

#include <cstdint>
#include <vector>

namespace nebel {

// What the present pass shows: a rendered frame and the display settings of its scene.
struct PresentSource {
  const vk::Image& target;  // COLOR_ATTACHMENT_OPTIMAL, written by the last renderFrame
  int width, height;        // the target's size (differs from the swapchain's while a resize settles)
  float exposureEv;
  Tonemap tonemap;
};

class PresentPass {
 public:
  PresentPass(vk::Context& ctx, const vk::Swapchain& swapchain);

  // Records into `cmd`: swapchain image `index` as a colour attachment, then `source` mapped into it
  // (texelFetch where the sizes match, bilinear otherwise) and the target back to a colour attachment,
  // or, without a source, the loading screen's pulse at `seconds`. Leaves the image
  // COLOR_ATTACHMENT_OPTIMAL; the submission must wait for the acquire at COLOR_ATTACHMENT_OUTPUT.
  void record(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index, const PresentSource* source,
              double seconds);

 private:
  vk::Context& ctx_;
  vk::Pipeline pipeline_;
  vk::Sampler sampler_;
};

// Records a copy of swapchain image `index` (COLOR_ATTACHMENT_OPTIMAL, and left so) into `staging`
// (host-visible, 4 bytes a pixel). The swapchain must have TRANSFER_SRC usage.
void recordCapture(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index, const vk::Buffer& staging);
// The captured pixels as 8-bit RGB rows (B8G8R8A8 formats swizzled), once the copy has completed.
std::vector<uint8_t> capturedRgb(const vk::Swapchain& swapchain, const vk::Buffer& staging);

}  // namespace nebel
