// The Dear ImGui panel (see overlay.h); without Dear ImGui only available() is ever called.
#include "viewer/overlay.h"

#include "core/error.h"

#ifdef NEBEL_HAVE_IMGUI
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_vulkan.h>
#endif

#include <algorithm>

namespace nebel {

#ifdef NEBEL_HAVE_IMGUI
namespace {

void imguiCheck(VkResult r) {
  if (r < 0) throw vk::VulkanError(fmt::format("Dear ImGui's Vulkan backend: {}", vk::resultName(r)), r);
}

// One subpass that loads the present pass's image and ends in PRESENT_SRC_KHR. The first dependency
// orders it after the present pass's colour writes and the capture's copy, the second makes the
// panel's writes available to the presentation engine.
VkRenderPass makeRenderPass(VkDevice device, VkFormat format) {
  VkAttachmentDescription att{};
  att.format = format;
  att.samples = VK_SAMPLE_COUNT_1_BIT;
  att.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
  att.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
  att.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
  att.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
  att.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
  att.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
  VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
  VkSubpassDescription sub{};
  sub.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  sub.colorAttachmentCount = 1;
  sub.pColorAttachments = &ref;
  VkSubpassDependency deps[2] = {};
  deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
  deps[0].dstSubpass = 0;
  deps[0].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  deps[0].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT;
  deps[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  deps[0].dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  deps[1].srcSubpass = 0;
  deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
  deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  deps[1].dstStageMask = VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT;
  deps[1].dstAccessMask = 0;
  VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
  rp.attachmentCount = 1;
  rp.pAttachments = &att;
  rp.subpassCount = 1;
  rp.pSubpasses = &sub;
  rp.dependencyCount = 2;
  rp.pDependencies = deps;
  VkRenderPass pass = VK_NULL_HANDLE;
  VK_CHECK(vkCreateRenderPass(device, &rp, nullptr, &pass));
  return pass;
}

}  // namespace

bool Overlay::available() { return true; }

Overlay::Overlay(vk::Context& ctx, GLFWwindow* window, const vk::Swapchain& swapchain) : ctx_(ctx) {
  renderPass_ = makeRenderPass(ctx.device, swapchain.format());
  format_ = swapchain.format();

  VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 4};
  VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
  pi.maxSets = 4;
  pi.poolSizeCount = 1;
  pi.pPoolSizes = &size;
  VkResult r = vkCreateDescriptorPool(ctx.device, &pi, nullptr, &pool_);
  if (r != VK_SUCCESS) {
    vkDestroyRenderPass(ctx.device, renderPass_, nullptr);
    VK_CHECK(r);
  }

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  try {
    initBackends(window, swapchain);
  } catch (...) {  // the destructor does not run for a throwing constructor
    release();
    throw;
  }
}

void Overlay::initBackends(GLFWwindow* window, const vk::Swapchain& swapchain) {
  vk::Context& ctx = ctx_;
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForVulkan(window, true);  // chains to the viewer's callbacks, installed before
  glfwReady_ = true;
  ImGui_ImplVulkan_InitInfo info{};
  info.Instance = ctx.instance;
  info.PhysicalDevice = ctx.physicalDevice;
  info.Device = ctx.device;
  info.QueueFamily = ctx.queueFamily;
  info.Queue = ctx.queue;
  info.DescriptorPool = pool_;
  info.MinImageCount = 2;
  info.ImageCount = std::max(2u, swapchain.imageCount());
  info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
  info.CheckVkResultFn = imguiCheck;
  ImGui_ImplVulkan_Init(&info, renderPass_);
  vulkanReady_ = true;
  ctx.submitOnce([](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); });
  ImGui_ImplVulkan_DestroyFontUploadObjects();
}

Overlay::~Overlay() { release(); }

void Overlay::release() {
  vkDeviceWaitIdle(ctx_.device);
  if (vulkanReady_) ImGui_ImplVulkan_Shutdown();
  if (glfwReady_) ImGui_ImplGlfw_Shutdown();
  if (ImGui::GetCurrentContext()) ImGui::DestroyContext();
  vulkanReady_ = glfwReady_ = false;
  destroyFramebuffers();
  if (pool_) vkDestroyDescriptorPool(ctx_.device, pool_, nullptr);
  if (renderPass_) vkDestroyRenderPass(ctx_.device, renderPass_, nullptr);
  pool_ = VK_NULL_HANDLE;
  renderPass_ = VK_NULL_HANDLE;
}

bool Overlay::wantsMouse() const { return ImGui::GetIO().WantCaptureMouse; }
bool Overlay::wantsKeyboard() const { return ImGui::GetIO().WantCaptureKeyboard; }

void Overlay::build(const std::vector<std::string>& lines, const std::vector<std::string>& help) {
  ImGui_ImplVulkan_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  ImGui::SetNextWindowPos(ImVec2(6, 6));
  ImGui::SetNextWindowBgAlpha(0.55f);
  ImGuiWindowFlags flags = ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_AlwaysAutoResize |
                           ImGuiWindowFlags_NoSavedSettings | ImGuiWindowFlags_NoFocusOnAppearing |
                           ImGuiWindowFlags_NoNav | ImGuiWindowFlags_NoInputs;
  if (ImGui::Begin("nebel", nullptr, flags)) {
    for (const std::string& l : lines) ImGui::TextUnformatted(l.c_str());
    if (!help.empty()) {
      ImGui::Separator();
      for (const std::string& l : help) ImGui::TextUnformatted(l.c_str());
    }
  }
  ImGui::End();
  ImGui::Render();
}

void Overlay::record(VkCommandBuffer cmd, const vk::Swapchain& swapchain, uint32_t index) {
  NEBEL_CHECK(swapchain.format() == format_, "the swapchain changed format");
  if (generation_ != swapchain.generation()) {  // a recreated swapchain: new image views
    destroyFramebuffers();
    for (uint32_t i = 0; i < swapchain.imageCount(); ++i) {
      VkImageView view = swapchain.view(i);
      VkFramebufferCreateInfo fi{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
      fi.renderPass = renderPass_;
      fi.attachmentCount = 1;
      fi.pAttachments = &view;
      fi.width = swapchain.extent().width;
      fi.height = swapchain.extent().height;
      fi.layers = 1;
      VkFramebuffer fb;
      VK_CHECK(vkCreateFramebuffer(ctx_.device, &fi, nullptr, &fb));
      framebuffers_.push_back(fb);
    }
    generation_ = swapchain.generation();
  }
  VkRenderPassBeginInfo bi{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
  bi.renderPass = renderPass_;
  bi.framebuffer = framebuffers_[index];
  bi.renderArea = {{0, 0}, swapchain.extent()};
  vkCmdBeginRenderPass(cmd, &bi, VK_SUBPASS_CONTENTS_INLINE);
  ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), cmd);
  vkCmdEndRenderPass(cmd);
}

void Overlay::destroyFramebuffers() {
  for (VkFramebuffer fb : framebuffers_) vkDestroyFramebuffer(ctx_.device, fb, nullptr);
  framebuffers_.clear();
  generation_ = 0;
}

#else  // without Dear ImGui the viewer never makes an Overlay

bool Overlay::available() { return false; }
Overlay::Overlay(vk::Context& ctx, GLFWwindow*, const vk::Swapchain&) : ctx_(ctx) {
  NEBEL_CHECK(false, "built without Dear ImGui");
}
Overlay::~Overlay() = default;
void Overlay::initBackends(GLFWwindow*, const vk::Swapchain&) {}
void Overlay::release() {}
bool Overlay::wantsMouse() const { return false; }
bool Overlay::wantsKeyboard() const { return false; }
void Overlay::build(const std::vector<std::string>&, const std::vector<std::string>&) {}
void Overlay::record(VkCommandBuffer, const vk::Swapchain&, uint32_t) {}
void Overlay::destroyFramebuffers() {}

#endif

}  // namespace nebel
