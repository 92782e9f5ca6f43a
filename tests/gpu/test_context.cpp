// vk::Context construction that fails after vkCreateInstance (an unknown --device, a bad test-hook
// value, a presentation check that throws or refuses): the error reaches the caller as it was raised,
// and the instance and messenger created before it are destroyed (Context::liveInstances).
#include "core/error.h"
#include "vk/context.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>

using namespace nebel;

namespace {

vk::ContextOptions lavapipe() {
  vk::ContextOptions o;
  o.device = "llvmpipe";
  o.validation = true;
  return o;
}

// The message of the UserError that constructing a Context with `o` throws ("" when none is thrown).
std::string userErrorOf(const vk::ContextOptions& o) {
  try {
    vk::Context ctx(o);
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Context, AnUnknownDeviceThrowsAfterTheInstanceAndLeavesNoInstance) {
  const int before = vk::Context::liveInstances();
  vk::ContextOptions o = lavapipe();
  o.device = "no-such-device-nebel";
  std::string e = userErrorOf(o);
  EXPECT_NE(e.find("--device no-such-device-nebel: no such Vulkan device; devices are:"), std::string::npos) << e;
  EXPECT_NE(e.find("llvmpipe"), std::string::npos) << e;  // the listing needed the instance
  EXPECT_EQ(vk::Context::liveInstances(), before);
  o.device = "99";
  EXPECT_NE(userErrorOf(o).find("--device 99: no such Vulkan device"), std::string::npos);
  EXPECT_EQ(vk::Context::liveInstances(), before);
}

TEST(Context, FailuresWhileChoosingTheQueueLeaveNoInstance) {
  const int before = vk::Context::liveInstances();
  vk::ContextOptions o = lavapipe();
  o.canPresent = [](VkInstance, VkPhysicalDevice, uint32_t) -> bool { throw std::runtime_error("window gone"); };
  EXPECT_THROW({ vk::Context ctx(o); }, std::runtime_error);
  EXPECT_EQ(vk::Context::liveInstances(), before);
  o.canPresent = [](VkInstance, VkPhysicalDevice, uint32_t) { return false; };
  EXPECT_NE(userErrorOf(o).find("no graphics+compute queue can present"), std::string::npos);
  EXPECT_EQ(vk::Context::liveInstances(), before);
  o.device = "";  // the automatic choice skips devices that cannot present: none is left
  EXPECT_NE(userErrorOf(o).find("no Vulkan 1.3 device found"), std::string::npos);
  EXPECT_EQ(vk::Context::liveInstances(), before);
}

TEST(Context, ABadLimitHookLeavesNoInstance) {
  const int before = vk::Context::liveInstances();
  ::setenv("NEBEL_LIMIT_IMAGE_DIMENSION_3D", "lots", 1);
  std::string e = userErrorOf(lavapipe());
  ::unsetenv("NEBEL_LIMIT_IMAGE_DIMENSION_3D");
  EXPECT_NE(e.find("NEBEL_LIMIT_IMAGE_DIMENSION_3D=lots: expected a positive integer"), std::string::npos) << e;
  EXPECT_EQ(vk::Context::liveInstances(), before);
}

TEST(Context, AfterFailedOnesAContextStillWorksAndReleasesItsInstance) {
  vk::ContextOptions bad = lavapipe();
  bad.device = "no-such-device-nebel";
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(userErrorOf(bad).empty());
  const int before = vk::Context::liveInstances();
  {
    vk::Context ctx(lavapipe());
    EXPECT_EQ(vk::Context::liveInstances(), before + 1);
    EXPECT_NE(ctx.device, VK_NULL_HANDLE);
    ctx.submitOnce([](VkCommandBuffer) {});
    EXPECT_EQ(ctx.validationMessageCount(), 0u);
  }
  EXPECT_EQ(vk::Context::liveInstances(), before);
}
