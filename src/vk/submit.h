// One command buffer and its fence, recorded, submitted and waited for the same way everywhere: one-shot
// set-up work and readbacks (Context::submitOnce), the Renderer's frames and the viewer's present pass.
#pragma once

#include "vk/vk.h"

#include <functional>

namespace nebel::vk {

class Context;

// Binary semaphores a submission waits for and signals (the viewer: the swapchain's acquire and present).
struct SubmitSemaphores {
  VkSemaphore wait = VK_NULL_HANDLE;
  VkPipelineStageFlags2 waitStage = 0;
  VkSemaphore signal = VK_NULL_HANDLE;
  VkPipelineStageFlags2 signalStage = 0;
};

class Submitter {
 public:
  // ownPool: allocate from a command pool of its own instead of the context's. The viewer's present
  // pass needs one: a Vulkan command pool must not be used by two threads at once, and the loader's
  // worker records into the context's while it builds a Renderer.
  explicit Submitter(Context& ctx, bool ownPool = false);
  ~Submitter();  // waits for a submission not yet waited for
  Submitter(const Submitter&) = delete;
  Submitter& operator=(const Submitter&) = delete;

  // Resets the command buffer, records it with `record` (one-time submit) and submits it to the
  // context's queue, signalling the fence; does not wait. One submission at a time: wait() first.
  void submit(const std::function<void(VkCommandBuffer)>& record, const SubmitSemaphores& semaphores = {});
  // Waits for the last submission through Context::waitForFence; a lost device is a VulkanError.
  void wait();

 private:
  void release();

  Context& ctx_;
  VkCommandPool ownPool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  bool pending_ = false;  // submitted, not yet waited for
};

}  // namespace nebel::vk
