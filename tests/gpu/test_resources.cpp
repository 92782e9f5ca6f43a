// src/vk/resources.h against hostile sizes (step 9, issue 14): the pass timer with more passes than one
// query pool holds, and every buffer and image checked against the device's limits before anything is
// allocated (a UserError naming the allocation; no VkDeviceMemory, no validation message).
#include "gpu_test.h"
#include "tests/common/user_error.h"

#include "core/error.h"
#include "vk/resources.h"

#include <gtest/gtest.h>

#include <string>

namespace nebel::test {
namespace {

// Hundreds of volumes make thousands of passes a frame; the timer took 512 and aborted ("too many
// passes (512)", issue 14 item 2). 2,000 passes around a buffer fill each (disjoint ranges), two frames (the second
// reuses the pools the first added): every pass comes back, in order, with a time >= 0.
class PassTimerTest : public GpuTest {};
TEST_F(PassTimerTest, TimesAnyNumberOfPassesAFrame) {
  vk::PassTimer timer(*ctx, 64);
  // Each pass fills its own 16 bytes: no two fills write the same memory (no hazard for sync validation).
  vk::Buffer buffer(*ctx, 2000 * 16, VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, "fill");
  for (int frame = 0; frame < 2; ++frame) {
    ctx->submitOnce([&](VkCommandBuffer cmd) {
      timer.reset(cmd);
      for (int i = 0; i < 2000; ++i) {
        timer.begin(cmd, "pass " + std::to_string(i % 7));
        vkCmdFillBuffer(cmd, buffer.handle(), VkDeviceSize(i) * 16, 16, uint32_t(i));
        timer.end(cmd);
      }
    });
    const auto passes = timer.read();
    ASSERT_EQ(passes.size(), 2000u);
    for (size_t i = 0; i < passes.size(); ++i) {
      EXPECT_EQ(passes[i].first, "pass " + std::to_string(i % 7));
      EXPECT_GE(passes[i].second, 0.0) << i;
      EXPECT_LT(passes[i].second, 1e4) << i;  // ticks from one pool pair, not garbage: under 10 s a fill
    }
  }
}

// Each limit refused by name before the allocation (ctx's device-memory tally unchanged). Lavapipe:
// maxMemoryAllocationSize and its one heap 2 GiB, maxStorageBufferRange 128 MiB, maxImageDimension2D
// 16384, maxImageDimension3D 4096.
class AllocationLimitsTest : public GpuTest {};
TEST_F(AllocationLimitsTest, BuffersAndImagesBeyondTheDeviceAreUserErrors) {
  const VkDeviceSize before = ctx->liveDeviceBytes();
  std::string m = messageOf([&] { vk::Buffer(*ctx, VkDeviceSize(3) << 30, VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, "huge"); });
  EXPECT_NE(m.find("buffer 'huge': needs 3.00 GiB (3221225472 bytes) in one allocation"), std::string::npos) << m;
  EXPECT_NE(m.find("(maxMemoryAllocationSize)"), std::string::npos) << m;
  const VkDeviceSize range = ctx->properties.limits.maxStorageBufferRange;
  m = messageOf([&] { vk::Buffer(*ctx, VkDeviceSize(range) + 4, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, false, "keys"); });
  EXPECT_NE(m.find("buffer 'keys': a storage buffer of"), std::string::npos) << m;
  EXPECT_NE(m.find("(maxStorageBufferRange)"), std::string::npos) << m;
  const uint32_t max2D = ctx->properties.limits.maxImageDimension2D, max3D = ctx->properties.limits.maxImageDimension3D;
  m = messageOf([&] {
    vk::Image(*ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {max2D + 1, 1, 1}, VK_IMAGE_USAGE_SAMPLED_BIT,
              VK_IMAGE_ASPECT_COLOR_BIT, "wide");
  });
  EXPECT_NE(m.find(fmt::format("image 'wide': an image of {}x1 texels", max2D + 1)), std::string::npos) << m;
  EXPECT_NE(m.find("(maxImageDimension2D)"), std::string::npos) << m;
  m = messageOf([&] {
    vk::Image(*ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R32_SFLOAT, {2, 2, max3D + 1}, VK_IMAGE_USAGE_SAMPLED_BIT,
              VK_IMAGE_ASPECT_COLOR_BIT, "deep");
  });
  EXPECT_NE(m.find(fmt::format("image 'deep': an image of 2x2x{} texels", max3D + 1)), std::string::npos) << m;
  m = messageOf([&] {
    vk::checkImageFits(*ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R32G32B32A32_SFLOAT, {1024, 1024, 200},
                       VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, "quality.preint_table [1024, 1024, 200]");
  });
  EXPECT_NE(m.find("quality.preint_table [1024, 1024, 200]: needs 3.12 GiB"), std::string::npos) << m;
  EXPECT_EQ(ctx->liveDeviceBytes(), before);
  // What fits is made (the checks refuse nothing within the limits).
  EXPECT_NO_THROW(vk::Buffer(*ctx, VkDeviceSize(range), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, false, "at the range"));
  EXPECT_NO_THROW(vk::checkImageFits(*ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_UNORM, {max2D, 1, 1},
                                     VK_IMAGE_USAGE_SAMPLED_BIT, "at the limit"));
}

// All allocations together within the heap: lavapipe takes device memory from the host without a
// bound (200 volumes: 6.3 GB). Two buffers of 1.25 GiB (never written, so never resident) exceed the
// 2 GiB heap: the second is refused, naming what is already held.
TEST_F(AllocationLimitsTest, AllAllocationsTogetherStayWithinTheHeap) {
  const VkDeviceSize heap = ctx->memoryProperties.memoryHeaps[0].size;
  ASSERT_EQ(ctx->memoryProperties.memoryHeapCount, 1u) << "lavapipe has one heap";
  const VkDeviceSize part = heap / 8 * 5;
  vk::Buffer first(*ctx, part, VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, "first");
  const std::string m = messageOf([&] { vk::Buffer(*ctx, part, VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, "second"); });
  EXPECT_NE(m.find("buffer 'second': needs"), std::string::npos) << m;
  EXPECT_NE(m.find("of device memory already held"), std::string::npos) << m;
  EXPECT_NE(m.find("memory heap of 2.00 GiB"), std::string::npos) << m;
}

}  // namespace
}  // namespace nebel::test
