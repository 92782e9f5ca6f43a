// One volume on the GPU, composed along the data flow: a tet source (tet_source.h: the lattice's GPU
// cull + sort, the LOD's CPU cut, or an explicit list), the pre-integration table (preint_table.h), the
// radiance pass of a lit cloud (radiance_pass.h) and the raster stage every volume shares
// (volume_raster.h). record() is the volume's part of the frame.
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "optics/lighting.h"
#include "optics/preint.h"
#include "render/brick_source.h"
#include "render/preint_table.h"
#include "render/radiance_pass.h"
#include "render/tet_source.h"
#include "render/volume_raster.h"
#include "terrain/fog_tets.h"
#include "volume/lattice_mesh.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nebel {

// A homogeneous medium drawn from explicit tets given per frame (preintegrated fog: its prisms split
// into tets on the CPU, in drawing order): constant emission and absorption, no lattice mesh.
struct HomogeneousMedium {
  glm::vec3 emission{0.0f};       // radiance per metre
  float absorption = 0.0f;        // extinction per metre
  double longestSegmentMetres = 0.0;  // a bound on any ray segment in one tet (the table's l axis)
  uint32_t maxTets = 0;           // the most tets one frame may have
  std::string label;              // for messages
};

class VolumeRenderer {
 public:
  // `opaqueDepth`: the scene draws opaque surfaces, so fans are depth-tested for early rejection.
  // `lighting`: required for desc.optics == Cloud (the radiance pass's sun, sky, k and albedo).
  // `whole`: when `mesh` is one slab of a volume too large for one storage buffer (planSlabs), the
  // volume's whole mesh: a cloud is lit by all of it and every slab gets the same table.
  // `tables`: the scene's shared tables (none: this volume builds its own).
  // `mixing`: the scene has haze or PCP fog for the volume to mix with (glsl/volume_raster.glsl
  // mixedPiece); off, the fragment shaders compile it out (specialization constant 2).
  VolumeRenderer(vk::Context& ctx, const VolumeDesc& desc, const LatticeMesh& mesh, const QualityDesc& quality,
                 bool opaqueDepth, const LightingParams* lighting = nullptr, const LatticeMesh* whole = nullptr,
                 PreintTableCache* tables = nullptr, bool mixing = false);

  // A homogeneous medium (pre-integrated): its tets come from setExplicitTets each frame, already in
  // back-to-front order; its passes are timed as "<passPrefix>args", "...classify", "...raster".
  VolumeRenderer(vk::Context& ctx, const HomogeneousMedium& medium, const QualityDesc& quality, bool opaqueDepth,
                 std::string passPrefix, bool mixing = false);
  ~VolumeRenderer();
  VolumeRenderer(const VolumeRenderer&) = delete;
  VolumeRenderer& operator=(const VolumeRenderer&) = delete;

  // This frame's tets (homogeneous media only), drawn in this order; call before record().
  void setExplicitTets(std::span<const ExplicitTet> tets);

  // Records the volume's passes for this camera (uniforms are written now: one frame in flight):
  // prepare() then draw() of the whole ray.
  void record(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets, vk::PassTimer& timer);
  // The frame's passes before the raster (radiance, source, arguments), then draws of its primitives with
  // their segments clipped to a planar depth range, as often as the frame needs (the depth slices
  // where volumes overlap: Renderer::volumePasses).
  void prepare(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets, vk::PassTimer& timer);
  void draw(VkCommandBuffer cmd, const VolumeTargets& targets, vk::PassTimer& timer,
            glm::vec2 depthClip = {0.0f, NEBEL_NO_CLIP});
  // Tets drawn in the last frame (read after the frame's fence): a cell stands for its 6 tets.
  uint32_t lastVisibleTets() const;
  // quality.lod_error > 0: whether this volume draws the hierarchy, and its selection of the last
  // frame (tets emitted, before dropping the all-empty ones).
  bool lod() const { return lod_ != nullptr; }
  const LodStats& lastLodStats() const;

  // The tet ids of the last frame in drawing order (for tests: the visibility order on the GPU).
  std::vector<uint32_t> readDrawOrder() const { return source_->readDrawOrder(); }
  // The pre-integration table (a null image without one); volumes alike share one.
  const vk::Image& preintTable() const;
  // Optics cloud: g (rgb) and the sun's transmittance per mesh vertex, as the radiance pass wrote them
  // (after the first frame; empty before it and for emissive volumes).
  std::vector<glm::vec4> readRadiance() const;
  // The accurate lighting's walks (quality.walks): counts and time; zero for other volumes.
  WalkStats walkStats() const;
  void setLightingFollowsEye(bool on) {
    if (radiance_) radiance_->setFollowEye(on);
  }
  bool cloud() const { return radiance_ != nullptr; }
  const PreintParams& preintParams() const;

  size_t gpuBytes() const { return gpuBytes_; }
  // What was changed to fit the device (a density grid halved for maxImageDimension3D).
  const std::vector<std::string>& notices() const { return notices_; }
  size_t tetCount() const { return tetCount_; }
  VolumeMethod method() const { return method_; }

 private:
  PhaseDesc phase_;  // optics cloud: applied per pixel by the raster (volumeUniforms.phase)
  // The table (method preintegrated), the raster stage and the byte count, once the source is made.
  void setUpStages(const TransferRGB& emission, const TransferScalar& absorption, double sMax, double lMaxMetres,
                   const QualityDesc& quality, bool opaqueDepth, VolumePrimitive primitive, PreintTableCache* tables);
  // UserError naming the volume and quality.preint_precision when a half table cannot hold its radiance.
  void checkFitsHalf(const TransferRGB& emission, const TransferScalar& absorption, double lMaxMetres) const;
  void writeUniforms(const Camera& camera);

  vk::Context& ctx_;
  VolumeMethod method_;
  std::string label_;       // the file, for messages
  bool mixing_ = false;  // haze or fog to mix with (the constructors' `mixing`)
  std::string passPrefix_;  // prefix of the pass timer's names
  std::vector<std::string> notices_;
  size_t tetCount_ = 0;
  uint32_t cellCount_ = 0;
  VolumePrimitive primitive_ = VolumePrimitive::Tets;  // what the raster stage draws (LOD: tets)
  uint32_t maxKey_ = 0;
  uint32_t flags_ = 0;       // VolumeUniforms counts.z
  float fanUnit_ = 1.0f;     // VolumeUniforms tableLimits.w: the fans carry s / fanUnit_
  glm::dmat4 worldFromLattice_{1.0};
  glm::dmat4 latticeFromWorld_{1.0};
  glm::dvec3 originWorld_{0.0};
  glm::ivec3 vertexDims_{0};
  // quality.sort_key centroid: key steps over the farthest distance any point of the volume can have.
  bool centroidKey_ = false;
  glm::dvec3 boundsCentre_{0.0};
  double boundsRadius_ = 0.0;  // half the bbox diagonal
  size_t gpuBytes_ = 0;

  std::unique_ptr<TetSource> source_;
  LodSource* lod_ = nullptr;            // source_ when it is the LOD's
  ExplicitSource* explicit_ = nullptr;  // source_ when it is an explicit list
  LatticeSource* lattice_ = nullptr;    // source_ when it is the lattice
  BrickSource* bricks_ = nullptr;       // source_ when it is the bricks
  std::unique_ptr<RadiancePass> radiance_;  // optics cloud
  std::shared_ptr<const PreintTable> table_;  // method preintegrated (shared with like volumes)
  std::unique_ptr<VolumeRaster> raster_;
  vk::Image radianceGrid_;  // bricks of a lit cloud: the radiance buffer as a 3D image (NEBEL_VOL_RADIANCE_GRID)
  bool radianceGridCopied_ = false;
  VolumeDescriptors descriptors_{};  // this frame's (prepare)
  vk::Buffer uniforms_;  // VolumeUniforms, host-visible
  vk::Buffer transfer_;
  vk::Sampler tableSampler_, depthSampler_;
};

}  // namespace nebel
