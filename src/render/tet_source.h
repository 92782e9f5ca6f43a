// Where a volume's primitives come from each frame: a source lists them in drawing order and counts
// them on the GPU (NEBEL_VOL_COUNT), for the shared raster stage (volume_raster.h) to classify and draw.
// Three kinds, each its own shader variant of the classify and raster passes (glsl/volume_source.glsl):
//   LatticeSource:  the lattice mesh's cells, culled, keyed and radix-sorted on the GPU every frame;
//   LodSource:      the tet hierarchy's cut for this eye, selected on the CPU, in its BSP order;
//   ExplicitSource: tets the caller lists each frame, already in drawing order (preintegrated fog).
#pragma once

#include "core/camera.h"
#include "core/scene.h"
#include "render/gpu_types.h"
#include "render/radix_sort.h"
#include "terrain/fog_tets.h"
#include "volume/lattice_mesh.h"
#include "volume/tet_hierarchy.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <array>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nebel {

// The push descriptors of every volume pass, indexed by the binding numbers of glsl/shared.h
// (NEBEL_VOL_*): the source, the raster stage and the volume fill in their parts.
using VolumeDescriptors = std::array<vk::Descriptor, NEBEL_VOL_BINDINGS>;
// The descriptor types of NEBEL_VOL_0 .. NEBEL_VOL_BINDINGS - 1: the layout of every volume pass.
const vk::BindingTypes& volumeBindingTypes();

enum class TetSourceKind : uint32_t {
  Lattice = NEBEL_SOURCE_LATTICE,
  Lod = NEBEL_SOURCE_LOD,
  Explicit = NEBEL_SOURCE_EXPLICIT,
  Bricks = NEBEL_SOURCE_BRICKS,
};

// What the sources share: the count of this frame's primitives (host-visible: the CPU sources write
// it, the lattice's cull counts into it and the statistics read it after the frame's fence).
class TetSource {
 public:
  explicit TetSource(vk::Context& ctx);
  virtual ~TetSource() = default;
  TetSource(const TetSource&) = delete;
  TetSource& operator=(const TetSource&) = delete;

  virtual TetSourceKind kind() const = 0;
  virtual uint32_t capacity() const = 0;  // primitives one frame may list
  // This frame's CPU work for this camera (the LOD cut), before bind(): it may replace buffers.
  virtual void prepare(const Camera&) {}
  // The source's bindings: NEBEL_VOL_VERTICES, PRIMS, KEYS, IDS (those it has) and COUNT.
  virtual void bind(VolumeDescriptors& d) const = 0;
  // Records the GPU work that lists and counts this frame's primitives; `args` records the indirect
  // arguments once the count is final, inside the source's first timed pass.
  virtual void record(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer, const std::string& prefix,
                      const std::function<void()>& args) = 0;
  virtual size_t gpuBytes() const = 0;

  // Primitives of the last frame (read after its fence).
  uint32_t lastCount() const { return *static_cast<const uint32_t*>(count_.mapped()); }
  // The primitive ids of the last frame in drawing order (tests: the visibility order on the GPU).
  virtual std::vector<uint32_t> readDrawOrder() const = 0;

 protected:
  vk::Context& ctx_;
  vk::Buffer count_;
};

// The lattice mesh on the GPU (vertices relative to the lattice origin, cells as NEBEL_CELL_STRIDE
// uints) and its per-frame passes: cull + keys, then the radix sort (not for PCP: emission adds in any
// order). `cells`: one primitive per lattice cell instead of per tet.
class LatticeSource final : public TetSource {
 public:
  struct Options {
    bool cells = false;        // quality.primitive cells
    bool sorted = true;        // false for pcp: no keys, no sort
    bool centroidKey = false;  // quality.sort_key centroid (a specialization constant of the cull)
    uint32_t maxKey = 0;       // the largest sort key (its bit width is the sort's)
  };
  LatticeSource(vk::Context& ctx, const LatticeMesh& mesh, glm::dvec3 originWorld, const Options& options);

  TetSourceKind kind() const override { return TetSourceKind::Lattice; }
  uint32_t capacity() const override { return capacity_; }
  void bind(VolumeDescriptors& d) const override;
  void record(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer, const std::string& prefix,
              const std::function<void()>& args) override;
  size_t gpuBytes() const override;
  std::vector<uint32_t> readDrawOrder() const override;

  // The mesh vertices (the radiance pass lights them).
  VkBuffer vertices() const { return vertices_.handle(); }

 private:
  uint32_t cellCount_ = 0;
  uint32_t capacity_ = 0;
  Options options_;
  vk::Buffer vertices_, cells_, keys_, ids_;
  std::unique_ptr<RadixSort> sort_;
  const vk::Pipeline* cull_ = nullptr;  // shared (ctx.pipelines())
};

// A per-frame list written by the CPU into a host-visible buffer, grown as needed (one frame in
// flight: the previous frame has completed when the next is prepared).
class HostListSource : public TetSource {
 public:
  HostListSource(vk::Context& ctx, uint32_t capacity, VkDeviceSize bytesPerTet);
  uint32_t capacity() const override { return capacity_; }
  void bind(VolumeDescriptors& d) const override;
  void record(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer, const std::string& prefix,
              const std::function<void()>& args) override;
  size_t gpuBytes() const override { return 0; }  // the list is host memory the frame reads (not counted before)
  std::vector<uint32_t> readDrawOrder() const override;  // 0, 1, ...: the list is the order

 protected:
  // The list holds at least `tets` (grown by half again) and its mapped memory.
  void* ensureList(size_t tets);
  void setCount(uint32_t n) { *static_cast<uint32_t*>(count_.mapped()) = n; }  // read by the args pass after the submit

  uint32_t capacity_ = 0;
  VkDeviceSize bytesPerTet_ = 0;
  vk::Buffer list_;
};

// quality.lod_error > 0: the hierarchy's cut for this eye (tets whose four values are all 0 dropped
// where zero is empty), NEBEL_LOD_STRIDE uints a tet. The mesh is not uploaded: a 512^3 cloud's mesh
// would be ~0.9 GB of device memory for nothing.
class LodSource final : public HostListSource {
 public:
  LodSource(vk::Context& ctx, const LatticeMesh& mesh, double lodErrorPixels, bool zeroIsEmpty);
  TetSourceKind kind() const override { return TetSourceKind::Lod; }
  void prepare(const Camera& camera) override;
  const LodStats& lastStats() const { return lastLod_; }
  uint32_t rootSize() const { return hierarchy_->rootSize(); }

 private:
  glm::dmat4 worldFromLattice_;
  glm::ivec3 vertexDims_;
  double lodError_;
  bool zeroIsEmpty_;
  std::vector<float> dense_;  // the values on the lattice bbox (vertexDims_, x fastest)
  std::unique_ptr<TetHierarchy> hierarchy_;
  std::vector<LodTet> scratch_;
  LodStats lastLod_;
};

// Tets the caller lists each frame in drawing order (setTets), NEBEL_EXPLICIT_STRIDE uints a tet.
class ExplicitSource final : public HostListSource {
 public:
  ExplicitSource(vk::Context& ctx, uint32_t maxTets, std::string label);
  TetSourceKind kind() const override { return TetSourceKind::Explicit; }
  void setTets(std::span<const ExplicitTet> tets);

 private:
  std::string label_;
};

}  // namespace nebel
