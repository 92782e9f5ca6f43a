// Primitive bricks (brick_source.h): the value image with its mip chain, the bricks' boxes per level,
// and the per-frame octree walk that lists the bricks in view, back to front, each at its level.
#include "render/brick_source.h"

#include "core/error.h"
#include "optics/lighting.h"
#include "volume/kuhn.h"

#include <algorithm>
#include <cmath>

namespace nebel {
namespace {

// The most levels the image holds, the full resolution (level 0) included: a level-6 cell spans 64
// lattice cells, coarse enough for a cloud a few pixels across.
constexpr int kMaxImageLevels = 7;

size_t indexOf(glm::ivec3 p, glm::ivec3 dims) {
  return size_t(p.x) + size_t(dims.x) * (size_t(p.y) + size_t(dims.y) * size_t(p.z));
}

// One full-weighting step along `axis`: dst[p] = (src[2p - 1] + 2 src[2p] + src[2p + 1]) / 4, zero
// beyond the source (the field is zero outside its lattice box).
std::vector<float> restrictAxis(const std::vector<float>& src, glm::ivec3 srcDims, int axis, int dstLen, glm::ivec3& dstDims) {
  dstDims = srcDims;
  dstDims[axis] = dstLen;
  std::vector<float> dst(size_t(dstDims.x) * size_t(dstDims.y) * size_t(dstDims.z));
  for (int z = 0; z < dstDims.z; ++z)
    for (int y = 0; y < dstDims.y; ++y)
      for (int x = 0; x < dstDims.x; ++x) {
        glm::ivec3 p(x, y, z);
        double sum = 0.0;
        for (int o = -1; o <= 1; ++o) {
          glm::ivec3 q = p;
          q[axis] = 2 * p[axis] + o;
          if (q[axis] < 0 || q[axis] >= srcDims[axis]) continue;
          sum += (o == 0 ? 0.5 : 0.25) * double(src[indexOf(q, srcDims)]);
        }
        dst[indexOf(p, dstDims)] = float(sum);
      }
  return dst;
}

}  // namespace

struct BrickSource::View {
  glm::dvec3 eyeWorld;
  glm::dvec3 eyeLattice;
  std::array<glm::dvec4, 6> planes;
  double pixelsPerRadian;
  double nearMetres;
};

BrickSource::BrickSource(vk::Context& ctx, const LatticeMesh& mesh, int brickSize, double lodPixels, std::string label)
    : HostListSource(ctx, 1, NEBEL_BRICK_STRIDE * 4),
      label_(std::move(label)),
      brickSize_(brickSize),
      lodPixels_(lodPixels),
      worldFromLattice_(mesh.worldFromLattice) {
  NEBEL_CHECK(brickSize_ >= 2 && brickSize_ <= 64, "{}: brick size {}", label_, brickSize_);
  const glm::dmat3 linear(worldFromLattice_);
  cellMetres_ = std::max({glm::length(linear[0]), glm::length(linear[1]), glm::length(linear[2])});
  const glm::ivec3 points = glm::max(mesh.vertexDims, glm::ivec3(2));
  const int B = brickSize_;

  // Occupancy per level: level 0 the mesh's cells, a coarser cell occupied where one of its 8 finer is.
  std::vector<std::vector<uint8_t>> occupied;
  levels_.emplace_back();
  levels_[0].cells = points - 1;
  occupied.emplace_back(size_t(levels_[0].cells.x) * size_t(levels_[0].cells.y) * size_t(levels_[0].cells.z), uint8_t(0));
  for (const LatticeCell& c : mesh.cells) occupied[0][indexOf(c.cell, levels_[0].cells)] = 1;
  // Up to the level where one brick holds the grid (the octree's root), and with LOD on beyond it to
  // kMaxImageLevels levels (a volume smaller than a brick still has coarser levels).
  while (glm::any(glm::greaterThan(levels_.back().cells, glm::ivec3(B))) ||
         (lodPixels_ > 0.0 && int(levels_.size()) < kMaxImageLevels &&
          glm::any(glm::greaterThan(levels_.back().cells, glm::ivec3(1))))) {
    const Level& fine = levels_.back();
    Level coarse;
    coarse.cells = (fine.cells + 1) / 2;
    std::vector<uint8_t> occ(size_t(coarse.cells.x) * size_t(coarse.cells.y) * size_t(coarse.cells.z), uint8_t(0));
    const std::vector<uint8_t>& f = occupied.back();
    for (int z = 0; z < fine.cells.z; ++z)
      for (int y = 0; y < fine.cells.y; ++y)
        for (int x = 0; x < fine.cells.x; ++x)
          if (f[indexOf({x, y, z}, fine.cells)]) occ[indexOf(glm::ivec3(x, y, z) / 2, coarse.cells)] = 1;
    levels_.push_back(coarse);
    occupied.push_back(std::move(occ));
  }
  // Each brick's box of non-empty cells.
  uint32_t level0Bricks = 0;
  for (size_t L = 0; L < levels_.size(); ++L) {
    Level& lv = levels_[L];
    lv.bricks = (lv.cells + B - 1) / B;
    lv.boxes.assign(size_t(lv.bricks.x) * size_t(lv.bricks.y) * size_t(lv.bricks.z), Box{});
    for (int z = 0; z < lv.cells.z; ++z)
      for (int y = 0; y < lv.cells.y; ++y)
        for (int x = 0; x < lv.cells.x; ++x) {
          if (!occupied[L][indexOf({x, y, z}, lv.cells)]) continue;
          glm::ivec3 c(x, y, z), b = c / B, r = c - b * B;
          Box& box = lv.boxes[indexOf(b, lv.bricks)];
          for (int i = 0; i < 3; ++i) {
            box.lo[i] = box.cells ? std::min<uint8_t>(box.lo[i], uint8_t(r[i])) : uint8_t(r[i]);
            box.hi[i] = box.cells ? std::max<uint8_t>(box.hi[i], uint8_t(r[i] + 1)) : uint8_t(r[i] + 1);
          }
          ++box.cells;
        }
    if (L == 0)
      for (const Box& box : lv.boxes) level0Bricks += box.cells ? 1u : 0u;
  }
  occupied.clear();
  // At most every non-empty level-0 brick in one frame (coarser levels draw fewer).
  capacity_ = std::max<uint32_t>(level0Bricks, 1);
  ensureList(capacity_);

  // The image: the field, and with LOD its coarser levels, stacked along z (each padded to level 0's x, y).
  const uint32_t maxSide = ctx.properties.limits.maxImageDimension3D;
  if (uint32_t(points.x) > maxSide || uint32_t(points.y) > maxSide || uint32_t(points.z) > maxSide)
    fail("{}: quality.primitive \"bricks\": the {}x{}x{} lattice exceeds maxImageDimension3D {} of {} (the renderer draws "
         "such a volume as cells)", label_,
         points.x, points.y, points.z, maxSide, ctx.properties.deviceName);
  const int wanted = lodPixels_ > 0.0 ? std::min<int>(int(levels_.size()), kMaxImageLevels) : 1;
  int depth = 0;
  imageLevels_ = 0;
  for (int L = 0; L < wanted; ++L) {
    const int d = levels_[size_t(L)].cells.z + 1;
    if (uint32_t(depth + d) > maxSide) break;  // the coarsest levels that do not fit are left out
    levels_[size_t(L)].zOffset = depth;
    depth += d;
    imageLevels_ = L + 1;
  }
  // The values on the lattice box (a mesh without cells, e.g. an empty step of a series: zeros).
  DensityGrid dense = denseGridOf(mesh);
  std::vector<float> values = dense.dims == points ? std::move(dense.values)
                                                   : std::vector<float>(size_t(points.x) * size_t(points.y) * size_t(points.z), 0.0f);
  const glm::ivec3 extent(points.x, points.y, depth);
  std::vector<float> texels(size_t(extent.x) * size_t(extent.y) * size_t(extent.z), 0.0f);
  glm::ivec3 dims = points;
  const double valueScale = 1.0 / std::max<double>(mesh.maxValue(), 1e-30);
  for (int L = 0; L < imageLevels_; ++L) {
    const glm::ivec3 want = levels_[size_t(L)].cells + 1;
    if (L > 0) {
      std::vector<float> finer = values;
      const glm::ivec3 finerDims = dims;
      for (int axis = 0; axis < 3; ++axis) {
        glm::ivec3 out;
        values = restrictAxis(values, dims, axis, want[axis], out);
        dims = out;
      }
      measureLevelError(L, finer, finerDims, values, dims, valueScale);
    }
    const int z0 = levels_[size_t(L)].zOffset;
    for (int z = 0; z < std::min(dims.z, want.z); ++z)
      for (int y = 0; y < std::min(dims.y, extent.y); ++y)
        for (int x = 0; x < std::min(dims.x, extent.x); ++x)
          texels[indexOf({x, y, z0 + z}, extent)] = values[indexOf({x, y, z}, dims)];
  }
  gridBytes_ = texels.size() * sizeof(float);
  grid_ = vk::uploadImage3D(ctx, VK_FORMAT_R32_SFLOAT, {uint32_t(extent.x), uint32_t(extent.y), uint32_t(extent.z)},
                            texels.data(), gridBytes_, "brick grid");
  sampler_ = vk::Sampler(ctx, VK_FILTER_NEAREST);
  lastPerLevel_.assign(size_t(imageLevels_), 0u);
}

void BrickSource::measureLevelError(int level, const std::vector<float>& finer, glm::ivec3 finerDims,
                                    const std::vector<float>& coarse, glm::ivec3 coarseDims, double valueScale) {
  // Each level-L brick's error: the largest difference, relative to the largest value, between its
  // field and the finer level's values at the finer points in it, plus the largest error of its
  // children (so it bounds the difference from the full-resolution field at those points).
  Level& lv = levels_[size_t(level)];
  const Level& child = levels_[size_t(level - 1)];
  std::vector<float> own(lv.boxes.size(), 0.0f);
  for (int z = 0; z < finerDims.z; ++z)
    for (int y = 0; y < finerDims.y; ++y)
      for (int x = 0; x < finerDims.x; ++x) {
        const glm::dvec3 q = 0.5 * glm::dvec3(x, y, z);
        const glm::ivec3 b = glm::min(glm::ivec3(glm::floor(q)) / brickSize_, lv.bricks - 1);
        const double field = kuhnFieldAt(coarseDims, q, [&](glm::ivec3 p) { return coarse[indexOf(p, coarseDims)]; });
        const double diff = std::abs(field - double(finer[indexOf({x, y, z}, finerDims)]));
        float& e = own[indexOf(b, lv.bricks)];
        e = std::max(e, float(diff * valueScale));
      }
  for (int z = 0; z < lv.bricks.z; ++z)
    for (int y = 0; y < lv.bricks.y; ++y)
      for (int x = 0; x < lv.bricks.x; ++x) {
        float below = 0.0f;
        for (int k = 0; k < 8; ++k) {
          const glm::ivec3 c = 2 * glm::ivec3(x, y, z) + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1);
          if (glm::all(glm::lessThan(c, child.bricks))) below = std::max(below, child.box(c).error);
        }
        lv.boxes[indexOf({x, y, z}, lv.bricks)].error = own[indexOf({x, y, z}, lv.bricks)] + below;
      }
}

void BrickSource::bind(VolumeDescriptors& d) const {
  HostListSource::bind(d);
  d[NEBEL_VOL_GRID] = vk::Descriptor::sampledImage(sampler_.handle(), grid_.view());
  // A lit cloud's g (VolumeRenderer binds it); others never read it (kCloud off): the grid stands in.
  d[NEBEL_VOL_RADIANCE_GRID] = d[NEBEL_VOL_GRID];
}

void BrickSource::prepare(const Camera& camera) {
  View view;
  view.eyeWorld = camera.eye;
  view.eyeLattice = glm::dvec3(glm::inverse(worldFromLattice_) * glm::dvec4(camera.eye, 1.0));
  view.planes = camera.frustumPlanes();
  view.pixelsPerRadian = double(camera.height) / (2.0 * std::tan(glm::radians(camera.fovYDeg()) * 0.5));
  view.nearMetres = camera.nearMetres;
  uint32_t* out = static_cast<uint32_t*>(ensureList(capacity_));
  uint32_t n = 0;
  lastTets_ = 0;
  std::fill(lastPerLevel_.begin(), lastPerLevel_.end(), 0u);
  visit(view, int(levels_.size()) - 1, glm::ivec3(0), out, n);
  setCount(n);
}

void BrickSource::visit(const View& view, int level, glm::ivec3 brick, uint32_t*& out, uint32_t& n) {
  const Level& lv = levels_[size_t(level)];
  const Box& box = lv.box(brick);
  if (box.cells == 0) return;
  const int B = brickSize_;
  const double scale = std::ldexp(1.0, level);  // lattice cells a cell of this level
  const glm::ivec3 first = brick * B;
  const glm::ivec3 lo = first + glm::ivec3(box.lo[0], box.lo[1], box.lo[2]);
  const glm::ivec3 hi = first + glm::ivec3(box.hi[0], box.hi[1], box.hi[2]);
  // The box's bounding sphere in world space: frustum culling and the level's projected cell size.
  const glm::dvec3 loL = glm::dvec3(lo) * scale, hiL = glm::dvec3(hi) * scale;
  const glm::dvec3 centre = glm::dvec3(worldFromLattice_ * glm::dvec4(0.5 * (loL + hiL), 1.0));
  double radius = 0.0;
  for (int k = 0; k < 8; ++k) {
    glm::dvec3 c(k & 1 ? hiL.x : loL.x, k & 2 ? hiL.y : loL.y, k & 4 ? hiL.z : loL.z);
    radius = std::max(radius, glm::length(glm::dvec3(worldFromLattice_ * glm::dvec4(c, 1.0)) - centre));
  }
  for (const glm::dvec4& p : view.planes)
    if (glm::dot(glm::dvec3(p), centre) + p.w < -radius) return;
  bool draw = level == 0;
  if (!draw && level < imageLevels_) {
    const double distance = std::max(glm::length(centre - view.eyeWorld) - radius, view.nearMetres);
    draw = double(box.error) * cellMetres_ * scale * view.pixelsPerRadian / distance <= lodPixels_;
  }
  if (draw) {
    out[size_t(n) * NEBEL_BRICK_STRIDE + 0] = packLattice(lo);
    out[size_t(n) * NEBEL_BRICK_STRIDE + 1] = packLattice(hi);
    out[size_t(n) * NEBEL_BRICK_STRIDE + 2] = uint32_t(level);
    out[size_t(n) * NEBEL_BRICK_STRIDE + 3] = uint32_t(lv.zOffset);
    ++n;
    lastTets_ += 6 * box.cells;
    ++lastPerLevel_[size_t(level)];
    return;
  }
  // The children, farthest first: for each axis the half away from the eye's side of the mid plane.
  const Level& child = levels_[size_t(level - 1)];
  const glm::dvec3 mid = (glm::dvec3(first) + 0.5 * double(B)) * scale;
  int nearBits = 0;
  for (int i = 0; i < 3; ++i)
    if (view.eyeLattice[i] >= mid[i]) nearBits |= 1 << i;
  const int farBits = nearBits ^ 7;
  for (int k = 0; k < 8; ++k) {
    const int c = farBits ^ k;
    const glm::ivec3 b = 2 * brick + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
    if (glm::all(glm::lessThan(b, child.bricks))) visit(view, level - 1, b, out, n);
  }
}

}  // namespace nebel
