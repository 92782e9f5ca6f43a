// The raster stage every volume shares, whatever its source (tet_source.h): the args pass turns the
// source's count into indirect arguments, then per chunk of primitives in drawing order the classify
// pass writes their fans (Shirley-Tuchman fans of tets, or cell or brick silhouettes) and one indexed indirect
// draw rasterises them with the method's fragment shader, composited into the colour target.
#pragma once

#include "core/scene.h"
#include "render/tet_source.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <array>
#include <string>

namespace nebel {

struct VolumeTargets {
  const vk::Image& color;
  const vk::Image& depth;  // DEPTH_READ_ONLY_OPTIMAL during the volume passes
  VkBuffer frameUniforms;
  // The fog slices (glsl/shared.h NEBEL_FOG_SLICE_TARGETS: the PCP fog in front of the media box and in
  // the parts of its depth range), sampled (SHADER_READ_ONLY_OPTIMAL): full-size images when the scene
  // mixes fog and volumes, else 1 x 1 black.
  const std::array<vk::Image, NEBEL_FOG_SLICE_TARGETS>& fogSlices;
};

// One row per volume method (kMethods in volume_raster.cpp). Adding a method touches three files: its
// value and name in core/scene.h, its row there, and its integration in glsl/volume_methods/<shader>.glsl
// (glsl/CMakeLists.txt compiles that for every source and primitive; docs/architecture.md).
struct VolumeMethodRow {
  VolumeMethod method;
  const char* shader;  // glsl/volume_methods/<shader>.glsl
  bool table;          // integrates against the pre-integration table
  bool ordered;        // composites back to front (else emission adds in any order: no keys, no sort)
  bool exactSegments;  // every fan carries its tet for the fragment to intersect (else only near-plane ones)
  vk::Blend blend;
};
const VolumeMethodRow& volumeMethodRow(VolumeMethod m);
// VolumeUniforms counts.w for the method (glsl/shared.h NEBEL_METHOD_*).
uint32_t volumeMethodFlags(const VolumeMethodRow& row);

struct VolumeRasterDesc {
  TetSourceKind source = TetSourceKind::Lattice;
  VolumePrimitive primitive = VolumePrimitive::Tets;  // cells: lattice sources only; bricks: the bricks source
  VolumeMethod method = VolumeMethod::Preintegrated;
  uint32_t capacity = 1;    // primitives a frame at most
  bool opaqueDepth = false;  // the scene draws opaque surfaces: fans are depth-tested for early rejection
  bool tableFallback = false;  // the exact fallback where the table cannot resolve a segment
  bool cloud = false;       // optics cloud: emission from the radiance buffer
  bool mixing = false;      // haze or PCP fog to mix with (specialization constant 2)
  float marchStep = 0.0f;   // primitive bricks: quality.brick_step (specialization constant 3)
  std::string label;        // for messages
};

class VolumeRaster {
 public:
  VolumeRaster(vk::Context& ctx, const VolumeRasterDesc& desc);

  void bind(VolumeDescriptors& d) const;  // NEBEL_VOL_FANS and NEBEL_VOL_ARGS
  // The indirect arguments from the count (the source calls it once the count is final).
  void recordArgs(VkCommandBuffer cmd, const VolumeDescriptors& d);
  // Per chunk: classify, then draw. `d` is complete (the source's, this stage's and the volume's).
  // `depthClip`: the planar depth range the segments are clipped to (a depth slice where volumes
  // overlap). Called again in the same frame (the next slice), a volume of one chunk draws the fans it
  // classified already; newFrame() (after the source's passes) makes the next call classify.
  void record(VkCommandBuffer cmd, const VolumeDescriptors& d, const VolumeTargets& targets, vk::PassTimer& timer,
              const std::string& prefix, glm::vec2 depthClip = {0.0f, NEBEL_NO_CLIP});
  void newFrame() { classified_ = drawn_ = false; }
  size_t gpuBytes() const { return fans_.size() + fanIndices_.size(); }

 private:
  void recordClassify(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer, const std::string& prefix,
                      uint32_t chunk);

  vk::Context& ctx_;
  uint32_t vertsPerPrim_ = 5;  // fan vertices a primitive: 5 (tet) or 8 (cell, brick)
  uint32_t indicesPerPrim_ = 12;
  uint32_t chunkTets_ = 0;     // primitives per chunk
  uint32_t chunkCount_ = 0;
  vk::Buffer args_, fans_, fanIndices_;
  const vk::Pipeline* argsPipeline_ = nullptr;  // shared (ctx.pipelines())
  const vk::Pipeline* classify_ = nullptr;
  const vk::Pipeline* raster_ = nullptr;
  bool classified_ = false;  // this frame's fans of the one chunk are in fans_
  bool drawn_ = false;       // a draw of this frame read fans_
};

}  // namespace nebel
