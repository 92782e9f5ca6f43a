// The `radiance` pass of an optics-cloud volume (docs/lighting.md): g and the sun's transmittance at
// every vertex the raster stage reads (mesh vertices, or with LOD every lattice point), computed on the
// GPU once, in the first frame (the sun and the cloud do not move), from a density image of the whole
// volume (so the slabs of a split volume are lit by all of it).
#pragma once

#include "optics/lighting.h"
#include "optics/walks.h"
#include "render/walk_pass.h"
#include "volume/lattice_mesh.h"
#include "vk/pipeline.h"
#include "vk/resources.h"

#include <memory>
#include <string>
#include <vector>

namespace nebel {

class RadiancePass {
 public:
  // `mesh`: what this volume draws (a slab, or all of `whole`); `latticePoints`: g at every lattice
  // point of the grid (the LOD's tets and the bricks have lattice points for vertices) instead of at the
  // mesh vertices.
  RadiancePass(vk::Context& ctx, const LatticeMesh& mesh, const LatticeMesh& whole, const LightingParams& lighting,
               bool latticePoints, glm::dvec3 originWorld, const std::string& label);

  // Records the pass (once: later calls record nothing, except with view-dependent walks once the eye
  // has moved: the walks are redone for it and the pass runs again). `meshVertices`: the lattice source's
  // vertex buffer, the positions lit unless latticePoints. True when it recorded the pass (g changes).
  bool record(VkCommandBuffer cmd, vk::PassTimer& timer, VkBuffer meshVertices, const glm::dvec3& eye);
  VkBuffer radiance() const { return radiance_.handle(); }
  // latticePoints: the grid the radiance buffer covers (x fastest), else 0.
  glm::ivec3 latticeDims() const { return latticeDims_; }
  // g (rgb) and the sun's transmittance per vertex, as the pass wrote them (empty before the first frame).
  std::vector<glm::vec4> read() const;

  double rhoMax() const { return rhoMax_; }  // k x max f: the table's extinction
  double gMax() const { return gMax_; }      // the table's g axis: [0, gMax]
  double extinctionPerDensity() const { return cloudK_; }
  glm::vec3 albedo() const { return albedo_; }
  size_t gpuBytes() const;
  const std::vector<std::string>& notices() const { return notices_; }
  // The accurate setting (LightingParams::walkPaths): the walks' counts and time (zero without them).
  const WalkStats& walkStats() const { return walkStats_; }
  // View-dependent walks: whether record redoes them when the eye has moved (default on).
  void setFollowEye(bool on) { followEye_ = on; }

 private:
  vk::Context& ctx_;
  bool done_ = false;
  bool lit_ = false;  // a sun or a sky lights the cloud (else g = 0 and the pass is a clear)
  bool latticePoints_ = false;
  uint32_t vertexCount_ = 0;
  glm::ivec3 latticeDims_{0};
  size_t densityBytes_ = 0;  // the full-resolution density grid, as counted before (4 bytes a lattice point)
  glm::vec3 albedo_{1.0f};
  double cloudK_ = 0.0;  // rho(f) = k f
  double rhoMax_ = 0.0;
  double gMax_ = 0.0;
  std::vector<std::string> notices_;
  // The accurate setting's walks (walkParams_.walkPaths > 0): binding 5 per vertex.
  std::vector<glm::vec4> walkSourceOf(const DensityGrid& grid);  // CPU walks, per pass vertex, clamped to walkLimit_
  void runGpuWalks(float limit);   // GPU walks (walkPass_) into walkSource_, clamped to limit (0: none)
  void addWalkStats(const WalkStats& stats, bool clamped);
  WalkStats walkStats_;            // summed over the runs
  LightingParams walkParams_;
  WalkSetup walkSetup_;            // the CPU walks' points and sun depths (kept for their re-walks)
  std::unique_ptr<WalkPass> walkPass_;  // walk_device "gpu"
  std::vector<size_t> walkIndex_;  // pass vertex -> lattice point (empty: latticePoints, the identity)
  float walkLimit_ = 0.0f;         // J_ms at most this (the table's g axis holds it)
  bool walkClampNoticed_ = false, walkTruncationNoticed_ = false;
  bool followEye_ = true;
  bool walksFollowEye_ = false;    // view-dependent walks (redone as the eye moves)
  DensityGrid walkGrid_;           // the CPU's view-dependent walks: the grid they are redone on (else empty)
  glm::dvec3 walkedEye_{0.0}, walkBoxLo_{0.0}, walkBoxHi_{0.0};
  vk::Image density_;       // f on the lattice bbox (halved until it fits maxImageDimension3D)
  vk::Sampler densitySampler_;
  vk::Buffer radiance_;     // vec4 per vertex (rgb g, a = sun transmittance)
  vk::Buffer lightingUniforms_;
  vk::Buffer denseVertices_;  // latticePoints: a VolumeVertex per lattice point (the pass's input)
  vk::Buffer outside_;        // sunDepthOutside per vertex: the terrain's shadow, the other volumes' depth
  vk::Buffer walkSource_;     // the walks' J_ms per vertex (vec4; a stand-in without walks)
  const vk::Pipeline* pipeline_ = nullptr;  // shared (ctx.pipelines())
};

}  // namespace nebel
