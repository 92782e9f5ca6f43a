// The accurate lighting's random walks on the GPU (quality.walks with walk_device "gpu"; the estimator:
// optics/walks.h, the shader: glsl/walks.comp): J_ms at the lattice points a radiance pass lights,
// written into its binding 5. Synchronous like the CPU walks it replaces (its own submissions, a batch of
// paths each, waited for): the caller knows the values' largest before it builds its table, and the
// counts for --stats.
#pragma once

#include "optics/walks.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <glm/glm.hpp>

#include <string>
#include <vector>

namespace nebel {

class WalkPass {
 public:
  // targets: (output index, lattice index of `grid`) for each point to walk from: the points of `setup`
  // that the caller's vertices are. Fails (naming `label`) when the grid exceeds maxStorageBufferRange.
  WalkPass(vk::Context& ctx, const DensityGrid& grid, const LightingParams& params, const WalkSetup& setup,
           const std::vector<glm::uvec2>& targets, const std::string& label);

  // Walks params.walkPaths paths from every target towards `eye` (used when params.walkTowardsEye) and
  // writes J_ms (clamped to `limit` when above 0; *clamped says whether any was) into `out` (vec4 per
  // output index; the other entries are left as they are). The first barrier orders it after every
  // earlier use of `out` on the queue; the caller's later reads need a compute -> their stage barrier.
  WalkStats run(VkBuffer out, const glm::dvec3& eye, float limit, bool* clamped);

  size_t targets() const { return targetCount_; }

 private:
  vk::Context& ctx_;
  DensityGrid frame_;  // the grid's dims and worldFromLattice (no values): packWalkUniforms' frame
  LightingParams params_;
  WalkSetup setupCounts_;  // sun, majorant, lit and maxSteps (no points, no depths)
  size_t targetCount_ = 0;
  uint32_t slots_ = 1;  // invocations per target in a walk dispatch (glsl/walks.comp)
  vk::Buffer density_, sunDepth_, targets_, sums_, counters_, uniforms_;
  const vk::Pipeline* pipeline_ = nullptr;
};

}  // namespace nebel
