// The present pass and the swapchain capture (see present_pass.h).
#include "viewer/present_pass.h"

#include "render/gpu_types.h"

#include <cmath>

namespace nebel {
namespace {

using PresentPush = gpu::PresentPush;  // glsl/shared.h

}  // namespace

PresentPass::PresentPass(vk::Context& ctx, const vk::Swapchain& swapchain) : ctx_(ctx) {
  vk::GraphicsPipelineDesc d;
  d.vertexShader = "present.vert";
  d.fragmentShader = "present.frag";
  d.bindings = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
  d.pushConstantBytes = sizeof(PresentPush);
  d.colorFormat = swapchain.format();
  pipeline_ = vk::makeGraphicsPipeline(ctx, d);
  sampler_ = vk::Sampler(ctx, VK_FILTER_LINEAR);
}

void PresentPass::record(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index, const PresentSource* source,
                         double seconds) {
  VkImage image = swapchain.image(index);
  VkExtent2D extent = swapchain.extent();
  if (source)  // the renderer left its target a colour attachment (renderFrame waited for it)
    vk::imageBarrier(cmd, source->target, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  // Stage COLOR_ATTACHMENT_OUTPUT: the submission waits for the acquire there, so the transition follows it.
  vk::imageBarrier(cmd, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  VkRenderingAttachmentInfo att{VK_STRUCTURE_TYPE_RENDERING_ATTACHMENT_INFO};
  att.imageView = swapchain.view(index);
  att.imageLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  att.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  if (source) {
    att.loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;  // every pixel is written
  } else {
    // Loading: a slowly pulsing dark blue, so a long load is visibly alive.
    float pulse = 0.5f + 0.5f * float(std::sin(seconds * 3.0));
    att.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    att.clearValue.color = {{0.02f + 0.03f * pulse, 0.03f + 0.04f * pulse, 0.06f + 0.08f * pulse, 1.0f}};
  }
  VkRenderingInfo ri{VK_STRUCTURE_TYPE_RENDERING_INFO};
  ri.renderArea = {{0, 0}, extent};
  ri.layerCount = 1;
  ri.colorAttachmentCount = 1;
  ri.pColorAttachments = &att;
  vkCmdBeginRendering(cmd, &ri);
  if (source) {
    VkViewport vp{0.0f, 0.0f, float(extent.width), float(extent.height), 0.0f, 1.0f};
    VkRect2D sc{{0, 0}, extent};
    vkCmdSetViewport(cmd, 0, 1, &vp);
    vkCmdSetScissor(cmd, 0, 1, &sc);
    PresentPush push{};
    push.targetSize = glm::vec2(float(source->width), float(source->height));
    push.outputSize = glm::vec2(float(extent.width), float(extent.height));
    push.scale = std::exp2(source->exposureEv);  // as tonemap.cpp computes it
    push.tonemap = uint32_t(source->tonemap);
    push.encodeSrgb = swapchain.srgb() ? 0u : 1u;
    vk::bindPipeline(ctx_, cmd, pipeline_, {vk::Descriptor::sampledImage(sampler_.handle(), source->target.view())}, &push,
                     sizeof(push));
    vkCmdDraw(cmd, 3, 1, 0, 0);
  }
  vkCmdEndRendering(cmd);
  if (source)  // back to what renderFrame and readback expect
    vk::imageBarrier(cmd, source->target, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
}

void recordCapture(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index, const vk::Buffer& staging) {
  VkImage image = swapchain.image(index);
  VkExtent2D extent = swapchain.extent();
  vk::imageBarrier(cmd, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                   VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
  VkBufferImageCopy region{};
  region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  region.imageExtent = {extent.width, extent.height, 1};
  vkCmdCopyImageToBuffer(cmd, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, staging.handle(), 1, &region);
  // Back for the panel's render pass (which loads the image) or the transition to PRESENT_SRC.
  vk::imageBarrier(cmd, image, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
}

std::vector<uint8_t> capturedRgb(const vk::Swapchain& swapchain, const vk::Buffer& staging) {
  VkExtent2D extent = swapchain.extent();
  size_t pixels = size_t(extent.width) * extent.height;
  std::vector<uint8_t> rgb(pixels * 3, 0);
  const uint8_t* src = static_cast<const uint8_t*>(staging.mapped());
  bool bgra = swapchain.format() == VK_FORMAT_B8G8R8A8_SRGB || swapchain.format() == VK_FORMAT_B8G8R8A8_UNORM;
  for (size_t i = 0; i < pixels; ++i) {
    rgb[i * 3 + 0] = src[i * 4 + (bgra ? 2 : 0)];
    rgb[i * 3 + 1] = src[i * 4 + 1];
    rgb[i * 3 + 2] = src[i * 4 + (bgra ? 0 : 2)];
  }
  return rgb;
}

}  // namespace nebel
