// The GPU side of one volume (step 2's pipeline): mesh, transfer functions and pre-integration table
// uploaded once; per frame cull+keys -> radix sort -> classify -> raster, recorded by record().
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "optics/lighting.h"
#include "optics/preint.h"
#include "render/radix_sort.h"
#include "terrain/fog_tets.h"
#include "volume/lattice_mesh.h"
#include "volume/tet_hierarchy.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nebel {

struct FrameStats;

struct VolumeTargets {
  const vk::Image& color;
  const vk::Image& depth;  // DEPTH_READ_ONLY_OPTIMAL during the volume passes
  VkBuffer frameUniforms;
};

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
  VolumeRenderer(vk::Context& ctx, const VolumeDesc& desc, const LatticeMesh& mesh, const QualityDesc& quality,
                 bool opaqueDepth, const LightingParams* lighting = nullptr, const LatticeMesh* whole = nullptr);

  // A homogeneous medium (pre-integrated): its tets come from setExplicitTets each frame, already in
  // back-to-front order; its passes are timed as "<passPrefix>args", "...classify", "...raster".
  VolumeRenderer(vk::Context& ctx, const HomogeneousMedium& medium, const QualityDesc& quality, bool opaqueDepth,
                 std::string passPrefix);
  // This frame's tets (homogeneous media only), drawn in this order; call before record().
  void setExplicitTets(std::span<const ExplicitTet> tets);

  // Records the volume's passes for this camera (uniforms are written now: one frame in flight).
  void record(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets, vk::PassTimer& timer);
  // Tets that passed culling in the last frame (read after the frame's fence).
  uint32_t lastVisibleTets() const;
  // quality.lod_error > 0: the hierarchy's selection of the last frame (tets emitted, before dropping
  // the all-empty ones) and whether this volume draws the hierarchy at all.
  bool lod() const { return lod_; }
  const LodStats& lastLodStats() const { return lastLod_; }

  // The tet ids of the last frame in drawing order (for tests: the visibility order on the GPU).
  std::vector<uint32_t> readDrawOrder() const;
  const vk::Image& preintTable() const { return table_; }
  // Optics cloud: g (rgb) and the sun's transmittance per mesh vertex, as the radiance pass wrote them
  // (after the first frame; empty before it and for emissive volumes).
  std::vector<glm::vec4> readRadiance() const;
  bool cloud() const { return cloud_; }
  const PreintParams& preintParams() const { return preint_; }

  size_t gpuBytes() const { return gpuBytes_; }
  // What was changed to fit the device (a density grid halved for maxImageDimension3D).
  const std::vector<std::string>& notices() const { return notices_; }
  size_t tetCount() const { return tetCount_; }
  VolumeMethod method() const { return method_; }

 private:
  double distanceFrom(const glm::dvec3& eye) const;  // to the bbox centre (the centroid key's scale)
  // Per-frame buffers, the table and the pipelines for up to `primitives` primitives a frame (both
  // constructors); the transfer functions are uploaded already.
  void setUpPasses(size_t primitives, const TransferRGB& emission, const TransferScalar& absorption, double sMax,
                   double lMaxMetres, const QualityDesc& quality, bool opaqueDepth);
  void buildTable(const TransferRGB& emission, const TransferScalar& absorption, double sMin, double sMax,
                  double lMaxMetres, const QualityDesc& quality);
  // The per-frame tet list holds at least `bytes` (grown by half again; the previous frame is done).
  void ensureLodList(VkDeviceSize bytes, VkDeviceSize bytesPerTet);
  void setUpCloud(const LatticeMesh& mesh, const LatticeMesh& whole, const LightingParams& lighting);
  void recordRadiance(VkCommandBuffer cmd, vk::PassTimer& timer);
  void setUpLod(const LatticeMesh& mesh, const QualityDesc& quality);
  uint32_t selectLod(const Camera& camera);  // this frame's tets into lodTets_; returns their count

  vk::Context& ctx_;
  VolumeMethod method_;
  std::string label_;  // the file, for messages
  std::vector<std::string> notices_;
  size_t tetCount_ = 0;
  uint32_t cellCount_ = 0;
  bool cells_mode_ = false;     // quality.primitive = cells
  uint32_t vertsPerPrim_ = 5;   // fan vertices a primitive: 5 (tet) or 8 (cell)
  uint32_t indicesPerPrim_ = 12;
  uint32_t chunkTets_ = 0;      // primitives per chunk
  uint32_t chunkCount_ = 0;
  uint32_t maxKey_ = 0;
  uint32_t flags_ = 0;
  glm::dmat4 worldFromLattice_{1.0};
  glm::dmat4 latticeFromWorld_{1.0};
  glm::dvec3 originWorld_{0.0};
  glm::ivec3 vertexDims_{0};
  glm::dvec3 boundsCentre_{0.0};
  double boundsRadius_ = 0.0;   // half the bbox diagonal
  bool centroidKey_ = false;    // quality.sort_key centroid
  size_t tableTexelBytes_ = 16; // RGBA32F, or 8 for quality.preint_precision half
  PreintParams preint_;
  double rhoSlopePerTexel_ = 0.0;  // see NEBEL_TABLE_MAX_TEXEL_DEPTH
  size_t gpuBytes_ = 0;
  // Optics cloud.
  bool cloud_ = false;
  bool radianceDone_ = false;
  bool lit_ = false;       // a sun or a sky lights the cloud (else g = 0 and the radiance pass is skipped)
  uint32_t vertexCount_ = 0;
  glm::vec3 albedo_{1.0f};
  double cloudK_ = 0.0;    // rho(f) = k f
  double rhoMax_ = 0.0;    // k x max f: the table's extinction
  double gMax_ = 0.0;      // the table's g axis: [0, gMax]
  // Level of detail (quality.lod_error > 0).
  bool lod_ = false;
  bool explicit_ = false;         // a homogeneous medium: lodTets_ holds ExplicitTet, set by the caller
  std::string passPrefix_;        // prefix of the pass timer's names
  double lodError_ = 0.0;
  std::unique_ptr<TetHierarchy> hierarchy_;
  std::vector<float> dense_;      // the values on the lattice bbox (vertexDims_, x fastest)
  std::vector<LodTet> lodScratch_;
  LodStats lastLod_;
  uint32_t lodCapacity_ = 0;      // tets a frame at most (lodTets_ is 32 bytes a tet)

  vk::Buffer uniforms_;  // VolumeUniforms, host-visible
  vk::Buffer vertices_, cells_, transfer_;
  vk::Buffer keys_, ids_, count_, args_;
  vk::Buffer fans_, fanIndices_;
  std::unique_ptr<RadixSort> sort_;
  vk::Image table_;
  vk::Sampler tableSampler_, depthSampler_;
  vk::Pipeline cull_, argsPipeline_, classify_, raster_;
  vk::Image density_;                 // optics cloud: f on the lattice bbox (the radiance pass's input)
  vk::Sampler densitySampler_;
  vk::Buffer radiance_;               // optics cloud: vec4 per vertex (rgb g, a = sun transmittance)
  vk::Buffer lightingUniforms_;
  vk::Buffer lodTets_;        // per frame, host-visible: 4 packed lattice points + 4 values a tet
  vk::Buffer denseVertices_;  // optics cloud with LOD: a VolumeVertex per lattice point (radiance pass input)
  vk::Pipeline radiancePass_;

 public:
  ~VolumeRenderer();
  VolumeRenderer(const VolumeRenderer&) = delete;
  VolumeRenderer& operator=(const VolumeRenderer&) = delete;
};

}  // namespace nebel
