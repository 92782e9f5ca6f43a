// The GPU side of the terrain and its fog layers: the maps are loaded and the LOD hierarchies are built
// once; every frame the CPU builds the view-dependent meshes and the fog prisms (Röttger's PCP: a prism
// on every LOD triangle with fog), uploads them, and the passes draw the terrain (opaque) and the fog.
// The ground fog stands on the terrain's own mesh; each extra layer (fog.layers, e.g. libMini's sky
// layer) has its own LOD over its own base height field, whose surface is never drawn. A preintegrated
// layer's prisms go to its own VolumeRenderer as tets (src/terrain/fog_tets.h).
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "terrain/heightmap.h"
#include "terrain/terrain_lod.h"
#include "render/volume_renderer.h"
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

  // A new image size: remakes the fog's per-pixel target (the caller has waited for the device).
  void resize(int width, int height);
  // This frame's LOD meshes (the terrain's and each extra fog layer's) and prisms, built on the CPU and
  // written to host-visible buffers.
  void prepare(const Camera& camera, FrameStats& stats, bool measureLodError = false);
  // Inside the opaque pass's rendering: the terrain mesh, writing depth.
  void recordTerrain(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms);
  // Every fog layer but the preintegrated ones, in scene order, each by its own method into `color` (depth read-only and
  // sampled); begins and ends its own renderings: pcp and mip layers share one, each pcp_multipass
  // layer takes two (signed depths into a float target, then colour).
  void recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color, const vk::Image& depth);
  // The preintegrated layers (skipped by recordFog), in scene order, through step 2's volume engine:
  // each prism as 3 tets, back to front; timed as passes "fog args", "fog classify", "fog raster".
  // Returns whether anything was drawn.
  bool recordPreintegratedFog(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                              vk::PassTimer& timer);

  // Starts building the LOD meshes for the next frame's camera on a worker thread, so it overlaps the
  // GPU's work on this frame; prepare() uses them when the camera matches.
  void prefetch(const Camera& next);

  bool hasFog() const { return !layers_.empty(); }
  bool hasFogPassLayers() const;  // a layer that recordFog draws in the `fog` pass (any method but preintegrated)
  uint32_t prismCount() const;  // all layers, last frame

 private:
  // One fog layer: the ground fog (no LOD of its own: its prisms stand on the terrain mesh) or an extra
  // layer with its own LOD over its base height field (never drawn as a surface).
  struct FogLayer {
    FogLayerDesc desc;
    std::string name;
    std::unique_ptr<TerrainLod> lod;  // null: the ground fog
    double lodRes = 0.0;
    FogMethod drawn = FogMethod::Pcp;  // desc.method, except pcp with haze: pcp_prisms (it attenuates per segment)
    uint32_t firstPrism = 0, prismCount = 0;  // this frame's range in the prism buffers (pcp: prisms counted only)
    uint32_t firstSurfaceVertex = 0, surfaceVertexCount = 0;  // pcp: this frame's range in surfaceVertices_
    std::unique_ptr<VolumeRenderer> volume;  // preintegrated: its prisms' tets, drawn by the volume engine
    double thicknessMaxMetres = 0.0;         // the fog map's largest thickness
  };
  struct FrameMeshes {
    TerrainMesh terrain;
    std::vector<TerrainMesh> layers;  // per layer with its own LOD (empty for the ground fog)
  };
  FrameMeshes buildMeshes(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& planes) const;
  // Prisms on every triangle of `mesh` with fog at a corner, from index `first`; returns their count.
  uint32_t writePrisms(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, uint32_t first);
  // Method pcp: the boundary of the union of those prisms (tops, bottoms, the walls no two prisms
  // share) appended to surfaceScratch_ as triangles, each facing outward; returns the prisms' count.
  uint32_t appendSurfaces(const TerrainMesh& mesh, const glm::dvec3& rel, double displace);
  struct FogTargets {
    const vk::Descriptor& frame;        // the frame's uniforms
    const vk::Descriptor& opaqueDepth;  // the depth target, sampled
    const vk::Image& color;
    const vk::Image& depth;             // DEPTH_READ_ONLY_OPTIMAL
  };
  // Signed depths of `vertexCount` faces from `firstVertex` of `vertices` into fogDepth_, then colour +=
  // emission x the path length (pcp and pcp_multipass).
  void recordAccumulateResolve(vk::Context& ctx, VkCommandBuffer cmd, const FogTargets& targets, VkBuffer vertices,
                               uint32_t firstVertex, uint32_t vertexCount, const glm::vec3& emission);
  void ensureCapacity(vk::Buffer& buffer, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name);
  std::array<glm::dvec4, 6> planesOf(const Camera& camera) const;

  vk::Context& ctx_;
  TerrainDesc terrain_;
  std::vector<FogLayer> layers_;  // empty: no fog
  std::unique_ptr<TerrainLod> lod_;
  HeightField heights_;  // the map as read, for measuring the LOD's error
  vk::Image texture_;
  vk::Sampler linear_, nearest_;
  vk::Pipeline terrainPipeline_, fogPcpPipeline_, fogMipPipeline_, fogDepthPipeline_, fogResolvePipeline_;
  vk::Image fogDepth_;  // pcp, pcp_multipass: per pixel (sum of signed depths, sum of signs)
  bool haze_ = false;
  vk::Buffer vertices_, indices_, prismVertices_, prismPlanes_, surfaceVertices_;
  std::vector<glm::vec4> surfaceScratch_;  // this frame's pcp surfaces (xyz camera-relative, w thickness)
  std::vector<uint64_t> edgeScratch_;      // appendSurfaces: the fogged triangles' edges, sorted
  std::vector<ExplicitTet> tetScratch_;    // preintegrated: this frame's tets of one layer (fogTetsBackToFront)
  uint32_t indexCount_ = 0;
  // Declared after lod_ and layers_: destroyed (and so waited for) before them.
  std::future<FrameMeshes> pending_;
  glm::dvec3 pendingEye_{0.0};
  std::array<glm::dvec4, 6> pendingPlanes_{};
};

}  // namespace nebel
