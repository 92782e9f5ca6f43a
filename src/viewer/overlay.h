// The viewer's panel: Dear ImGui (the GLFW and Vulkan backends of Debian's libimgui-dev 1.86, whose
// Vulkan backend needs a render pass: one that loads the presented image and leaves it ready to present).
// Built without Dear ImGui, available() is false and the viewer puts the numbers in the window title.
#pragma once

#include "vk/context.h"
#include "vk/swapchain.h"

#include <cstdint>
#include <string>
#include <vector>

struct GLFWwindow;

namespace nebel {

class Overlay {
 public:
  static bool available();  // this build has Dear ImGui

  // Installs ImGui's GLFW callbacks, which chain to the ones the viewer installed before.
  Overlay(vk::Context& ctx, GLFWwindow* window, const vk::Swapchain& swapchain);
  ~Overlay();  // waits for the device
  Overlay(const Overlay&) = delete;
  Overlay& operator=(const Overlay&) = delete;

  // Whether the panel wants the input (the viewer's handlers then leave it alone).
  bool wantsMouse() const;
  bool wantsKeyboard() const;

  // The panel: `lines` top-left, `help` (if any) below it.
  void build(const std::vector<std::string>& lines, const std::vector<std::string>& help);
  // Draws the panel over image `index` (COLOR_ATTACHMENT_OPTIMAL) and leaves it in PRESENT_SRC_KHR
  // (the render pass's final layout).
  void record(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index);

 private:
  void initBackends(GLFWwindow* window, const vk::Swapchain& swapchain);
  void release();
  void destroyFramebuffers();

  vk::Context& ctx_;
  VkRenderPass renderPass_ = VK_NULL_HANDLE;
  VkDescriptorPool pool_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  std::vector<VkFramebuffer> framebuffers_;
  uint64_t generation_ = 0;  // the swapchain generation framebuffers_ were made for
  bool glfwReady_ = false, vulkanReady_ = false;
};

}  // namespace nebel
