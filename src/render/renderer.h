// The renderer: builds the GPU side of a scene once (set-up), then renders frames as an ordered list of
// passes into float offscreen targets. `nebel render`, `nebel view` and the tests all go through it.
#pragma once

#include "core/camera.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "optics/volume_shadow.h"
#include "render/frame.h"
#include "render/gpu_types.h"
#include "render/preint_table.h"
#include "vk/pipeline.h"
#include "vk/resources.h"
#include "vk/submit.h"
#include "volume/lattice_mesh.h"

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace nebel {

class VolumeRenderer;
class TerrainRenderer;
struct VolumeTargets;
struct MediumPart;
struct TerrainData;

class Renderer {
 public:
  // `meshes`: one per scene.volumes[i] (loadVolumeMesh); uploaded here, not kept. `terrain`:
  // loadTerrain(scene) when the scene has terrain (kept, and may be shared); null: loaded here.
  Renderer(vk::Context& ctx, const SceneDesc& scene, int width, int height, const std::vector<LatticeMesh>& meshes = {},
           std::shared_ptr<const TerrainData> terrain = nullptr);
  ~Renderer();
  // The targets and the table this scene needs at width x height against the device's limits, before
  // anything is allocated: a UserError naming the key (--width/--height, quality.preint_table) and the
  // limit. The constructor and resize call it; commands call it before loading the scene's data.
  static void checkFitsDevice(vk::Context& ctx, const SceneDesc& scene, int width, int height);
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders one frame and waits for it. measureLodError: also measure the terrain LOD's screen error.
  // next: the following frame's camera, if known: its CPU work (the terrain LOD) starts while the GPU
  // renders this one.
  void renderFrame(const CameraDesc& camera, FrameStats& stats, bool measureLodError = false,
                   const CameraDesc* next = nullptr);
  // The colour target of the last frame: linear radiance, A = 1 - transmittance of the media.
  ImageRGBA readback();

  // The last frame's render layers (`nebel render --layers`), each drawn again by the same passes into
  // a target of its own, for the camera of the last renderFrame (its terrain LOD, volume order and
  // uniforms; the colour target keeps the frame):
  // each medium premultiplied over nothing, so that, per channel,
  //   frame = volumes + (1 - volumes.a) (fog + (1 - fog.a) (hazeScatter + (1 - hazeAlpha) surfaces))
  // within float rounding (tests/cli/test_workflows.cpp). A layer the scene has no medium for is empty.
  struct Layers {
    ImageRGBA surfaces;     // sky or background, ground plane, terrain, without haze; A = 1
    ImageRGBA hazeScatter;  // RGB: the haze's in-scattered radiance S (1 - T) in front of the surface
    ImageRGBA hazeAlpha;    // RGB: the haze's 1 - T per channel (its opacity); A: their mean
    ImageRGBA fog;          // the fog layers (premultiplied RGBA: PCP adds light and hides nothing, A = 0)
    ImageRGBA volumes;      // the volumes (premultiplied RGBA)
    ImageRGBA distance;     // R: the distance of the first opaque surface from the eye, metres (sky: 1e10)
    // R: the media's transmittance-weighted distance, sum d_i alpha_i T_i / (1 - T) over the volumes'
    // and preintegrated fog's pieces (the haze and PCP fog, which hide nothing of their own here, aside);
    // 1e10 where they are transparent. A: their opacity 1 - T.
    ImageRGBA mediaDistance;
    // RGB: everything's transmittance per channel, (1 - volumes.a) (1 - fog.a) (1 - hazeAlpha), so
    // frame = the media over nothing + transmittance x surfaces.
    ImageRGBA transmittance;
  };
  Layers renderLayers();
  // A new image size: remakes the colour and depth targets (and the terrain's fog target), nothing
  // else; the next frame is what a Renderer built at this size renders. No readback before it.
  void resize(int width, int height);

  size_t volumeGpuBytes() const;
  // The volumes as drawn: one VolumeRenderer per scene volume, or per slab of one too large for a
  // storage buffer (planSlabs); slabCount(i) says how many the scene's volume i became.
  size_t volumeCount() const { return volumes_.size(); }
  // Whether view-dependent random walks (quality.walks with a phase) are redone when the eye has moved
  // (the default; the viewer turns it off while the camera moves: RadiancePass::setFollowEye).
  void setLightingFollowsEye(bool on);
  const VolumeRenderer& volume(size_t i) const { return *volumes_[i]; }
  size_t slabCount(size_t sceneVolume) const;
  // What the renderer changed to fit the device (slabs, clamped tables or images), one line each, for
  // the user to see (nebel render prints them unless --quiet).
  const std::vector<std::string>& notices() const { return notices_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const vk::Image& colorTarget() const { return color_; }
  // The volumes' shadow (optics/volume_shadow.h): its maps (empty: none) and the CPU milliseconds their
  // build took at construction.
  const VolumeShadows& volumeShadows() const { return volumeShadows_; }
  double volumeShadowMs() const { return volumeShadowMs_; }
  const SkyShadows& skyShadows() const { return skyShadows_; }
  const SkyVisibilityGrid& skyVisibility() const { return skyVisibility_; }
  double skyShadowMs() const { return skyShadowMs_; }

 private:
  void recordFrame(VkCommandBuffer cmd, const Camera& camera, FrameStats& stats);
  void opaquePass(VkCommandBuffer cmd, const Camera& camera, FrameStats& stats, const vk::Image& target,
                  const glm::vec4& clear);
  void mediaBarrier(VkCommandBuffer cmd);
  // `preintegrated`: the preintegrated fog layers too (else the volume passes draw them: fogLayers).
  void fogPass(VkCommandBuffer cmd, const Camera& camera, const vk::Image& target, bool additive = true,
               bool preintegrated = true);
  void volumePasses(VkCommandBuffer cmd, const Camera& camera, const vk::Image& target, FrameStats* stats = nullptr,
                    bool fogLayers = false);
  gpu::FrameUniforms uniformsFor(const Camera& camera) const;  // frameUniforms and the media box
  void fogSlicesPass(VkCommandBuffer cmd, const Camera& camera);
  VkRect2D mediaBoxRect(const Camera& camera) const;  // the pixels the media box may cover
  VkRect2D boxRect(const Camera& camera, const glm::dvec3& lo, const glm::dvec3& hi) const;  // a box's
  // Volumes (and fog layers) whose boxes intersect where a ray meets both, drawn interleaved.
  void overlappingMedia(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                        const std::vector<const MediumPart*>& parts, FrameStats* stats);
  ImageRGBA readTarget(const vk::Image& target);

  vk::Context& ctx_;
  SceneDesc scene_;
  int width_, height_;
  vk::Image color_;
  vk::Image depth_;
  vk::Buffer frameUniforms_;  // host-visible, one frame in flight
  vk::Buffer groundVertices_;
  vk::Pipeline skyPipeline_;
  vk::Pipeline opaquePipeline_;
  PreintTableCache tables_;  // shared by the volumes whose tables are alike
  std::vector<std::unique_ptr<VolumeRenderer>> volumes_;
  struct DrawnVolume {
    size_t sceneVolume = 0;     // its index in scene.volumes
    LatticeSlab slab;           // its cell layers (all of them when the volume was not split)
    glm::dmat4 latticeFromWorld{1.0};
    glm::dvec3 lo{0.0}, hi{0.0};  // the scene volume's world bounds
  };
  std::vector<DrawnVolume> drawn_;  // parallel to volumes_
  std::vector<std::string> notices_;
  VolumeShadows volumeShadows_;
  double volumeShadowMs_ = 0.0;
  vk::Image volumeShadowImage_;  // the maps' slices stacked along z (a 1x1x1 stand-in without)
  vk::Sampler volumeShadowSampler_;
  SkyShadows skyShadows_;             // the volumes' occlusion of the sky (the clouds read its maps)
  SkyVisibilityGrid skyVisibility_;   // and the surfaces' visibility of the sky past them
  double skyShadowMs_ = 0.0;
  vk::Image skyVisibilityImage_;      // skyVisibility_'s texels (a 1x1 stand-in without)
  std::unique_ptr<TerrainRenderer> terrain_;
  vk::PassTimer timer_;
  vk::Submitter submitter_;  // the frame's command buffer and fence
  bool colorWritten_ = false;
  CameraDesc lastCamera_;
  vk::Image layerTarget_;  // renderLayers' target, made on its first call
  // Fog and volumes in one scene (fogMix_): the world bounds of the volumes (the media box) and the fog
  // in depth slices of each ray, in front of it and in the parts of its depth range (glsl/media_box.glsl),
  // which the volume pieces give back where they would hide it. Otherwise 1 x 1 black images.
  bool fogMix_ = false;
  glm::dvec3 mediaLo_{0.0}, mediaHi_{0.0};
  bool fogInMediaBox_ = false;  // the fog's heights reach into the box: the parts of its range are drawn
  std::array<vk::Image, NEBEL_FOG_SLICE_TARGETS> fogSlices_;
  void makeFogSliceTargets(int width, int height);
  bool fogSlicesReady_ = false;  // the 1 x 1 images cleared and readable
};

}  // namespace nebel
