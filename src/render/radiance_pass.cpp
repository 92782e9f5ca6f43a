// The radiance pass of a lit cloud (radiance_pass.h).
#include "render/radiance_pass.h"

#include "core/error.h"
#include "optics/gpu_layout.h"
#include "render/gpu_types.h"
#include "optics/walks.h"
#include "terrain/sun_horizon.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

namespace nebel {
namespace {

// Half the resolution per axis (ceil): each texel the mean of the up to 2x2x2 texels it covers.
DensityGrid halved(const DensityGrid& g) {
  DensityGrid h;
  h.dims = (g.dims + 1) / 2;
  h.worldFromLattice = g.worldFromLattice;
  h.values.assign(size_t(h.dims.x) * size_t(h.dims.y) * size_t(h.dims.z), 0.0f);
  for (int z = 0; z < h.dims.z; ++z)
    for (int y = 0; y < h.dims.y; ++y)
      for (int x = 0; x < h.dims.x; ++x) {
        double sum = 0.0;
        int n = 0;
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              glm::ivec3 p(2 * x + dx, 2 * y + dy, 2 * z + dz);
              if (p.x >= g.dims.x || p.y >= g.dims.y || p.z >= g.dims.z) continue;
              sum += g.at(p.x, p.y, p.z);
              ++n;
            }
        h.values[size_t(x) + size_t(h.dims.x) * (size_t(y) + size_t(h.dims.y) * size_t(z))] = float(sum / n);
      }
  return h;
}

}  // namespace

RadiancePass::RadiancePass(vk::Context& ctx, const LatticeMesh& mesh, const LatticeMesh& whole,
                           const LightingParams& lighting, bool latticePoints, glm::dvec3 originWorld,
                           const std::string& label)
    : ctx_(ctx), latticePoints_(latticePoints) {
  cloudK_ = lighting.extinctionPerDensity;
  albedo_ = lighting.albedo;
  vertexCount_ = uint32_t(mesh.values.size());
  lit_ = radianceUpperBound(lighting) > 0.0;
  gMax_ = std::max(radianceUpperBound(lighting), 1e-6);
  rhoMax_ = cloudK_ * std::max<double>(whole.maxValue(), 1e-30);
  DensityGrid grid = denseGridOf(whole);  // the shadows of every slab
  // The terrain's shadow and the other volumes' depth towards the sun, and along the sky directions, per
  // vertex (the CPU twin's depthsOutside at the same points, so the two agree).
  const size_t stride = lit_ ? size_t(depthOutsideStride(lighting)) : 0;
  const bool shadowed = stride > 0;
  std::vector<float> outside;
  if (latticePoints) {
    // The hierarchy's tets have lattice points for vertices: g at every point of the grid.
    size_t points = grid.values.size(), range = ctx_.properties.limits.maxStorageBufferRange;
    if (points * sizeof(gpu::VolumeVertex) > range)
      fail("{}: a lit cloud with quality.lod_error or primitive \"bricks\" needs g at all {} lattice points; at most {} "
           "(maxStorageBufferRange "
           "{} bytes)",
           label, points, range / sizeof(gpu::VolumeVertex), range);
    std::vector<gpu::VolumeVertex> dense(lit_ ? points : 0);
    outside.resize(stride * points);
    if (lit_)
      tbb::parallel_for(0, grid.dims.z, [&](int z) {
        for (int y = 0; y < grid.dims.y; ++y)
          for (int x = 0; x < grid.dims.x; ++x) {
            size_t i = size_t(x) + size_t(grid.dims.x) * (size_t(y) + size_t(grid.dims.y) * size_t(z));
            const glm::dvec3 world(mesh.worldFromLattice * glm::dvec4(x, y, z, 1.0));
            dense[i].positionValue = glm::vec4(glm::vec3(world - originWorld), grid.values[i]);
            if (shadowed) depthsOutside(lighting, int(stride), world, &outside[stride * i]);
          }
      });
    if (lit_)
      denseVertices_ = vk::uploadBuffer(ctx_, dense.data(), dense.size() * sizeof(gpu::VolumeVertex),
                                        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "dense vertices");
    vertexCount_ = uint32_t(points);
    latticeDims_ = grid.dims;
  } else if (shadowed) {
    outside.resize(stride * vertexCount_);
    tbb::parallel_for(tbb::blocked_range<uint32_t>(0, vertexCount_, 1024), [&](const tbb::blocked_range<uint32_t>& r) {
      for (uint32_t v = r.begin(); v != r.end(); ++v)
        depthsOutside(lighting, int(stride),
                      glm::dvec3(mesh.worldFromLattice * glm::dvec4(glm::dvec3(mesh.vertexLattice[v]), 1.0)),
                      &outside[stride * v]);
    });
  }
  // The accurate setting: the walks' multiply scattered light per vertex (binding 5), from the full grid.
  std::vector<glm::vec4> walkSource;
  bool walks = false;
  if (lit_ && lighting.walkPaths > 0) {
    walkParams_ = lighting;
    walkedEye_ = lighting.walkEye;
    if (!latticePoints) {
      walkIndex_.resize(vertexCount_);
      for (uint32_t v = 0; v < vertexCount_; ++v) walkIndex_[v] = grid.index(mesh.vertexLattice[v]);
    }
    walkSetup_ = prepareWalks(grid, lighting);
    walks = !walkSetup_.points.empty();
  }
  float jMax = 0.0f;
  if (walks && lighting.walkDevice == WalkDevice::Gpu) {
    // The points this pass's vertices are (a slab's: only its own), each walked once.
    std::vector<glm::uvec2> targets;
    if (latticePoints) {
      for (uint32_t i : walkSetup_.points) targets.emplace_back(i, i);
    } else {
      std::vector<char> near(grid.values.size(), 0);
      for (uint32_t i : walkSetup_.points) near[i] = 1;
      for (uint32_t v = 0; v < vertexCount_; ++v)
        if (near[walkIndex_[v]]) targets.emplace_back(v, uint32_t(walkIndex_[v]));
    }
    walkPass_ = std::make_unique<WalkPass>(ctx_, grid, lighting, walkSetup_, targets, label);
    walkSetup_ = WalkSetup{};  // on the GPU now
    const std::vector<glm::vec4> zeros(vertexCount_, glm::vec4(0.0f));
    walkSource_ = vk::uploadBuffer(ctx_, zeros.data(), zeros.size() * sizeof(glm::vec4),
                                   VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                                   "walk source");
    runGpuWalks(0.0f);
    std::vector<glm::vec4> j(vertexCount_);
    vk::readBuffer(ctx_, walkSource_.handle(), j.size() * sizeof(glm::vec4), j.data(), "walk source readback");
    for (const glm::vec4& v : j) jMax = std::max({jMax, v.x, v.y, v.z});
  } else if (walks) {
    walkSource = walkSourceOf(grid);
    for (const glm::vec4& j : walkSource) jMax = std::max({jMax, j.x, j.y, j.z});
  }
  if (walks) {
    // View-dependent walks are redone when the eye moves: the table's g axis keeps room for twice the
    // first view's largest J_ms (a later view's values beyond it are clamped there, with a notice).
    walkLimit_ = lighting.walkTowardsEye ? 2.0f * jMax : jMax;
    gMax_ += double(walkLimit_);
    if (lighting.walkTowardsEye) {
      walksFollowEye_ = true;
      if (!walkPass_) walkGrid_ = grid;
      glm::dvec3 lo, hi;
      whole.worldBounds(lo, hi);
      walkBoxLo_ = lo, walkBoxHi_ = hi;
    }
  }
  if (!walkPass_) {
    const glm::vec4 noWalks(0.0f);  // a stand-in, never read (walks.x 0)
    walkSource_ = vk::uploadBuffer(ctx_, walkSource.empty() ? &noWalks : walkSource.data(),
                                   std::max<size_t>(walkSource.size(), 1) * sizeof(glm::vec4),
                                   VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT, "walk source");
  }
  const float none = 0.0f;  // a stand-in, never read (coarse.w 0)
  outside_ = vk::uploadBuffer(ctx_, outside.empty() ? &none : outside.data(), std::max<size_t>(outside.size(), 1) * sizeof(float),
                              VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "depths outside");
  radiance_ = vk::Buffer(ctx_, std::max<VkDeviceSize>(VkDeviceSize(vertexCount_) * 16, 16),
                         VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                         false, "radiance");
  if (!lit_) return;  // g = 0 (record clears the buffer): no density image and no lighting pass
  densityBytes_ = size_t(mesh.vertexDims.x) * size_t(mesh.vertexDims.y) * size_t(mesh.vertexDims.z) * 4;
  // The density image: a grid beyond maxImageDimension3D is halved (2x2x2 means) until it fits; the
  // radiance pass samples it in normalised coordinates, so it then sees a smoother cloud.
  const int maxDim = int(std::min<uint32_t>(ctx_.properties.limits.maxImageDimension3D, 1u << 30));
  const glm::ivec3 fullDims = grid.dims;
  while (grid.dims.x > maxDim || grid.dims.y > maxDim || grid.dims.z > maxDim) grid = halved(grid);
  if (grid.dims != fullDims)
    notices_.push_back(fmt::format("{}: the {}x{}x{} density grid exceeds maxImageDimension3D {}: lit from a {}x{}x{} copy",
                                   label, fullDims.x, fullDims.y, fullDims.z, maxDim, grid.dims.x, grid.dims.y,
                                   grid.dims.z));
  density_ = vk::uploadImage3D(ctx_, VK_FORMAT_R32_SFLOAT, {uint32_t(grid.dims.x), uint32_t(grid.dims.y), uint32_t(grid.dims.z)},
                               grid.values.data(), grid.values.size() * sizeof(float), "density");
  densitySampler_ = vk::Sampler(ctx_, VK_FILTER_LINEAR);
  GpuLightingUniforms lu = packLightingUniforms(mesh, lighting);  // with walks: the octaves off (N = 1)
  lu.walks.x = walks ? 1.0f : 0.0f;
  lu.vertexDims.w = int(vertexCount_);  // with LOD: every lattice point
  lu.coarse.w = outside.empty() ? 0.0f : 1.0f;
  lu.escapeV.w = outside.empty() ? 0.0f : float(stride - 1);
  lightingUniforms_ = vk::uploadBuffer(ctx_, &lu, sizeof lu, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "lighting");
  pipeline_ = &ctx_.pipelines().compute("radiance.comp",
                                      {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                       VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                      0);
}

void RadiancePass::addWalkStats(const WalkStats& stats, bool clamped) {
  walkStats_.points = stats.points;
  walkStats_.collisions += stats.collisions;
  walkStats_.truncated += stats.truncated;
  if (stats.truncated > 0 && !walkTruncationNoticed_) {
    walkTruncationNoticed_ = true;
    notices_.push_back(fmt::format("quality.walks: {} of the random walks crossed so much thin medium under the "
                                   "densest value's majorant that they were given up (their light is missing)",
                                   stats.truncated));
  }
  walkStats_.ms += stats.ms;
  ++walkStats_.runs;
  if (clamped && !walkClampNoticed_) {
    walkClampNoticed_ = true;
    notices_.push_back(fmt::format("a view's random-walk light exceeds twice the first view's; clamped to {:.4g} (the "
                                   "pre-integration axis)",
                                   walkLimit_));
  }
}

void RadiancePass::runGpuWalks(float limit) {
  bool clamped = false;
  const WalkStats stats = walkPass_->run(walkSource_.handle(), walkParams_.walkEye, limit, &clamped);
  addWalkStats(stats, clamped);
}

std::vector<glm::vec4> RadiancePass::walkSourceOf(const DensityGrid& grid) {
  WalkStats stats;
  const std::vector<glm::vec3> walks = multipleScatteringWalks(grid, walkParams_, &stats, &walkSetup_);
  std::vector<glm::vec4> out;
  bool clamped = false;
  if (!walks.empty()) {
    out.resize(vertexCount_);
    for (uint32_t v = 0; v < vertexCount_; ++v) {
      glm::vec3 j = walks[walkIndex_.empty() ? size_t(v) : walkIndex_[v]];
      if (walkLimit_ > 0.0f && glm::any(glm::greaterThan(j, glm::vec3(walkLimit_)))) j = glm::min(j, glm::vec3(walkLimit_)), clamped = true;
      out[v] = glm::vec4(j, 0.0f);
    }
  }
  addWalkStats(stats, clamped);
  return out;
}

namespace {

// The distance from p to the box [lo, hi] (0 inside).
double distanceToBox(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
  return glm::length(glm::max(glm::max(lo - p, p - hi), glm::dvec3(0.0)));
}

}  // namespace

bool RadiancePass::record(VkCommandBuffer cmd, vk::PassTimer& timer, VkBuffer meshVertices, const glm::dvec3& eye) {
  // View-dependent walks: redone once the eye has moved by 0.5% of its distance to the cloud's box (about
  // 0.3 degrees as seen from its nearest point), then the pass runs again.
  if (done_ && followEye_ && walksFollowEye_ &&
      glm::length(eye - walkedEye_) > 0.005 * distanceToBox(eye, walkBoxLo_, walkBoxHi_)) {
    walkedEye_ = eye;
    walkParams_.walkEye = eye;
    if (walkPass_) {
      // Its own submissions, ordered after the last frames' reads of binding 5 (WalkPass::run); its
      // writes before this frame's pass reads them, and the last frames' reads of the radiance buffer
      // before the pass writes it.
      runGpuWalks(walkLimit_);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
    } else {
      const std::vector<glm::vec4> source = walkSourceOf(walkGrid_);
      // The last frames' reads of binding 5 and of the radiance buffer come first (write after read).
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                        0, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, 0);
      const size_t bytes = source.size() * sizeof(glm::vec4), chunk = 65536;  // vkCmdUpdateBuffer's limit
      for (size_t at = 0; at < bytes; at += chunk)
        vkCmdUpdateBuffer(cmd, walkSource_.handle(), at, std::min(chunk, bytes - at),
                          reinterpret_cast<const char*>(source.data()) + at);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                        VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
    }
    done_ = false;
  }
  if (done_) return false;
  done_ = true;
  if (!lit_) {  // no sun and no sky: g = 0, no lighting pass
    vkCmdFillBuffer(cmd, radiance_.handle(), 0, VK_WHOLE_SIZE, 0);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                      VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
    return true;
  }
  timer.begin(cmd, "radiance");
  vk::bindPipeline(ctx_, cmd, *pipeline_,
                   {vk::Descriptor::uniformBuffer(lightingUniforms_.handle()),
                    vk::Descriptor::sampledImage(densitySampler_.handle(), density_.view()),
                    vk::Descriptor::storageBuffer(latticePoints_ ? denseVertices_.handle() : meshVertices),
                    vk::Descriptor::storageBuffer(radiance_.handle()),
                    vk::Descriptor::storageBuffer(outside_.handle()),
                    vk::Descriptor::storageBuffer(walkSource_.handle())});
  uint32_t groups = (vertexCount_ + 63) / 64;
  uint32_t gx = std::min<uint32_t>(std::max(groups, 1u), 65535u), gy = (groups + gx - 1) / gx;
  vkCmdDispatch(cmd, gx, std::max(gy, 1u), 1);
  // The raster stage reads g per fragment (and tests copy it out).
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
  timer.end(cmd);
  return true;
}

std::vector<glm::vec4> RadiancePass::read() const {
  std::vector<glm::vec4> out;
  if (!done_ || vertexCount_ == 0) return out;
  out.resize(vertexCount_);
  vk::readBuffer(ctx_, radiance_.handle(), VkDeviceSize(vertexCount_) * 16, out.data(), "radiance readback");
  return out;
}

size_t RadiancePass::gpuBytes() const { return radiance_.size() + densityBytes_; }

}  // namespace nebel
