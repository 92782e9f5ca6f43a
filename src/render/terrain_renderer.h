// The GPU side of the terrain and its ground fog: the maps are loaded and the LOD hierarchy is built
// once; every frame the CPU builds the view-dependent mesh and the fog prisms (Röttger's PCP: a prism
// on every LOD triangle with fog), uploads them, and the passes draw the terrain (opaque) and the fog.
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "terrain/heightmap.h"
#include "terrain/terrain_lod.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <future>
#include <memory>

namespace nebel {

struct FrameStats;

class TerrainRenderer {
 public:
  TerrainRenderer(vk::Context& ctx, const SceneDesc& scene, VkFormat colorFormat, VkFormat depthFormat, int width,
                  int height);

  // This frame's LOD mesh and prisms, built on the CPU and written to host-visible buffers.
  void prepare(const Camera& camera, FrameStats& stats, bool measureLodError = false);
  // Inside the opaque pass's rendering: the terrain mesh, writing depth.
  void recordTerrain(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms);
  // The fog of the scene's method into `color` (depth read-only and sampled); begins and ends its own
  // renderings: pcp and mip one, pcp_multipass two (signed depths into a float target, then colour).
  void recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color, const vk::Image& depth);

  // Starts building the LOD mesh for the next frame's camera on a worker thread, so it overlaps the
  // GPU's work on this frame; prepare() uses it when the camera matches.
  void prefetch(const Camera& next);

  bool hasFog() const { return fogEnabled_; }
  uint32_t prismCount() const { return prismCount_; }

 private:
  void ensureCapacity(vk::Buffer& buffer, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name);
  std::array<glm::dvec4, 6> planesOf(const Camera& camera) const;

  vk::Context& ctx_;
  TerrainDesc terrain_;
  FogDesc fog_;
  bool fogEnabled_ = false;
  std::unique_ptr<TerrainLod> lod_;
  HeightField heights_;  // the map as read, for measuring the LOD's error
  vk::Image texture_;
  vk::Sampler linear_, nearest_;
  vk::Pipeline terrainPipeline_, fogPipeline_, fogResolvePipeline_;
  vk::Image fogDepth_;  // pcp_multipass: per pixel (sum of signed depths, sum of signs)
  vk::Buffer vertices_, indices_, prismVertices_, prismPlanes_;
  uint32_t indexCount_ = 0;
  uint32_t prismCount_ = 0;
  // Declared after lod_: destroyed (and so waited for) before it.
  std::future<TerrainMesh> pending_;
  glm::dvec3 pendingEye_{0.0};
  std::array<glm::dvec4, 6> pendingPlanes_{};
};

}  // namespace nebel
