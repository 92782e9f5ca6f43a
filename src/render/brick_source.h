// Primitive "bricks": a volume drawn as bricks of lattice cells (quality.brick_size^3), one silhouette
// each, whose fragments walk the pixel's ray through the brick's cells, cut each at its Kuhn planes and
// integrate every tet's piece exactly as the `cells` primitive does (glsl/volume_raster.glsl), front to
// back in registers, stopping where the brick is opaque, and blend once. The rasteriser is paid once
// per pixel per brick instead of once per tet or cell.
//
// The values live in a 3D image (NEBEL_VOL_GRID), the full-resolution lattice and, with
// quality.brick_lod > 0, the coarser levels of a mip chain (full-weighting restriction: each coarser
// point the [1 2 1]^3 / 64 average of the finer points around it) stacked along z, each brick of a
// coarser level with its interpolation error (the largest difference of its field from the full
// resolution's values, relative to the volume's largest value). Each frame the CPU walks an octree over
// the bricks (a level-L brick covers 2^3 bricks of level L - 1) from its root: empty nodes (no mesh
// cell below them) and nodes outside the frustum are skipped; a node is drawn at its level when its
// error times its cells' projected size at its nearest point is at most quality.brick_lod pixels (as
// quality.lod_error weighs the tet hierarchy's; level 0 always qualifies), else its children are
// visited, farthest first. A smooth or distant cloud is drawn coarse, a detailed near one fine. The
// children of a node are separated by its three mid planes, so visiting them in the order far ^ n
// (n = 0..7) is a back-to-front order for any eye: the list is in exact visibility order, and bricks
// only meet on a ray in that order. A brick's box is the bounding box of its non-empty cells, inside its
// octree cell.
#pragma once

#include "render/tet_source.h"

#include <cstdint>
#include <string>
#include <vector>

namespace nebel {

class BrickSource final : public HostListSource {
 public:
  BrickSource(vk::Context& ctx, const LatticeMesh& mesh, int brickSize, double lodPixels, std::string label);
  TetSourceKind kind() const override { return TetSourceKind::Bricks; }
  void prepare(const Camera& camera) override;
  void bind(VolumeDescriptors& d) const override;
  size_t gpuBytes() const override { return grid_.handle() ? gridBytes_ : 0; }

  // Tets the last frame's bricks stand for: 6 a non-empty cell at its level.
  uint32_t lastTets() const { return lastTets_; }
  // The levels the image holds (1: the full-resolution field only) and the last frame's bricks per level.
  int imageLevels() const { return imageLevels_; }
  const std::vector<uint32_t>& lastBricksPerLevel() const { return lastPerLevel_; }

 private:
  struct Box {  // a brick's non-empty cells, relative to its first cell; cells == 0: empty
    uint8_t lo[3], hi[3];
    uint32_t cells = 0;
    float error = 0.0f;  // levels above 0: the field's largest difference from the full resolution, / max value
  };
  struct Level {
    glm::ivec3 cells{0};   // cells of this level along each axis
    glm::ivec3 bricks{0};  // bricks of this level along each axis
    int zOffset = 0;       // its first z in the grid image (levels below imageLevels_)
    std::vector<Box> boxes;
    const Box& box(glm::ivec3 b) const { return boxes[size_t(b.x) + size_t(bricks.x) * (size_t(b.y) + size_t(bricks.y) * size_t(b.z))]; }
  };
  struct View;
  void measureLevelError(int level, const std::vector<float>& finer, glm::ivec3 finerDims, const std::vector<float>& coarse,
                         glm::ivec3 coarseDims, double valueScale);
  void visit(const View& view, int level, glm::ivec3 brick, uint32_t*& out, uint32_t& n);

  std::string label_;
  int brickSize_ = 8;
  double lodPixels_ = 0.0;
  glm::dmat4 worldFromLattice_{1.0};
  double cellMetres_ = 0.0;  // the longest cell edge, world metres
  std::vector<Level> levels_;  // 0 .. the root's (one brick); levels from imageLevels_ up are never drawn
  int imageLevels_ = 1;
  vk::Image grid_;
  vk::Sampler sampler_;
  size_t gridBytes_ = 0;
  uint32_t lastTets_ = 0;
  std::vector<uint32_t> lastPerLevel_;
};

}  // namespace nebel
