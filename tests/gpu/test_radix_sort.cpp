// GPU radix sort (src/render/radix_sort.h) against std::stable_sort on (key, index) pairs: values are
// the original indices, so stability is checked exactly. Built twice: test_sort (label gpu) and, with
// NEBEL_SORT_SLOW, test_sort_slow (label slow, 10 M keys).
#include "gpu_test.h"
#include "render/radix_sort.h"
#include "vk/resources.h"

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

namespace nebel::test {
namespace {

using RadixSortTest = GpuTest;

enum class Pattern { Random, Mod5, Sorted, Reverse };

std::vector<uint32_t> makeKeys(size_t n, Pattern pattern, uint32_t keyBits, uint32_t seed) {
  std::mt19937 rng(seed);
  const uint32_t mask = keyBits == 32 ? ~0u : (1u << keyBits) - 1u;
  std::vector<uint32_t> k(n);
  for (size_t i = 0; i < n; ++i) {
    switch (pattern) {
      case Pattern::Random: k[i] = rng() & mask; break;
      case Pattern::Mod5: k[i] = rng() % 5u; break;
      case Pattern::Sorted: k[i] = uint32_t(uint64_t(i) * mask / std::max<size_t>(n, 1)); break;
      case Pattern::Reverse: k[i] = uint32_t(uint64_t(n - 1 - i) * mask / std::max<size_t>(n, 1)); break;
    }
  }
  return k;
}

constexpr uint32_t kTail = 7;           // elements past count, which must stay untouched
constexpr uint32_t kSentinel = 0xDEADBEEFu;

struct Sorted {
  std::vector<uint32_t> keys, values;  // count + kTail each
  double bestMs = 0.0;
};

// Uploads keys (values = index), writes the count on the GPU side of the submission, records `reps`
// sorts in one command buffer (each from a fresh copy of the input), and reads back the last result.
// With `profile`, also prints the GPU time of each kind of dispatch of the last sort.
Sorted gpuSort(vk::Context& ctx, RadixSort& sorter, const std::vector<uint32_t>& keys, uint32_t keyBits, int reps = 1,
               bool profile = false) {
  const uint32_t n = uint32_t(keys.size());
  std::vector<uint32_t> k(keys), v(n);
  std::iota(v.begin(), v.end(), 0u);
  k.insert(k.end(), kTail, kSentinel);
  v.insert(v.end(), kTail, kSentinel);
  const VkDeviceSize bytes = VkDeviceSize(n + kTail) * 4;
  constexpr VkBufferUsageFlags usage =
      VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  vk::Buffer srcK = vk::uploadBuffer(ctx, k.data(), bytes, usage);
  vk::Buffer srcV = vk::uploadBuffer(ctx, v.data(), bytes, usage);
  vk::Buffer workK(ctx, bytes, usage, false), workV(ctx, bytes, usage, false);
  const uint32_t countWords[4] = {12345u, 67890u, n, 0u};  // count at offset 8: a non-zero countOffset
  vk::Buffer countBuf(ctx, sizeof(countWords), usage, false);
  vk::Buffer readK(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true), readV(ctx, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true);
  vk::PassTimer timer(ctx, uint32_t(reps));
  vk::PassTimer passTimer(ctx, 64 * uint32_t(reps));

  ctx.submitOnce([&](VkCommandBuffer cmd) {
    timer.reset(cmd);
    vkCmdUpdateBuffer(cmd, countBuf.handle(), 0, sizeof(countWords), countWords);
    for (int r = 0; r < reps; ++r) {
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COPY_BIT,
                        VK_ACCESS_2_TRANSFER_WRITE_BIT);
      VkBufferCopy region{0, 0, bytes};
      vkCmdCopyBuffer(cmd, srcK.handle(), workK.handle(), 1, &region);
      vkCmdCopyBuffer(cmd, srcV.handle(), workV.handle(), 1, &region);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
      if (profile && r == 0) passTimer.reset(cmd);
      if (profile) sorter.setPassTimer(&passTimer);
      timer.begin(cmd, "sort");
      sorter.record(cmd, workK.handle(), workV.handle(), countBuf.handle(), 8, keyBits);
      timer.end(cmd);
      sorter.setPassTimer(nullptr);
    }
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferCopy region{0, 0, bytes};
    vkCmdCopyBuffer(cmd, workK.handle(), readK.handle(), 1, &region);
    vkCmdCopyBuffer(cmd, workV.handle(), readV.handle(), 1, &region);
  });
  Sorted out;
  out.keys.assign(static_cast<const uint32_t*>(readK.mapped()), static_cast<const uint32_t*>(readK.mapped()) + n + kTail);
  out.values.assign(static_cast<const uint32_t*>(readV.mapped()), static_cast<const uint32_t*>(readV.mapped()) + n + kTail);
  double best = 1e30;
  for (auto& [name, ms] : timer.read()) best = std::min(best, ms);
  out.bestMs = best;
  if (profile) {
    // Per dispatch kind: the sum over one sort's passes, best of the reps.
    std::vector<std::pair<std::string, double>> times = passTimer.read(), best;
    const size_t perSort = times.size() / size_t(reps);
    for (int r = 0; r < reps; ++r) {
      std::vector<std::pair<std::string, double>> sums;
      for (size_t i = r * perSort; i < (r + 1) * perSort; ++i) {
        auto it = std::find_if(sums.begin(), sums.end(), [&](auto& e) { return e.first == times[i].first; });
        if (it == sums.end()) sums.push_back(times[i]);
        else it->second += times[i].second;
      }
      if (best.empty()) best = sums;
      for (size_t i = 0; i < sums.size(); ++i) best[i].second = std::min(best[i].second, sums[i].second);
    }
    for (auto& [name, ms] : best) std::printf("[radix sort]   %-16s %8.2f ms (all passes)\n", name.c_str(), ms);
  }
  return out;
}

// Exact comparison with std::stable_sort on the low keyBits bits; returns the number of mismatches.
size_t checkSorted(const std::vector<uint32_t>& keys, uint32_t keyBits, const Sorted& got) {
  const uint32_t mask = keyBits == 32 ? ~0u : (1u << keyBits) - 1u;
  const size_t n = keys.size();
  std::vector<uint32_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0u);
  std::stable_sort(idx.begin(), idx.end(), [&](uint32_t a, uint32_t b) { return (keys[a] & mask) < (keys[b] & mask); });
  size_t bad = 0;
  for (size_t i = 0; i < n; ++i)
    if (got.values[i] != idx[i] || got.keys[i] != keys[idx[i]]) {
      if (bad < 5)
        ADD_FAILURE() << "n=" << n << " keyBits=" << keyBits << " at " << i << ": got (" << got.keys[i] << ", "
                      << got.values[i] << "), want (" << keys[idx[i]] << ", " << idx[i] << ")";
      ++bad;
    }
  for (size_t i = n; i < n + kTail; ++i)
    if (got.keys[i] != kSentinel || got.values[i] != kSentinel) {
      ADD_FAILURE() << "n=" << n << ": element " << i << " past count was written";
      ++bad;
    }
  return bad;
}

#ifndef NEBEL_SORT_SLOW

const std::vector<uint32_t> kSizes = {0, 1, 2, 7, 255, 256, 257, 4097, 8191, 8193, 100000, 1000000};

void sweep(vk::Context& ctx, Pattern pattern, uint32_t genBits, uint32_t keyBits, uint32_t seed) {
  RadixSort sorter(ctx, 1000000);
  for (uint32_t n : kSizes) {
    std::vector<uint32_t> keys = makeKeys(n, pattern, genBits, seed + n);
    Sorted got = gpuSort(ctx, sorter, keys, keyBits);
    EXPECT_EQ(checkSorted(keys, keyBits, got), 0u) << "size " << n;
  }
}

TEST_F(RadixSortTest, Random32Bit) { sweep(*ctx, Pattern::Random, 32, 32, 1); }
TEST_F(RadixSortTest, Random16Bit) { sweep(*ctx, Pattern::Random, 16, 16, 2); }
TEST_F(RadixSortTest, HighBitsIgnored) { sweep(*ctx, Pattern::Random, 32, 16, 3); }
TEST_F(RadixSortTest, ManyDuplicates) { sweep(*ctx, Pattern::Mod5, 32, 32, 4); }
TEST_F(RadixSortTest, ManyDuplicates3Bit) { sweep(*ctx, Pattern::Mod5, 32, 3, 5); }
TEST_F(RadixSortTest, AlreadySorted) { sweep(*ctx, Pattern::Sorted, 32, 32, 6); }
TEST_F(RadixSortTest, ReverseSorted) { sweep(*ctx, Pattern::Reverse, 32, 32, 7); }

// Odd pass counts (copy back from scratch), digits narrower than 4 bits, masked high bits.
TEST_F(RadixSortTest, OddAndPartialDigitWidths) {
  RadixSort sorter(*ctx, 100000);
  for (uint32_t keyBits : {1u, 2u, 4u, 5u, 12u, 20u, 31u})
    for (uint32_t n : {0u, 257u, 100000u}) {
      std::vector<uint32_t> keys = makeKeys(n, Pattern::Random, 32, keyBits * 1000 + n);
      Sorted got = gpuSort(*ctx, sorter, keys, keyBits);
      EXPECT_EQ(checkSorted(keys, keyBits, got), 0u) << "keyBits " << keyBits << " size " << n;
    }
}

// A count above maxCount is clamped: the first maxCount pairs are sorted, the rest untouched.
TEST_F(RadixSortTest, CountClampedToMaxCount) {
  RadixSort sorter(*ctx, 5000);
  std::vector<uint32_t> keys = makeKeys(6000, Pattern::Random, 32, 11);
  Sorted got = gpuSort(*ctx, sorter, keys, 32);
  std::vector<uint32_t> head(keys.begin(), keys.begin() + 5000);
  Sorted gotHead;
  gotHead.keys.assign(got.keys.begin(), got.keys.begin() + 5000);
  gotHead.values.assign(got.values.begin(), got.values.begin() + 5000);
  gotHead.keys.insert(gotHead.keys.end(), kTail, kSentinel);
  gotHead.values.insert(gotHead.values.end(), kTail, kSentinel);
  EXPECT_EQ(checkSorted(head, 32, gotHead), 0u);
  for (uint32_t i = 5000; i < 6000; ++i) {
    EXPECT_EQ(got.keys[i], keys[i]);
    EXPECT_EQ(got.values[i], i);
  }
}

// Several sorts with one RadixSort in one command buffer (scratch reuse is ordered by its barriers);
// prints the GPU time of 1 M random 32-bit keys.
TEST_F(RadixSortTest, Throughput1M) {
  RadixSort sorter(*ctx, 1000000);
  std::vector<uint32_t> keys = makeKeys(1000000, Pattern::Random, 32, 99);
  const int reps = std::getenv("NEBEL_SORT_REPS") ? std::atoi(std::getenv("NEBEL_SORT_REPS")) : 3;
  Sorted got = gpuSort(*ctx, sorter, keys, 32, reps, true);
  EXPECT_EQ(checkSorted(keys, 32, got), 0u);
  std::printf("[radix sort] 1M keys, 32 bits: %.2f ms = %.1f M keys/s (best of %d, scratch %.1f MiB)\n", got.bestMs,
              1.0 / got.bestMs * 1e3, reps, sorter.scratchBytes() / 1048576.0);
  keys = makeKeys(1000000, Pattern::Random, 16, 98);
  got = gpuSort(*ctx, sorter, keys, 16, 3);
  EXPECT_EQ(checkSorted(keys, 16, got), 0u);
  std::printf("[radix sort] 1M keys, 16 bits: %.2f ms = %.1f M keys/s (best of 3)\n", got.bestMs, 1.0 / got.bestMs * 1e3);
}

#else  // NEBEL_SORT_SLOW

TEST_F(RadixSortTest, Random32Bit10M) {
  const uint32_t n = 10000000;
  RadixSort sorter(*ctx, n);
  std::vector<uint32_t> keys = makeKeys(n, Pattern::Random, 32, 1234);
  Sorted got = gpuSort(*ctx, sorter, keys, 32, 3, true);
  EXPECT_EQ(checkSorted(keys, 32, got), 0u);
  std::printf("[radix sort] 10M keys, 32 bits: %.2f ms = %.1f M keys/s (best of 3, scratch %.1f MiB)\n", got.bestMs,
              n / 1e6 / got.bestMs * 1e3, sorter.scratchBytes() / 1048576.0);
}

TEST_F(RadixSortTest, Duplicates10M) {
  const uint32_t n = 10000000;
  RadixSort sorter(*ctx, n);
  std::vector<uint32_t> keys = makeKeys(n, Pattern::Mod5, 32, 4321);
  Sorted got = gpuSort(*ctx, sorter, keys, 32);
  EXPECT_EQ(checkSorted(keys, 32, got), 0u);
}

#endif

}  // namespace
}  // namespace nebel::test
