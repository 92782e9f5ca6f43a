// Building the lattice mesh from voxels (value policy in vdb_volume.h, mesh contract in lattice_mesh.h).
//
// Method: the non-zero voxels form a mask tree `nz`; the vertex set is nz dilated by one voxel in all
// 26 directions (every voxel within {-1,0,1}^3 of a non-zero one); a cell (corner 0 at c) is kept when
// any of c + {0,1}^3 is non-zero, which makes c a vertex too. Per vertex leaf (8^3 voxels) we build
// 8-bit rows along x for every (z, y): vertex rows and cell rows (the latter from a 9^3 block of nz).
// Leaves are sorted by origin (z, y, x); the global (z, y, x) order of vertices then is: per leaf slab
// (same origin z), per z, per leaf row (same origin y), per y, per leaf (ascending origin x), per x.
// One sequential pass assigns each (leaf, z, y) row its first index; a parallel pass writes vertices
// and cells; a corner's vertex index is its row offset + popcount of the row bits below it. The result
// does not depend on thread count or scheduling.
#include "core/error.h"
#include "volume/kuhn.h"
#include "volume/vdb_mesh.h"
#include "volume/vdb_volume.h"

#include <glm/gtc/matrix_transform.hpp>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tree/LeafManager.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <limits>
#include <memory>

namespace nebel {
namespace {

using MaskTree = openvdb::MaskTree;
using MaskLeaf = MaskTree::LeafNodeType;
using FloatLeaf = openvdb::FloatTree::LeafNodeType;

// NaN -> 0, negative -> 0, +Inf -> maxFinite (the largest finite active value, >= 0).
inline double policy(double v, double maxFinite) {
  if (std::isnan(v) || v < 0.0) return 0.0;
  if (std::isinf(v)) return maxFinite;
  return v;
}

inline float scaled(double v, double scale) {
  const double s = v * scale;
  if (!(s > 0.0)) return 0.0f;
  return float(std::min(s, double(FLT_MAX)));
}

inline int leafOffset(int x, int y, int z) { return (x << 6) | (y << 3) | z; }

// What the value policy needs of the active values: the largest finite one (>= 0) and how many are +Inf.
struct ActiveValues {
  double maxFinite = 0.0;
  uint64_t positiveInfinities = 0;
};

template <class TreeT>
ActiveValues scanActive(openvdb::tree::LeafManager<TreeT>& leaves) {
  using ValueT = typename TreeT::ValueType;
  return tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, leaves.leafCount()), ActiveValues{},
      [&](const tbb::blocked_range<size_t>& r, ActiveValues a) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const auto& leaf = leaves.leaf(i);
          const ValueT* data = leaf.buffer().data();
          for (auto it = leaf.getValueMask().beginOn(); it; ++it) {
            const double v = double(data[it.pos()]);
            if (std::isfinite(v) && v > a.maxFinite) a.maxFinite = v;
            if (v == std::numeric_limits<double>::infinity()) ++a.positiveInfinities;
          }
        }
        return a;
      },
      [](ActiveValues a, const ActiveValues& b) {
        a.maxFinite = std::max(a.maxFinite, b.maxFinite);
        a.positiveInfinities += b.positiveInfinities;
        return a;
      });
}

// +Inf stands for the largest finite value, except where it cannot: in a grid saved as half float it
// is a value beyond half's 65504 that OpenVDB wrote as +Inf (setSaveFloatAsHalf; read back, the decoded
// floats are +Inf and the policy made them the largest value that did fit, a silently wrong image), and
// with no finite value above 0 it would become 0 (the volume rendered empty).
void checkInfinities(const ActiveValues& a, bool savedAsHalf, const std::string& what) {
  if (a.positiveInfinities == 0) return;
  if (savedAsHalf)
    fail("{}: +Inf in {} active voxel(s) of a grid saved as half float: values above 65504 do not fit a half and "
         "were saved as +Inf (save the grid as float)",
         what, a.positiveInfinities);
  if (!(a.maxFinite > 0.0))
    fail("{}: +Inf in {} active voxel(s) and no finite value above 0: +Inf stands for the largest finite value, and "
         "there is none",
         what, a.positiveInfinities);
}

// Voxelizes active tiles, applies the value policy and the scale in place (inactive voxels -> 0,
// voxels that end up 0 -> inactive), and returns the float tree (the same tree for float grids).
template <class GridT>
openvdb::FloatTree::Ptr prepareDensity(GridT& grid, double scale, const std::string& what) {
  using TreeT = typename GridT::TreeType;
  using ValueT = typename TreeT::ValueType;
  if (grid.getGridClass() == openvdb::GRID_LEVEL_SET) openvdb::tools::sdfToFogVolume(grid);
  TreeT& tree = grid.tree();
  tree.voxelizeActiveTiles(true);
  openvdb::tree::LeafManager<TreeT> leaves(tree);
  const ActiveValues active = scanActive(leaves);
  checkInfinities(active, grid.saveFloatAsHalf(), what);
  const double maxFinite = active.maxFinite;
  // The scalars within kMaxVolumeScalar (core/scene.h), like the knots: beyond, the float path's sums
  // of two scalars overflow (values of 3e38 made pcp's pixels +Inf). A PVM's and a procedural cloud's
  // values are at most 1, so density_scale (at most 1e12) bounds them.
  if (maxFinite * scale > kMaxVolumeScalar)
    fail("{}: its largest value {:g} x density_scale {:g} = {:g}; s = density_scale x value must be at most {:g}", what,
         maxFinite, scale, maxFinite * scale, kMaxVolumeScalar);
  leaves.foreach([&](typename TreeT::LeafNodeType& leaf, size_t) {
    ValueT* data = leaf.buffer().data();
    for (openvdb::Index i = 0; i < TreeT::LeafNodeType::SIZE; ++i) {
      if (!leaf.isValueOn(i)) {
        data[i] = ValueT(0);
        continue;
      }
      const float s = scaled(policy(double(data[i]), maxFinite), scale);
      data[i] = ValueT(s);
      if (s == 0.0f) leaf.setValueOff(i);
    }
  });
  if constexpr (std::is_same_v<ValueT, float>) {
    return grid.treePtr();
  } else {
    return std::make_shared<openvdb::FloatTree>(tree);  // value-converting copy; values fit in float
  }
}

void checkScale(double scale, const std::string& what) {
  if (!std::isfinite(scale) || scale < 0.0) fail("{}: density scale {} must be finite and >= 0", what, scale);
}

// The grid budget on the active voxels' box, tiles included, before anything is voxelized: the box
// plus one voxel a side (the vertices around the voxels). A level set's interior becomes active in
// sdfToFogVolume, but lies inside its narrow band's box.
template <class GridT>
void checkActiveBox(const GridT& grid, const std::string& what) {
  const openvdb::CoordBBox box = grid.evalActiveVoxelBoundingBox();
  if (box.empty()) return;
  // In 64 bits: a box of tiles can span the whole 32-bit index space (Coord::dim would overflow).
  auto side = [&](int a) {
    const int64_t n = int64_t(box.max()[a]) - int64_t(box.min()[a]) + 1 + 2;
    return int(std::min<int64_t>(n, int64_t(1) << 30));
  };
  checkGridBudget({side(0), side(1), side(2)}, what);
}

struct LeafInfo {
  openvdb::Coord origin;
  int32_t nbr[8];     // vertex leaves at origin + 8 x (n & 1, n >> 1 & 1, n >> 2 & 1); -1 if none
  uint8_t vRow[64];   // [z * 8 + y]: bit x set = vertex
  uint8_t cRow[64];   // [z * 8 + y]: bit x set = cell with corner 0 here
  uint32_t vOff[64];  // first vertex index of the row
  uint32_t cOff[64];  // first cell index of the row
  int lo[3], hi[3];   // bbox of the vertices (index space), inclusive
};

inline bool originLess(const openvdb::Coord& a, const openvdb::Coord& b) {
  if (a.z() != b.z()) return a.z() < b.z();
  if (a.y() != b.y()) return a.y() < b.y();
  return a.x() < b.x();
}

}  // namespace

namespace detail {

namespace {

// The leaf at `o` among the sorted origins, or -1.
int32_t findLeaf(const std::vector<openvdb::Coord>& origins, const openvdb::Coord& o) {
  auto it = std::lower_bound(origins.begin(), origins.end(), o, originLess);
  return (it != origins.end() && *it == o) ? int32_t(it - origins.begin()) : -1;
}

// One vertex leaf's rows of vertices and cells, its neighbours and its bbox (`nz`: the non-zero voxels).
void describeLeaf(LeafInfo& L, const MaskLeaf& leaf, const MaskTree& nz, const std::vector<openvdb::Coord>& origins) {
  L.origin = leaf.origin();
  std::fill(std::begin(L.vRow), std::end(L.vRow), uint8_t(0));
  for (int k = 0; k < 8; ++k)
    L.nbr[k] = findLeaf(origins, L.origin.offsetBy(8 * (k & 1), 8 * ((k >> 1) & 1), 8 * ((k >> 2) & 1)));
  const auto& mask = leaf.getValueMask();
  for (int x = 0; x < 8; ++x) {
    uint64_t w = mask.template getWord<uint64_t>(x);  // bit y * 8 + z
    while (w) {
      const int b = std::countr_zero(w);
      w &= w - 1;
      L.vRow[(b & 7) * 8 + (b >> 3)] |= uint8_t(1u << x);
    }
  }
  // nz on the 9^3 block origin + [0,8]^3: rows [z][y], bits x = 0..8.
  uint16_t nzRow[9][9] = {};
  for (int k = 0; k < 8; ++k) {
    const int dx = k & 1, dy = (k >> 1) & 1, dz = (k >> 2) & 1;
    const MaskLeaf* nl = nz.probeConstLeaf(L.origin.offsetBy(8 * dx, 8 * dy, 8 * dz));
    if (!nl) continue;
    const int nx = dx ? 1 : 8, ny = dy ? 1 : 8, nzc = dz ? 1 : 8;
    for (int x = 0; x < nx; ++x)
      for (int y = 0; y < ny; ++y)
        for (int z = 0; z < nzc; ++z)
          if (nl->isValueOn(openvdb::Index(leafOffset(x, y, z))))
            nzRow[z + 8 * dz][y + 8 * dy] |= uint16_t(1u << (x + 8 * dx));
  }
  int lo[3] = {8, 8, 8}, hi[3] = {-1, -1, -1};
  uint8_t xBits = 0;
  for (int z = 0; z < 8; ++z)
    for (int y = 0; y < 8; ++y) {
      const unsigned rr = unsigned(nzRow[z][y] | nzRow[z + 1][y] | nzRow[z][y + 1] | nzRow[z + 1][y + 1]);
      const uint8_t c = uint8_t((rr | (rr >> 1)) & 0xFFu);
      const uint8_t v = L.vRow[z * 8 + y];
      NEBEL_CHECK((c & ~v) == 0, "cell without vertex at leaf {} row z={} y={}", L.origin.asVec3i().str(), z, y);
      L.cRow[z * 8 + y] = c;
      if (v) {
        xBits |= v;
        lo[1] = std::min(lo[1], y), hi[1] = std::max(hi[1], y);
        lo[2] = std::min(lo[2], z), hi[2] = std::max(hi[2], z);
      }
    }
  lo[0] = std::countr_zero(unsigned(xBits));
  hi[0] = 31 - std::countl_zero(unsigned(xBits));
  for (int a = 0; a < 3; ++a) L.lo[a] = L.origin[a] + lo[a], L.hi[a] = L.origin[a] + hi[a];
}

}  // namespace

LatticeMesh meshFromDensityTree(const openvdb::FloatTree& density, const glm::dmat4& worldFromIndex) {
  LatticeMesh mesh;
  mesh.worldFromLattice = worldFromIndex;

  // Non-zero voxels (active and > 0) and the vertex set (their 26-neighbourhood).
  MaskTree nz(density, false, openvdb::TopologyCopy());
  {
    openvdb::tree::LeafManager<MaskTree> nzLeaves(nz);
    nzLeaves.foreach([&](MaskLeaf& leaf, size_t) {
      const FloatLeaf* d = density.probeConstLeaf(leaf.origin());
      for (openvdb::Index i = 0; i < MaskLeaf::SIZE; ++i)
        if (leaf.isValueOn(i) && !(d && d->getValue(i) > 0.0f)) leaf.setValueOff(i);
    });
  }
  MaskTree vt(nz);
  openvdb::tools::dilateActiveValues(vt, 1, openvdb::tools::NN_FACE_EDGE_VERTEX, openvdb::tools::IGNORE_TILES);

  std::vector<const MaskLeaf*> leafPtrs;
  for (auto it = vt.cbeginLeaf(); it; ++it)
    if (!it->isEmpty()) leafPtrs.push_back(&*it);
  if (leafPtrs.empty()) return mesh;
  std::sort(leafPtrs.begin(), leafPtrs.end(),
            [](const MaskLeaf* a, const MaskLeaf* b) { return originLess(a->origin(), b->origin()); });
  const size_t n = leafPtrs.size();
  std::vector<openvdb::Coord> origins(n);
  for (size_t i = 0; i < n; ++i) origins[i] = leafPtrs[i]->origin();

  // Per leaf: rows, neighbours, bbox.
  std::vector<LeafInfo> info(n);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t li = r.begin(); li != r.end(); ++li) describeLeaf(info[li], *leafPtrs[li], nz, origins);
  });

  int64_t lo[3], hi[3];
  for (int a = 0; a < 3; ++a) lo[a] = std::numeric_limits<int64_t>::max(), hi[a] = std::numeric_limits<int64_t>::min();
  for (const LeafInfo& L : info)
    for (int a = 0; a < 3; ++a) lo[a] = std::min<int64_t>(lo[a], L.lo[a]), hi[a] = std::max<int64_t>(hi[a], L.hi[a]);
  for (int a = 0; a < 3; ++a)
    if (hi[a] - lo[a] + 1 > int64_t(std::numeric_limits<int32_t>::max()))
      fail("volume extent {} voxels along axis {} is too large", hi[a] - lo[a] + 1, a);

  // Row offsets in global (z, y, x) order.
  uint64_t vCount = 0, cCount = 0;
  for (size_t s0 = 0; s0 < n;) {
    size_t s1 = s0;
    while (s1 < n && info[s1].origin.z() == info[s0].origin.z()) ++s1;
    for (int z = 0; z < 8; ++z)
      for (size_t r0 = s0; r0 < s1;) {
        size_t r1 = r0;
        while (r1 < s1 && info[r1].origin.y() == info[r0].origin.y()) ++r1;
        for (int y = 0; y < 8; ++y)
          for (size_t i = r0; i < r1; ++i) {
            LeafInfo& L = info[i];
            L.vOff[z * 8 + y] = uint32_t(vCount);
            L.cOff[z * 8 + y] = uint32_t(cCount);
            vCount += unsigned(std::popcount(L.vRow[z * 8 + y]));
            cCount += unsigned(std::popcount(L.cRow[z * 8 + y]));
          }
        r0 = r1;
      }
    if (vCount > uint64_t(std::numeric_limits<uint32_t>::max()))
      fail("volume has more than {} mesh vertices", std::numeric_limits<uint32_t>::max());
    s0 = s1;
  }

  const glm::ivec3 indexMin{int(lo[0]), int(lo[1]), int(lo[2])};
  mesh.indexMin = indexMin;
  mesh.vertexDims = glm::ivec3(int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1), int(hi[2] - lo[2] + 1));
  mesh.worldFromLattice = worldFromIndex * glm::dmat4(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
                                                      double(indexMin.x), double(indexMin.y), double(indexMin.z), 1.0);
  mesh.vertexLattice.resize(vCount);
  mesh.values.resize(vCount);
  mesh.cells.resize(cCount);

  tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t li = r.begin(); li != r.end(); ++li) {
      const LeafInfo& L = info[li];
      const FloatLeaf* d = density.probeConstLeaf(L.origin);
      const glm::ivec3 base = glm::ivec3(L.origin.x(), L.origin.y(), L.origin.z()) - indexMin;
      for (int z = 0; z < 8; ++z)
        for (int y = 0; y < 8; ++y) {
          unsigned row = L.vRow[z * 8 + y];
          uint32_t idx = L.vOff[z * 8 + y];
          while (row) {
            const int x = std::countr_zero(row);
            row &= row - 1;
            mesh.vertexLattice[idx] = base + glm::ivec3(x, y, z);
            const openvdb::Index off = openvdb::Index(leafOffset(x, y, z));
            mesh.values[idx] = (d && d->isValueOn(off)) ? d->getValue(off) : 0.0f;
            ++idx;
          }
          row = L.cRow[z * 8 + y];
          idx = L.cOff[z * 8 + y];
          while (row) {
            const int x = std::countr_zero(row);
            row &= row - 1;
            LatticeCell& cell = mesh.cells[idx++];
            cell.cell = base + glm::ivec3(x, y, z);
            for (int k = 0; k < 8; ++k) {
              const int px = x + (k & 1), py = y + ((k >> 1) & 1), pz = z + ((k >> 2) & 1);
              const int32_t ni = L.nbr[(px >> 3) | ((py >> 3) << 1) | ((pz >> 3) << 2)];
              NEBEL_CHECK(ni >= 0, "missing vertex leaf next to {}", L.origin.asVec3i().str());
              const LeafInfo& N = info[size_t(ni)];
              const int ri = (pz & 7) * 8 + (py & 7);
              const unsigned bits = N.vRow[ri];
              const int bx = px & 7;
              NEBEL_CHECK((bits >> bx) & 1u, "missing vertex for a cell corner near {}", L.origin.asVec3i().str());
              cell.corners[size_t(k)] = N.vOff[ri] + uint32_t(std::popcount(bits & ((1u << bx) - 1u)));
            }
          }
        }
    }
  });
  return mesh;
}

LatticeMesh consumeGrid(openvdb::FloatGrid& grid, double densityScale, const glm::dmat4& worldFromFile, const std::string& what) {
  checkScale(densityScale, what);
  checkActiveBox(grid, what);
  const glm::dmat4 world = worldFromFile * worldFromIndexOf(grid.transform(), what);
  return meshFromDensityTree(*prepareDensity(grid, densityScale, what), world);
}

LatticeMesh consumeGrid(openvdb::DoubleGrid& grid, double densityScale, const glm::dmat4& worldFromFile, const std::string& what) {
  checkScale(densityScale, what);
  checkActiveBox(grid, what);
  const glm::dmat4 world = worldFromFile * worldFromIndexOf(grid.transform(), what);
  return meshFromDensityTree(*prepareDensity(grid, densityScale, what), world);
}

}  // namespace detail

glm::dmat4 worldFromIndexOf(const openvdb::math::Transform& transform, const std::string& what) {
  if (!transform.isLinear())
    fail("{}: the grid's transform is a {} (non-linear, e.g. a frustum); only linear (affine) transforms are supported",
         what, transform.mapType());
  openvdb::math::Mat4d m;
  try {
    // OpenVDB builds the affine map on demand and throws for a singular one (found by tests/fuzz: a
    // file whose scale map has a zero scale).
    m = transform.baseMap()->getAffineMap()->getMat4();
  } catch (const std::exception& e) {
    fail("{}: the grid's transform ({}) is not invertible: {}", what, transform.mapType(), e.what());
  }
  glm::dmat4 g(1.0);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) g[i][j] = m(i, j);  // row-vector M(i,j) = column-vector G(j,i) = glm g[i][j]
  return g;
}

LatticeMesh buildLatticeMesh(const openvdb::FloatGrid& grid, double densityScale, const glm::dmat4& worldFromFile) {
  openvdb::FloatGrid::Ptr copy = grid.deepCopy();
  return detail::consumeGrid(*copy, densityScale, worldFromFile, grid.getName().empty() ? "grid" : "grid '" + grid.getName() + "'");
}

LatticeMesh buildLatticeMesh(const openvdb::DoubleGrid& grid, double densityScale, const glm::dmat4& worldFromFile) {
  openvdb::DoubleGrid::Ptr copy = grid.deepCopy();
  return detail::consumeGrid(*copy, densityScale, worldFromFile, grid.getName().empty() ? "grid" : "grid '" + grid.getName() + "'");
}

LatticeMesh buildLatticeMesh(const glm::ivec3& dims, const std::vector<float>& valuesXFastest, const glm::dmat4& worldFromIndex) {
  NEBEL_CHECK(dims.x >= 0 && dims.y >= 0 && dims.z >= 0, "dims {} {} {}", dims.x, dims.y, dims.z);
  NEBEL_CHECK(valuesXFastest.size() == size_t(dims.x) * size_t(dims.y) * size_t(dims.z), "{} values for {}x{}x{}",
              valuesXFastest.size(), dims.x, dims.y, dims.z);
  const double maxFinite = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, valuesXFastest.size()), 0.0,
      [&](const tbb::blocked_range<size_t>& r, double m) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const double v = valuesXFastest[i];
          if (std::isfinite(v) && v > m) m = v;
        }
        return m;
      },
      [](double a, double b) { return std::max(a, b); });
  const glm::ivec3 blocks = (dims + 7) / 8;
  const size_t blockCount = size_t(blocks.x) * size_t(blocks.y) * size_t(blocks.z);
  std::vector<FloatLeaf*> leaves(blockCount, nullptr);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, blockCount), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t b = r.begin(); b != r.end(); ++b) {
      const int bx = int(b % size_t(blocks.x)), by = int((b / size_t(blocks.x)) % size_t(blocks.y)),
                bz = int(b / (size_t(blocks.x) * size_t(blocks.y)));
      auto leaf = std::make_unique<FloatLeaf>(openvdb::Coord(bx * 8, by * 8, bz * 8), 0.0f, false);
      bool any = false;
      for (int z = bz * 8; z < std::min(dims.z, bz * 8 + 8); ++z)
        for (int y = by * 8; y < std::min(dims.y, by * 8 + 8); ++y) {
          const size_t rowStart = size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z));
          for (int x = bx * 8; x < std::min(dims.x, bx * 8 + 8); ++x) {
            const float s = scaled(policy(valuesXFastest[rowStart + size_t(x)], maxFinite), 1.0);
            if (s > 0.0f) {
              leaf->setValueOn(openvdb::Index(leafOffset(x & 7, y & 7, z & 7)), s);
              any = true;
            }
          }
        }
      if (any) leaves[b] = leaf.release();
    }
  });
  openvdb::FloatTree tree(0.0f);
  for (FloatLeaf* leaf : leaves)
    if (leaf) tree.addLeaf(leaf);  // the tree takes ownership
  return detail::meshFromDensityTree(tree, worldFromIndex);
}

LatticeMesh refineLatticeMesh(const LatticeMesh& mesh, int factor, const std::string& what) {
  NEBEL_CHECK(factor >= 1, "refine factor {}", factor);
  if (factor == 1 || mesh.vertexLattice.empty()) return mesh;
  const glm::ivec3 n = mesh.vertexDims;
  const glm::ivec3 fine = factor * (glm::max(n, glm::ivec3(1)) - 1) + 1;
  checkGridBudget(fine, fmt::format("{} refined {} times", what, factor));
  // The coarse lattice's values, 0 where it has no vertex (a point with no non-zero voxel around it).
  std::vector<float> coarse(size_t(n.x) * size_t(n.y) * size_t(n.z), 0.0f);
  auto at = [&](int x, int y, int z) { return size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * size_t(z)); };
  for (size_t v = 0; v < mesh.vertexLattice.size(); ++v) {
    const glm::ivec3 c = mesh.vertexLattice[v];
    coarse[at(c.x, c.y, c.z)] = mesh.values[v];
  }
  // Fine point p sits at coarse lattice coordinate p / factor: the coarse trilinear field there (exact at
  // the coarse points, whose weights are 0 and 1).
  std::vector<float> values(size_t(fine.x) * size_t(fine.y) * size_t(fine.z));
  tbb::parallel_for(0, fine.z, [&](int z) {
    for (int y = 0; y < fine.y; ++y)
      for (int x = 0; x < fine.x; ++x)
        values[size_t(x) + size_t(fine.x) * (size_t(y) + size_t(fine.y) * size_t(z))] = float(trilinearFieldAt(
            n, glm::dvec3(x, y, z) / double(factor), [&](glm::ivec3 q) { return coarse[at(q.x, q.y, q.z)]; }));
  });
  const glm::dmat4 worldFromFine = mesh.worldFromLattice * glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 / factor));
  return buildLatticeMesh(fine, values, worldFromFine);
}

}  // namespace nebel
