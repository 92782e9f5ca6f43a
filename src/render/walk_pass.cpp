// The GPU random walks (walk_pass.h).
#include "render/walk_pass.h"

#include "core/error.h"
#include "core/progress.h"

#include <algorithm>
#include <chrono>
#include <cstring>

namespace nebel {
namespace {

struct WalkPush {
  uint32_t firstPath, pathCount, finish;
  float limit;
  uint32_t slots;
};

// Paths a dispatch walks from each target: about 2^20 paths a dispatch (a second or so on lavapipe for a
// thick cloud, milliseconds on a GPU), so that no single submission runs for long and progress is seen.
uint32_t pathsPerDispatch(size_t targets, int paths) {
  const size_t perDispatch = std::max<size_t>((size_t(1) << 20) / std::max<size_t>(targets, 1), 1);
  return uint32_t(std::min<size_t>(perDispatch, size_t(std::max(paths, 1))));
}

// Invocations per target in a walk dispatch: at least 2^18 in all where the paths allow (a GPU keeps
// that many threads in flight; lavapipe's cost is the same either way: the same paths are walked).
uint32_t slotsFor(size_t targets, uint32_t batch) {
  const size_t want = ((size_t(1) << 18) + std::max<size_t>(targets, 1) - 1) / std::max<size_t>(targets, 1);
  return uint32_t(std::clamp<size_t>(want, 1, batch));
}

void dispatchLinear(VkCommandBuffer cmd, size_t invocations) {
  const uint32_t groups = uint32_t((invocations + 63) / 64);
  const uint32_t gx = std::clamp<uint32_t>(groups, 1u, 65535u), gy = (groups + gx - 1) / gx;
  vkCmdDispatch(cmd, gx, std::max(gy, 1u), 1);
}

}  // namespace

WalkPass::WalkPass(vk::Context& ctx, const DensityGrid& grid, const LightingParams& params, const WalkSetup& setup,
                   const std::vector<glm::uvec2>& targets, const std::string& label)
    : ctx_(ctx), params_(params), targetCount_(targets.size()) {
  frame_.dims = grid.dims;
  frame_.worldFromLattice = grid.worldFromLattice;
  setupCounts_.sun = setup.sun;
  setupCounts_.majorant = setup.majorant;
  setupCounts_.lit = setup.lit;
  setupCounts_.maxSteps = setup.maxSteps;
  const size_t bytes = grid.values.size() * sizeof(float), range = ctx_.properties.limits.maxStorageBufferRange;
  if (bytes > range)
    fail("{}: quality.walk_device \"gpu\" needs the {}x{}x{} density grid in one storage buffer, {} bytes; the "
         "device allows {} (maxStorageBufferRange): use walk_device \"cpu\"",
         label, grid.dims.x, grid.dims.y, grid.dims.z, bytes, range);
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  density_ = vk::uploadBuffer(ctx_, grid.values.data(), bytes, storage, "walk density");
  sunDepth_ = vk::uploadBuffer(ctx_, setup.sunDepth.values.data(), setup.sunDepth.values.size() * sizeof(float), storage,
                               "walk sun depth");
  const glm::uvec2 none(0u);
  targets_ = vk::uploadBuffer(ctx_, targets.empty() ? &none : targets.data(), std::max<size_t>(targets.size(), 1) * sizeof(glm::uvec2),
                              storage, "walk targets");
  slots_ = slotsFor(targetCount_, pathsPerDispatch(targetCount_, params.walkPaths));
  const VkDeviceSize perSlot = std::max<VkDeviceSize>(VkDeviceSize(targetCount_) * slots_, 1);
  sums_ = vk::Buffer(ctx_, perSlot * sizeof(glm::vec4), storage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, false, "walk sums");
  counters_ = vk::Buffer(ctx_, perSlot * sizeof(glm::uvec4),
                         storage | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT, false, "walk counters");
  uniforms_ = vk::Buffer(ctx_, sizeof(GpuWalkUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true, "walk uniforms");
  pipeline_ = &ctx_.pipelines().compute("walks.comp",
                                      {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                      sizeof(WalkPush));
}

WalkStats WalkPass::run(VkBuffer out, const glm::dvec3& eye, float limit, bool* clamped) {
  const auto t0 = std::chrono::steady_clock::now();
  WalkStats stats;
  stats.runs = 1;
  stats.points = targetCount_;
  if (clamped) *clamped = false;
  if (targetCount_ == 0) return stats;
  LightingParams params = params_;
  params.walkEye = eye;
  const GpuWalkUniforms u = packWalkUniforms(frame_, params, setupCounts_, uint32_t(targetCount_));
  std::memcpy(uniforms_.mapped(), &u, sizeof u);
  const int paths = std::max(params.walkPaths, 1);
  const uint32_t batch = pathsPerDispatch(targetCount_, paths);
  Progress progress("nebel: lighting walks", "path", int64_t(targetCount_) * paths, walkProgress(), Progress::Lines::EachTenth);
  for (uint32_t first = 0; first < uint32_t(paths); first += batch) {
    const WalkPush push{first, std::min(batch, uint32_t(paths) - first), 0u, limit, slots_};
    const bool last = first + batch >= uint32_t(paths);
    ctx_.submitOnce([&](VkCommandBuffer cmd) {
      if (first == 0) {
        // Earlier uses of the sums, the counters and `out` (the last run, the radiance pass's reads) first.
        vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT,
                          VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                          VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
        vkCmdFillBuffer(cmd, sums_.handle(), 0, VK_WHOLE_SIZE, 0);
        vkCmdFillBuffer(cmd, counters_.handle(), 0, VK_WHOLE_SIZE, 0);
      }
      // The fills or the last batch's sums before this batch adds to them.
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_TRANSFER_WRITE_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
      const std::vector<vk::Descriptor> descriptors{
          vk::Descriptor::uniformBuffer(uniforms_.handle()), vk::Descriptor::storageBuffer(density_.handle()),
          vk::Descriptor::storageBuffer(sunDepth_.handle()), vk::Descriptor::storageBuffer(targets_.handle()),
          vk::Descriptor::storageBuffer(sums_.handle()),     vk::Descriptor::storageBuffer(counters_.handle()),
          vk::Descriptor::storageBuffer(out)};
      vk::bindPipeline(ctx_, cmd, *pipeline_, descriptors, &push, sizeof push);
      dispatchLinear(cmd, targetCount_ * slots_);
      if (!last) return;
      // The slots' sums into the output, then the counters' readback below.
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
      WalkPush finish = push;
      finish.finish = 1u;
      vk::bindPipeline(ctx_, cmd, *pipeline_, descriptors, &finish, sizeof finish);
      dispatchLinear(cmd, targetCount_);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    });
    progress.advance(int64_t(targetCount_) * push.pathCount);
  }
  std::vector<glm::uvec4> counts(targetCount_ * slots_);
  vk::readBuffer(ctx_, counters_.handle(), counts.size() * sizeof(glm::uvec4), counts.data(), "walk counters");
  for (const glm::uvec4& c : counts) {
    stats.collisions += c.x;
    stats.truncated += c.y;
    if (clamped && c.z != 0u) *clamped = true;
  }
  stats.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return stats;
}

}  // namespace nebel
