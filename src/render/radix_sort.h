// GPU radix sort of (uint key, uint value) pairs, recorded into a command buffer; the element count is
// read on the GPU (indirect dispatch), so a frame can sort what a compute pass just produced.
//
// Reduce-then-scan, 4-bit digits, ceil(keyBits / 4) passes of three dispatches each (histograms of
// 8192-key blocks, one-workgroup scan of the digit-major (digit, block) table, stable scatter), plus
// one dispatch writing the indirect arguments and, for an odd pass count, a copy back. No inter-workgroup
// communication inside a dispatch: safe on lavapipe, whose workgroups have no forward-progress guarantee.
#pragma once

#include "render/gpu_types.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <cstddef>
#include <cstdint>

namespace nebel {

class RadixSort {
 public:
  // Keys (and values) per workgroup block: glsl/shared.h RS_*.
  static constexpr uint32_t kWorkgroupSize = RS_WG;
  static constexpr uint32_t kItemsPerThread = RS_ITEMS;
  static constexpr uint32_t kBlock = kWorkgroupSize * kItemsPerThread;
  static constexpr uint32_t kDigitBits = 4;
  static constexpr uint32_t kRadix = 1u << kDigitBits;
  static_assert(kRadix == RS_RADIX);

  // Allocates scratch (ping-pong keys/values, histograms, indirect args) for up to maxCount pairs.
  RadixSort(vk::Context& ctx, uint32_t maxCount);

  // Records an ascending stable sort of (keys[i], values[i]), i < count, where count is the uint at
  // countBuffer + countOffset (written earlier on the GPU; clamped to maxCount). Only the low keyBits
  // (1..32) bits of each key are compared; keys keep all their bits. The result ends in keys/values.
  // The caller places a barrier (compute-shader write -> compute-shader read) before; this records
  // every barrier between its own passes and a final one making keys/values visible to compute,
  // vertex-shader and draw-indirect reads. Elements at and past count are not touched.
  void record(VkCommandBuffer cmd, VkBuffer keys, VkBuffer values, VkBuffer countBuffer, VkDeviceSize countOffset,
              uint32_t keyBits);

  uint32_t maxCount() const { return maxCount_; }
  size_t scratchBytes() const;  // for --stats memory reporting

  // Optional: time every dispatch of later record() calls with `timer` (profiling; nullptr = off).
  void setPassTimer(vk::PassTimer* timer) { timer_ = timer; }

 private:
  vk::Context& ctx_;
  uint32_t maxCount_;
  uint32_t maxBlocks_;
  vk::Buffer keysTmp_, valuesTmp_, hist_, offsets_, info_;
  vk::PassTimer* timer_ = nullptr;
  const vk::Pipeline *args_ = nullptr, *histogram_ = nullptr, *scan_ = nullptr, *scatter_ = nullptr,
                     *copy_ = nullptr;  // shared (ctx.pipelines())
};

}  // namespace nebel
