// The renderer: builds the GPU side of a scene once (set-up), then renders frames as an ordered list of
// passes into float offscreen targets. `nebel render`, `nebel view` and the tests all go through it.
#pragma once

#include "core/camera.h"
#include "core/image_io.h"
#include "core/scene.h"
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

struct FrameStats {
  std::vector<std::pair<std::string, double>> passMs;  // GPU milliseconds per pass, in frame order
  uint64_t tets = 0;       // tetrahedra drawn this frame
  uint64_t prisms = 0;     // fog prisms drawn this frame, all layers
  // Per fog layer in scene order ("ground" for the ground fog, then fog.layers by name): its prisms.
  std::vector<std::pair<std::string, uint64_t>> fogLayerPrisms;
  uint64_t triangles = 0;  // opaque triangles drawn this frame
  // Terrain LOD against the full-resolution map, in pixels (measured only when asked: it is costly).
  bool lodErrorMeasured = false;
  double lodErrorMaxPixels = 0.0, lodErrorMeanPixels = 0.0;
};

// Colour target: RGBA32F. RGBA16F would halve bandwidth, but back-to-front compositing of hundreds
// of cells per pixel accumulates one rounding of 2^-11 per blend, and its transmittance (1 - A) loses
// everything below 4.9e-4 (docs/architecture.md); 32-bit floats keep both far below 1/255.
inline constexpr VkFormat kColorFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
inline constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;  // reversed Z

class Renderer {
 public:
  // `meshes`: one per scene.volumes[i] (loadVolumeMesh); uploaded here, not kept.
  Renderer(vk::Context& ctx, const SceneDesc& scene, int width, int height, const std::vector<LatticeMesh>& meshes = {});
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders one frame and waits for it. measureLodError: also measure the terrain LOD's screen error.
  // next: the following frame's camera, if known: its CPU work (the terrain LOD) starts while the GPU
  // renders this one.
  void renderFrame(const CameraDesc& camera, FrameStats& stats, bool measureLodError = false,
                   const CameraDesc* next = nullptr);
  // The colour target of the last frame: linear radiance, A = 1 - transmittance of the media.
  ImageRGBA readback();
  // A new image size: remakes the colour and depth targets (and the terrain's fog target), nothing
  // else; the next frame is what a Renderer built at this size renders. No readback before it.
  void resize(int width, int height);

  size_t volumeGpuBytes() const;
  // The volumes as drawn: one VolumeRenderer per scene volume, or per slab of one too large for a
  // storage buffer (planSlabs); slabCount(i) says how many the scene's volume i became.
  size_t volumeCount() const { return volumes_.size(); }
  const VolumeRenderer& volume(size_t i) const { return *volumes_[i]; }
  size_t slabCount(size_t sceneVolume) const;
  // What the renderer changed to fit the device (slabs, clamped tables or images), one line each, for
  // the user to see (nebel render prints them unless --quiet).
  const std::vector<std::string>& notices() const { return notices_; }
  int width() const { return width_; }
  int height() const { return height_; }
  const vk::Image& colorTarget() const { return color_; }

 private:
  void recordFrame(VkCommandBuffer cmd, const Camera& camera, FrameStats& stats);
  void opaquePass(VkCommandBuffer cmd, const Camera& camera, FrameStats& stats);
  void mediaBarrier(VkCommandBuffer cmd);
  void fogPass(VkCommandBuffer cmd, const Camera& camera);
  void volumePasses(VkCommandBuffer cmd, const Camera& camera);

  vk::Context& ctx_;
  SceneDesc scene_;
  int width_, height_;
  vk::Image color_;
  vk::Image depth_;
  vk::Buffer frameUniforms_;  // host-visible, one frame in flight
  vk::Buffer groundVertices_;
  vk::Pipeline skyPipeline_;
  vk::Pipeline opaquePipeline_;
  std::vector<std::unique_ptr<VolumeRenderer>> volumes_;
  struct DrawnVolume {
    size_t sceneVolume = 0;     // its index in scene.volumes
    glm::dvec3 centre{0.0};     // the scene volume's bounds centre: volumes are drawn farthest first
    LatticeSlab slab;           // its cell layers (all of them when the volume was not split)
    glm::dmat4 latticeFromWorld{1.0};
  };
  std::vector<DrawnVolume> drawn_;  // parallel to volumes_
  std::vector<std::string> notices_;
  std::unique_ptr<TerrainRenderer> terrain_;
  vk::PassTimer timer_;
  vk::Submitter submitter_;  // the frame's command buffer and fence
  bool colorWritten_ = false;
};

}  // namespace nebel
