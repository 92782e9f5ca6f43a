// The one place that begins, ends, submits and waits for command buffers.
#include "vk/submit.h"

#include "core/error.h"
#include "vk/context.h"

namespace nebel::vk {

Submitter::Submitter(Context& ctx, bool ownPool) : ctx_(ctx) {
  VkCommandPool pool = ctx.commandPool;
  if (ownPool) {
    VkCommandPoolCreateInfo pci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;  // submit() resets the buffer each time
    pci.queueFamilyIndex = ctx.queueFamily;
    VK_CHECK(vkCreateCommandPool(ctx.device, &pci, nullptr, &ownPool_));
    pool = ownPool_;
  }
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkResult r = vkAllocateCommandBuffers(ctx.device, &ai, &cmd_);
  if (r == VK_SUCCESS) {
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    r = vkCreateFence(ctx.device, &fci, nullptr, &fence_);
  }
  if (r != VK_SUCCESS) {  // the destructor does not run for a throwing constructor
    release();
    VK_CHECK(r);
  }
}

Submitter::~Submitter() { release(); }

void Submitter::release() {
  if (pending_) vkWaitForFences(ctx_.device, 1, &fence_, VK_TRUE, UINT64_MAX);  // an error left it unwaited
  if (fence_) vkDestroyFence(ctx_.device, fence_, nullptr);
  if (ownPool_) {
    vkDestroyCommandPool(ctx_.device, ownPool_, nullptr);  // frees cmd_
  } else if (cmd_) {
    vkFreeCommandBuffers(ctx_.device, ctx_.commandPool, 1, &cmd_);
  }
  fence_ = VK_NULL_HANDLE;
  ownPool_ = VK_NULL_HANDLE;
  cmd_ = VK_NULL_HANDLE;
}

void Submitter::submit(const std::function<void(VkCommandBuffer)>& record, const SubmitSemaphores& semaphores) {
  NEBEL_CHECK(!pending_, "a submission not waited for");
  VK_CHECK(vkResetCommandBuffer(cmd_, 0));
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(cmd_, &bi));
  record(cmd_);
  VK_CHECK(vkEndCommandBuffer(cmd_));

  VkSemaphoreSubmitInfo wait{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  wait.semaphore = semaphores.wait;
  wait.stageMask = semaphores.waitStage;
  VkSemaphoreSubmitInfo signal{VK_STRUCTURE_TYPE_SEMAPHORE_SUBMIT_INFO};
  signal.semaphore = semaphores.signal;
  signal.stageMask = semaphores.signalStage;
  VkCommandBufferSubmitInfo cbi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_SUBMIT_INFO};
  cbi.commandBuffer = cmd_;
  VkSubmitInfo2 si{VK_STRUCTURE_TYPE_SUBMIT_INFO_2};
  si.waitSemaphoreInfoCount = semaphores.wait ? 1 : 0;
  si.pWaitSemaphoreInfos = &wait;
  si.commandBufferInfoCount = 1;
  si.pCommandBufferInfos = &cbi;
  si.signalSemaphoreInfoCount = semaphores.signal ? 1 : 0;
  si.pSignalSemaphoreInfos = &signal;
  VK_CHECK(vkResetFences(ctx_.device, 1, &fence_));
  VK_CHECK(vkQueueSubmit2(ctx_.queue, 1, &si, fence_));
  pending_ = true;
}

void Submitter::wait() {
  NEBEL_CHECK(pending_, "nothing submitted");
  pending_ = false;  // even a lost device's wait has returned: the work is over or never will be
  VK_CHECK(ctx_.waitForFence(fence_));
}

}  // namespace nebel::vk
