// The GPU side of the terrain and its fog layers, drawn from a loaded TerrainData (src/terrain: maps and
// LOD hierarchies): every frame the CPU builds the view-dependent meshes and the fog geometry
// (src/terrain/fog_prisms.h, fog_tets.h), copies them into host-visible buffers, and the passes draw
// the terrain (opaque) and the fog. The ground fog stands on the terrain's own mesh; each extra layer
// (fog.layers, e.g. libMini's sky layer) has its own LOD over its own base height field, whose surface
// is never drawn. Each layer is drawn by its fog method's row of the method table
// (terrain_renderer.cpp): its geometry, its pipeline, where and how it is recorded.
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "terrain/fog_prisms.h"
#include "terrain/sun_horizon.h"
#include "terrain/terrain_data.h"
#include "render/volume_renderer.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <array>
#include <future>
#include <memory>

namespace nebel {

struct FrameStats;

class TerrainRenderer {
 public:
  // `data`: loadTerrain of a scene with this scene's terrain and fog (checked: its fog layers).
  TerrainRenderer(vk::Context& ctx, const SceneDesc& scene, std::shared_ptr<const TerrainData> data, VkFormat colorFormat,
                  VkFormat depthFormat, int width, int height);

  // A new image size: remakes the fog's per-pixel target (the caller has waited for the device).
  void resize(int width, int height);
  // This frame's LOD meshes (the terrain's and each extra fog layer's) and fog geometry, built on the
  // CPU and written to host-visible buffers.
  void prepare(const Camera& camera, FrameStats& stats, bool measureLodError = false);
  // Inside the opaque pass's rendering: the terrain mesh, writing depth.
  // `volumeShadow`, `skyShadow`: the volumes' shadow and sky maps (terrain.frag bindings 3 and 4; Renderer's).
  void recordTerrain(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Descriptor& volumeShadow,
                     const vk::Descriptor& skyShadow);
  // Every fog layer drawn in the `fog` pass (its method's stage is not the volume engine), in scene order,
  // into `color` (depth read-only and sampled); begins and ends its own renderings: consecutive layers
  // of shared-rendering methods (pcp_prisms, mip) share one, each signed-depth layer (pcp,
  // pcp_multipass) takes two (signed depths into a float target, then colour).
  // `front`: only the fog in front of the media box, the fog slices' first (glsl/media_box.glsl; `mip`
  // layers draw nothing there: a maximum mixes with nothing). `area`, where given, limits the drawing to
  // a rectangle of the image (a scissor: the media box's).
  void recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color, const vk::Image& depth,
                 bool front = false, const VkRect2D* area = nullptr);
  // The rest of the fog slices for the volumes (glsl/shared.h NEBEL_FOG_SLICE_TARGETS; a scene with
  // volumes or `preintegrated` layers): inside the caller's rendering of the NEBEL_FOG_MID_SLICES + 1
  // targets of the media box's range, every fog-pass layer but `mip` by its prisms, within `area`.
  void recordFogSlices(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& depth,
                       const VkRect2D& area);
  // Whether recordFogSlices will be called (the fog's heights reach the media box's): else no prisms are
  // written for it.
  void setFogSlicesInside(bool inside) { slicesInside_ = inside; }
  // The volume-engine layers (preintegrated; skipped by recordFog), in scene order, through step 2's
  // volume engine: each prism as 3 tets, back to front; timed as passes "fog args", "fog classify",
  // "fog raster". Returns whether anything was drawn.
  bool recordPreintegratedFog(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                              vk::PassTimer& timer);
  // The same layers with prisms this frame (`all`: every one) and their world bounds (the terrain's
  // extent, the heights their fog can span), for a scene with volumes to draw them in visibility order
  // with those, and for the media box.
  struct EngineLayer {
    VolumeRenderer* volume;
    glm::dvec3 lo, hi;
  };
  std::vector<EngineLayer> engineLayers(bool all = false) const;

  // Starts building the LOD meshes for the next frame's camera on a worker thread, so it overlaps the
  // GPU's work on this frame; prepare() uses them when the camera matches.
  void prefetch(const Camera& next);

  bool hasFog() const { return !layers_.empty(); }
  // The terrain's shadow in the frame's uniforms (terrainShadow*: glsl/shading.glsl sunPastTerrain);
  // untouched (off) without one.
  void shadowUniforms(const Camera& camera, gpu::FrameUniforms& f) const;
  const SunHorizon& horizon() const { return horizon_; }
  const TerrainLod& lod() const { return *data_->lod; }
  bool hasFogPassLayers() const;  // a layer that recordFog draws in the `fog` pass
  // The heights (world y, metres) the fog of the fog pass's layers can reach: none lies outside.
  glm::dvec2 fogPassHeightRange() const;
  uint32_t prismCount() const;  // all layers, last frame

 private:
  // One fog layer: the ground fog (no LOD of its own: its prisms stand on the terrain mesh) or an extra
  // layer with its own LOD over its base height field (never drawn as a surface).
  struct FogLayer {
    FogLayerDesc desc;
    std::string name;
    const TerrainLod* lod = nullptr;  // in data_; null: the ground fog
    double lodRes = 0.0;
    FogMethod drawn = FogMethod::Pcp;  // desc.method, or its row's stand-in with haze
    uint32_t prismCount = 0;           // this frame's
    uint32_t firstVertex = 0, vertexCount = 0;  // this frame's range in its geometry's vertex buffer
    uint32_t sliceFirstVertex = 0, sliceVertexCount = 0;  // its prisms' for the fog slices (none: not drawn there)
    std::unique_ptr<VolumeRenderer> volume;  // volume-engine methods: its prisms' tets
    double thicknessMaxMetres = 0.0;         // the fog map's largest thickness
  };
  struct FrameMeshes {
    TerrainMesh terrain;
    std::vector<TerrainMesh> layers;  // per layer with its own LOD (empty for the ground fog)
  };
  FrameMeshes buildMeshes(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& planes) const;
  void makeFogPipelines(const SceneDesc& scene, VkFormat colorFormat, VkFormat depthFormat, int width, int height);
  void uploadTerrainMesh(const TerrainMesh& mesh, const Camera& camera, FrameStats& stats, bool measureLodError);
  void buildFogGeometry(const FrameMeshes& meshes, const Camera& camera, FrameStats& stats);
  void ensureCapacity(vk::Buffer& buffer, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name);

  vk::Context& ctx_;
  TerrainDesc terrain_;
  std::shared_ptr<const TerrainData> data_;  // the maps and LODs (shared: a viewer may keep it)
  std::vector<FogLayer> layers_;  // empty: no fog
  vk::Image texture_;
  SunHorizon horizon_;       // the terrain's shadow (empty: none)
  vk::Image horizonImage_;   // its texels, RG32F S x S (1 x 1 without)
  vk::Sampler linear_, nearest_;
  vk::Pipeline terrainPipeline_;
  std::vector<vk::Pipeline> fogPipelines_;  // per fog method (the table's order), made when a layer draws it
  // In a scene with volumes or preintegrated layers (slices_), the fog slices': in front of the media box
  // per fog method (the frame's pipelines with NEBEL_FOG_SLICE_FRONT), inside its range recordFogSlices'.
  bool slices_ = false, slicesInside_ = true;
  std::vector<vk::Pipeline> fogFrontPipelines_;
  vk::Pipeline fogSlicesPipeline_;
  vk::Pipeline fogResolvePipeline_;  // signed-depth methods' second pass
  vk::Image fogDepth_;  // signed-depth methods: per pixel (sum of signed depths, sum of signs)
  bool haze_ = false;
  vk::Buffer vertices_, indices_, prismVertices_, prismPlanes_, surfaceVertices_;
  std::vector<glm::vec4> surfaceScratch_;  // this frame's boundary surfaces (xyz camera-relative, w 0)
  std::vector<uint64_t> edgeScratch_;      // appendBoundarySurface's
  std::vector<ExplicitTet> tetScratch_;    // volume-engine layers: this frame's tets of one layer
  uint32_t indexCount_ = 0;
  // Declared after data_ and layers_: destroyed (and so waited for) before them.
  std::future<FrameMeshes> pending_;
  glm::dvec3 pendingEye_{0.0};
  std::array<glm::dvec4, 6> pendingPlanes_{};
};

}  // namespace nebel
