// GPU radix sort: see radix_sort.h; shaders glsl/radix_*.comp (notes on lavapipe in radix_common.glsl).
//
// Digits are 4 bits. Each invocation counts the digits of its contiguous run of 32 keys in eight
// registers (two 16-bit counters each) and the workgroup scans those with subgroup arithmetic, so
// ranking needs no shared-memory atomics and almost no shared memory. 8-bit digits would halve the
// passes but need 256 counters per invocation (16x the registers/shared memory: over lavapipe's 32 KiB
// at 256 invocations) and a 256-way select per key, where lavapipe pays per SIMD lane for any
// dynamically indexed access; a 4-bit pass is dominated by the two scattered stores per key.
//
// Per pass: histogram (one workgroup per 8192-key block), scan (one workgroup), scatter (one workgroup
// per block), each an indirect dispatch sized by radix_args.comp from the GPU-side count.
#include "render/radix_sort.h"

#include "core/error.h"

#include <algorithm>

namespace nebel {
namespace {

// Info buffer layout (uints): glsl/shared.h RS_INFO_*.
constexpr VkDeviceSize kBlockDispatchOffset = RS_INFO_BLOCK_DISPATCH * sizeof(uint32_t);
constexpr VkDeviceSize kScanDispatchOffset = RS_INFO_SCAN_DISPATCH * sizeof(uint32_t);
constexpr VkDeviceSize kInfoBytes = RS_INFO_UINTS * sizeof(uint32_t);
using ArgsPush = gpu::RadixArgsPush;
using DigitPush = gpu::RadixDigitPush;

void computeBarrier(VkCommandBuffer cmd) {
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

}  // namespace

RadixSort::RadixSort(vk::Context& ctx, uint32_t maxCount)
    : ctx_(ctx), maxCount_(maxCount), maxBlocks_(std::max<uint32_t>(1, uint32_t((uint64_t(maxCount) + kBlock - 1) / kBlock))) {
  // Scratch rounded up to whole uvec4s (radix_copy.comp reads the last one whole).
  VkDeviceSize pairBytes = std::max<VkDeviceSize>((VkDeviceSize(maxCount) + 3) / 4 * 16, 16);
  NEBEL_CHECK(pairBytes <= ctx.properties.limits.maxStorageBufferRange, "radix sort of {} keys exceeds maxStorageBufferRange {}",
              maxCount, ctx.properties.limits.maxStorageBufferRange);
  constexpr VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  keysTmp_ = vk::Buffer(ctx, pairBytes, storage, false, "radix keys scratch");
  valuesTmp_ = vk::Buffer(ctx, pairBytes, storage, false, "radix values scratch");
  hist_ = vk::Buffer(ctx, VkDeviceSize(maxBlocks_) * kRadix * sizeof(uint32_t), storage, false, "radix histograms");
  offsets_ = vk::Buffer(ctx, VkDeviceSize(maxBlocks_) * kRadix * sizeof(uint32_t), storage, false, "radix offsets");
  info_ = vk::Buffer(ctx, kInfoBytes, storage | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, false, "radix indirect args");

  using T = VkDescriptorType;
  constexpr T sb = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
  args_ = &ctx.pipelines().compute("radix_args.comp", std::vector<T>{sb, sb}, sizeof(ArgsPush));
  histogram_ = &ctx.pipelines().compute("radix_histogram.comp", std::vector<T>{sb, sb, sb}, sizeof(DigitPush));
  scan_ = &ctx.pipelines().compute("radix_scan.comp", std::vector<T>{sb, sb, sb}, 0);
  scatter_ = &ctx.pipelines().compute("radix_scatter.comp", std::vector<T>(6, sb), sizeof(DigitPush));
  copy_ = &ctx.pipelines().compute("radix_copy.comp", std::vector<T>(5, sb), 0);
}

size_t RadixSort::scratchBytes() const {
  return size_t(keysTmp_.size() + valuesTmp_.size() + hist_.size() + offsets_.size() + info_.size());
}

namespace {
struct TimedScope {
  TimedScope(vk::PassTimer* t, VkCommandBuffer cmd, const char* name) : t(t), cmd(cmd) {
    if (t) t->begin(cmd, name);
  }
  ~TimedScope() {
    if (t) t->end(cmd);
  }
  vk::PassTimer* t;
  VkCommandBuffer cmd;
};
}  // namespace

void RadixSort::record(VkCommandBuffer cmd, VkBuffer keys, VkBuffer values, VkBuffer countBuffer,
                       VkDeviceSize countOffset, uint32_t keyBits) {
  NEBEL_CHECK(keyBits >= 1 && keyBits <= 32, "keyBits {} not in 1..32", keyBits);
  NEBEL_CHECK(countOffset % 4 == 0, "countOffset {} not a multiple of 4", countOffset);
  using vk::Descriptor;
  const Descriptor info = Descriptor::storageBuffer(info_.handle());
  const Descriptor hist = Descriptor::storageBuffer(hist_.handle());
  const Descriptor offsets = Descriptor::storageBuffer(offsets_.handle());

  ArgsPush ap{uint32_t(countOffset / 4), maxCount_};
  vk::bindPipeline(ctx_, cmd, *args_, {Descriptor::storageBuffer(countBuffer), info}, &ap, sizeof(ap));
  {
    TimedScope ts(timer_, cmd, "radix args");
    vkCmdDispatch(cmd, 1, 1, 1);
  }
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT);

  const Descriptor user[2] = {Descriptor::storageBuffer(keys), Descriptor::storageBuffer(values)};
  const Descriptor tmp[2] = {Descriptor::storageBuffer(keysTmp_.handle()), Descriptor::storageBuffer(valuesTmp_.handle())};
  const uint32_t passes = (keyBits + kDigitBits - 1) / kDigitBits;
  for (uint32_t p = 0; p < passes; ++p) {
    const Descriptor* src = p % 2 == 0 ? user : tmp;
    const Descriptor* dst = p % 2 == 0 ? tmp : user;
    DigitPush dp{p * kDigitBits, std::min(kDigitBits, keyBits - p * kDigitBits)};
    vk::bindPipeline(ctx_, cmd, *histogram_, {info, src[0], hist}, &dp, sizeof(dp));
    {
      TimedScope ts(timer_, cmd, "radix histogram");
      vkCmdDispatchIndirect(cmd, info_.handle(), kBlockDispatchOffset);
    }
    computeBarrier(cmd);
    vk::bindPipeline(ctx_, cmd, *scan_, {info, hist, offsets});
    {
      TimedScope ts(timer_, cmd, "radix scan");
      vkCmdDispatchIndirect(cmd, info_.handle(), kScanDispatchOffset);
    }
    computeBarrier(cmd);
    vk::bindPipeline(ctx_, cmd, *scatter_, {info, src[0], src[1], offsets, dst[0], dst[1]}, &dp, sizeof(dp));
    {
      TimedScope ts(timer_, cmd, "radix scatter");
      vkCmdDispatchIndirect(cmd, info_.handle(), kBlockDispatchOffset);
    }
    if (p + 1 < passes) computeBarrier(cmd);
  }
  if (passes % 2 == 1) {  // the result is in scratch: copy it home
    computeBarrier(cmd);
    vk::bindPipeline(ctx_, cmd, *copy_, {info, tmp[0], tmp[1], user[0], user[1]});
    TimedScope ts(timer_, cmd, "radix copy");
    vkCmdDispatchIndirect(cmd, info_.handle(), kBlockDispatchOffset);
  }
  // Results visible to later compute, vertex and indirect-draw reads; this also orders the next
  // record()'s writes of the scratch buffers after this one's reads.
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT |
                        VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_READ_BIT | VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT |
                        VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
}

}  // namespace nebel
