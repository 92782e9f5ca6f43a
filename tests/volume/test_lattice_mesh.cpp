// The lattice mesh: structure, order, conformity, the visibility key (kuhn.h) and the mesh queries.
#include "core/error.h"
#include "volume/kuhn.h"
#include "volume/lattice_mesh.h"
#include "volume/procedural_volume.h"
#include "volume/vdb_mesh.h"
#include "volume/vdb_volume.h"
#include "volume/visibility.h"

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>
#include <openvdb/openvdb.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <tuple>

namespace nebel {
namespace {

using Key3 = std::tuple<int, int, int>;  // (z, y, x)
Key3 zyx(const glm::ivec3& p) { return {p.z, p.y, p.x}; }

glm::dmat4 shearedRotated() {
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(3.0, -2.0, 7.5));
  m = glm::rotate(m, 0.7, glm::normalize(glm::dvec3(1.0, 2.0, -0.5)));
  glm::dmat4 shear(1.0);
  shear[1][0] = 0.4;  // x += 0.4 y
  shear[2][1] = -0.3;  // y -= 0.3 z
  return m * shear * glm::scale(glm::dmat4(1.0), glm::dvec3(0.5, 1.25, 2.0));
}

// Structural invariants every mesh must satisfy.
void checkStructure(const LatticeMesh& mesh) {
  ASSERT_EQ(mesh.vertexLattice.size(), mesh.values.size());
  for (size_t v = 1; v < mesh.vertexLattice.size(); ++v)
    ASSERT_LT(zyx(mesh.vertexLattice[v - 1]), zyx(mesh.vertexLattice[v])) << "vertices sorted (z,y,x), unique";
  for (size_t c = 1; c < mesh.cells.size(); ++c) ASSERT_LT(zyx(mesh.cells[c - 1].cell), zyx(mesh.cells[c].cell));
  glm::ivec3 lo(INT32_MAX), hi(INT32_MIN);
  for (const glm::ivec3& p : mesh.vertexLattice) lo = glm::min(lo, p), hi = glm::max(hi, p);
  if (!mesh.vertexLattice.empty()) {
    EXPECT_EQ(lo, glm::ivec3(0));
    EXPECT_EQ(hi + 1, mesh.vertexDims);
  }
  for (float s : mesh.values) ASSERT_TRUE(std::isfinite(s) && s >= 0.0f);
  for (const LatticeCell& c : mesh.cells) {
    bool nonZero = false;
    for (int k = 0; k < 8; ++k) {
      ASSERT_LT(c.corners[k], mesh.vertexLattice.size());
      ASSERT_EQ(mesh.vertexLattice[c.corners[k]], c.cell + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1));
      nonZero |= mesh.values[c.corners[k]] > 0.0f;
    }
    ASSERT_TRUE(nonZero);
  }
}

bool sameMesh(const LatticeMesh& a, const LatticeMesh& b) {
  if (a.indexMin != b.indexMin || a.vertexDims != b.vertexDims || a.worldFromLattice != b.worldFromLattice) return false;
  if (a.vertexLattice != b.vertexLattice || a.values != b.values || a.cells.size() != b.cells.size()) return false;
  for (size_t i = 0; i < a.cells.size(); ++i)
    if (a.cells[i].corners != b.cells[i].corners || a.cells[i].cell != b.cells[i].cell) return false;
  return true;
}

openvdb::FloatGrid::Ptr randomSparseGrid(uint32_t seed, int lo, int hi, double density) {
  openvdb::initialize();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto grid = openvdb::FloatGrid::create(0.0f);
  auto acc = grid->getAccessor();
  for (int z = lo; z <= hi; ++z)
    for (int y = lo; y <= hi; ++y)
      for (int x = lo; x <= hi; ++x)
        if (u(rng) < density) acc.setValue(openvdb::Coord(x, y, z), float(0.1 + u(rng)));
  return grid;
}

TEST(LatticeMesh, SingleVoxelGivesEightCellsAnd27Vertices) {
  const LatticeMesh mesh = buildLatticeMesh({1, 1, 1}, {2.5f}, glm::dmat4(1.0));
  checkStructure(mesh);
  EXPECT_EQ(mesh.cells.size(), 8u);
  EXPECT_EQ(mesh.tetCount(), 48u);
  EXPECT_EQ(mesh.vertexLattice.size(), 27u);
  EXPECT_EQ(mesh.indexMin, glm::ivec3(-1));
  EXPECT_EQ(mesh.vertexDims, glm::ivec3(3));
  for (size_t v = 0; v < 27; ++v)
    EXPECT_EQ(mesh.values[v], mesh.vertexLattice[v] == glm::ivec3(1) ? 2.5f : 0.0f);
  // The 8 dual cells touching the voxel: corner 0 at local {0,1}^3.
  for (size_t c = 0; c < 8; ++c)
    EXPECT_EQ(mesh.cells[c].cell, glm::ivec3(int(c & 1), int((c >> 1) & 1), int((c >> 2) & 1)));
  // worldFromLattice = worldFromIndex x translate(indexMin): lattice (1,1,1) is index (0,0,0).
  EXPECT_EQ(mesh.vertexWorld(13), glm::dvec3(0.0));
  EXPECT_FLOAT_EQ(mesh.maxValue(), 2.5f);
}

TEST(LatticeMesh, EmptyAndZeroInputGiveEmptyMesh) {
  const LatticeMesh a = buildLatticeMesh({0, 0, 0}, {}, glm::dmat4(1.0));
  EXPECT_TRUE(a.cells.empty() && a.vertexLattice.empty());
  const LatticeMesh b = buildLatticeMesh({2, 2, 2}, std::vector<float>(8, 0.0f), glm::dmat4(1.0));
  EXPECT_TRUE(b.cells.empty() && b.vertexLattice.empty());
  EXPECT_EQ(b.maxValue(), 0.0f);
}

TEST(LatticeMesh, ValuePolicyDense) {
  const float nan = std::nanf(""), inf = INFINITY;
  // x = 0..5: NaN, -1, +Inf, 2, 5, -Inf
  const LatticeMesh mesh = buildLatticeMesh({6, 1, 1}, {nan, -1.0f, inf, 2.0f, 5.0f, -inf}, glm::dmat4(1.0));
  checkStructure(mesh);
  std::map<Key3, float> byPos;
  for (size_t v = 0; v < mesh.values.size(); ++v) byPos[zyx(mesh.vertexLattice[v] + mesh.indexMin)] = mesh.values[v];
  EXPECT_EQ(byPos.count({0, 0, 0}), 0u);  // NaN -> 0 and no non-zero neighbour: not a vertex
  EXPECT_EQ(byPos.at({0, 0, 1}), 0.0f);   // -1 -> 0, next to the +Inf voxel
  EXPECT_EQ(byPos.at({0, 0, 2}), 5.0f);  // +Inf -> the largest finite value
  EXPECT_EQ(byPos.at({0, 0, 3}), 2.0f);
  EXPECT_EQ(byPos.at({0, 0, 4}), 5.0f);
  EXPECT_EQ(byPos.at({0, 0, 5}), 0.0f);
  EXPECT_EQ(mesh.indexMin, glm::ivec3(1, -1, -1));  // voxels 0, 1 are zero: their cells are not needed
  // Only +Inf values and nothing finite: all 0, empty mesh.
  EXPECT_TRUE(buildLatticeMesh({2, 1, 1}, {inf, inf}, glm::dmat4(1.0)).cells.empty());
}

// Brute force: the cell set and vertex set straight from the definition, across leaf boundaries and
// negative coordinates.
TEST(LatticeMesh, MatchesBruteForceDefinition) {
  auto grid = randomSparseGrid(7, -11, 13, 0.03);
  std::set<Key3> nonZero;
  std::map<Key3, float> value;
  for (auto it = grid->cbeginValueOn(); it; ++it) {
    nonZero.insert({it.getCoord().z(), it.getCoord().y(), it.getCoord().x()});
    value[{it.getCoord().z(), it.getCoord().y(), it.getCoord().x()}] = *it;
  }
  std::set<Key3> cells, verts;
  for (const auto& [z, y, x] : nonZero)
    for (int k = 0; k < 8; ++k) cells.insert({z - ((k >> 2) & 1), y - ((k >> 1) & 1), x - (k & 1)});
  for (const auto& [z, y, x] : cells)
    for (int k = 0; k < 8; ++k) verts.insert({z + ((k >> 2) & 1), y + ((k >> 1) & 1), x + (k & 1)});

  const LatticeMesh mesh = buildLatticeMesh(*grid);
  checkStructure(mesh);
  ASSERT_EQ(mesh.cells.size(), cells.size());
  ASSERT_EQ(mesh.vertexLattice.size(), verts.size());
  size_t i = 0;
  for (const Key3& c : cells) EXPECT_EQ(zyx(mesh.cells[i++].cell + mesh.indexMin), c);
  i = 0;
  for (const Key3& v : verts) {
    EXPECT_EQ(zyx(mesh.vertexLattice[i] + mesh.indexMin), v);
    auto it = value.find(v);
    EXPECT_EQ(mesh.values[i], it == value.end() ? 0.0f : it->second);
    ++i;
  }
}

TEST(LatticeMesh, DeterministicAcrossThreadCounts) {
  auto grid = randomSparseGrid(11, -40, 40, 0.02);
  LatticeMesh one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = buildLatticeMesh(*grid);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 4);
    two = buildLatticeMesh(*grid);
  }
  EXPECT_TRUE(sameMesh(one, two));
  EXPECT_TRUE(sameMesh(one, buildLatticeMesh(*grid)));
}

TEST(LatticeMesh, DenseBuilderEqualsGridBuilder) {
  const glm::ivec3 dims(13, 9, 17);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> values(size_t(dims.x * dims.y * dims.z));
  auto grid = openvdb::FloatGrid::create(0.0f);
  auto acc = grid->getAccessor();
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const float v = u(rng) < 0.3f ? u(rng) : 0.0f;
        values[size_t(x + dims.x * (y + dims.y * z))] = v;
        if (v != 0.0f) acc.setValue(openvdb::Coord(x, y, z), v);
      }
  const glm::dmat4 w = shearedRotated();
  // glm's column-major storage of the column-vector matrix is OpenVDB's row-major row-vector layout.
  grid->setTransform(openvdb::math::Transform::createLinearTransform(openvdb::math::Mat4d(&w[0][0])));
  const LatticeMesh a = buildLatticeMesh(dims, values, w);
  const LatticeMesh b = buildLatticeMesh(*grid);
  checkStructure(a);
  EXPECT_TRUE(sameMesh(a, b));
}

// Tet t = 6 x cell + p: its 4 vertex indices.
std::array<uint32_t, 4> tetVerts(const LatticeMesh& mesh, size_t t) {
  const LatticeCell& c = mesh.cells[t / 6];
  std::array<uint32_t, 4> v;
  for (int j = 0; j < 4; ++j) v[size_t(j)] = c.corners[size_t(kuhnCorner(int(t % 6), j))];
  return v;
}

// The tet (cell, p) containing a lattice point in general position, or nothing.
bool locate(const glm::dvec3& q, glm::ivec3& cell, int& p) {
  cell = glm::ivec3(glm::floor(q));
  const glm::dvec3 u = q - glm::dvec3(cell);
  for (p = 0; p < 6; ++p) {
    const int* a = kKuhnAxes[p];
    if (u[a[0]] >= u[a[1]] && u[a[1]] >= u[a[2]]) return true;
  }
  return false;
}

struct FaceInfo {
  std::vector<size_t> tets;
  std::vector<int> opposite;  // the tet's vertex slot not on the face
};

std::map<std::array<uint32_t, 3>, FaceInfo> faceMap(const LatticeMesh& mesh) {
  std::map<std::array<uint32_t, 3>, FaceInfo> faces;
  for (size_t t = 0; t < mesh.tetCount(); ++t) {
    const auto v = tetVerts(mesh, t);
    for (int skip = 0; skip < 4; ++skip) {
      std::array<uint32_t, 3> f;
      int k = 0;
      for (int j = 0; j < 4; ++j)
        if (j != skip) f[size_t(k++)] = v[size_t(j)];
      std::sort(f.begin(), f.end());
      faces[f].tets.push_back(t);
      faces[f].opposite.push_back(skip);
    }
  }
  return faces;
}

TEST(LatticeMesh, ConformingNoCracksNoOverlaps) {
  auto grid = randomSparseGrid(5, -6, 14, 0.04);
  const LatticeMesh mesh = buildLatticeMesh(*grid, 1.0, shearedRotated());
  checkStructure(mesh);
  std::map<Key3, size_t> cellIndex;
  for (size_t c = 0; c < mesh.cells.size(); ++c) cellIndex[zyx(mesh.cells[c].cell)] = c;

  // Tets have positive volume (in lattice space) summing to one per cell.
  double volume = 0.0;
  for (size_t t = 0; t < mesh.tetCount(); ++t) {
    const auto v = tetVerts(mesh, t);
    const glm::dvec3 p0(mesh.vertexLattice[v[0]]);
    const double vol = glm::determinant(glm::dmat3(glm::dvec3(mesh.vertexLattice[v[1]]) - p0,
                                                   glm::dvec3(mesh.vertexLattice[v[2]]) - p0,
                                                   glm::dvec3(mesh.vertexLattice[v[3]]) - p0)) / 6.0;
    ASSERT_NEAR(std::abs(vol), 1.0 / 6.0, 1e-12);
    volume += std::abs(vol);
  }
  EXPECT_NEAR(volume, double(mesh.cells.size()), 1e-6);

  const auto faces = faceMap(mesh);
  size_t interior = 0, boundary = 0;
  for (const auto& [f, info] : faces) {
    ASSERT_LE(info.tets.size(), 2u);
    // Geometric neighbour: step from the face centroid away from the first tet's opposite vertex.
    const size_t t = info.tets[0];
    const auto v = tetVerts(mesh, t);
    glm::dvec3 centroid(0.0);
    for (uint32_t i : f) centroid += glm::dvec3(mesh.vertexLattice[i]) / 3.0;
    const glm::dvec3 a(mesh.vertexLattice[f[0]]), b(mesh.vertexLattice[f[1]]), c(mesh.vertexLattice[f[2]]);
    glm::dvec3 normal = glm::normalize(glm::cross(b - a, c - a));
    if (glm::dot(normal, glm::dvec3(mesh.vertexLattice[v[size_t(info.opposite[0])]]) - a) > 0) normal = -normal;
    glm::ivec3 cell;
    int p;
    ASSERT_TRUE(locate(centroid + 1e-4 * normal, cell, p));
    auto it = cellIndex.find(zyx(cell));
    if (it == cellIndex.end()) {
      EXPECT_EQ(info.tets.size(), 1u) << "boundary face used twice";
      ++boundary;
    } else {
      ASSERT_EQ(info.tets.size(), 2u) << "crack: the neighbour tet exists but does not share the face";
      EXPECT_EQ(info.tets[1], it->second * 6 + size_t(p));
      ++interior;
    }
  }
  EXPECT_GT(interior, 0u);
  EXPECT_GT(boundary, 0u);
  // Euler-style count: 4 faces per tet = 2 x interior + boundary.
  EXPECT_EQ(4 * mesh.tetCount(), 2 * interior + boundary);
}

TEST(LatticeMesh, VisibilityKeyOrdersFaceNeighbours) {
  auto grid = randomSparseGrid(9, 0, 11, 0.06);
  const glm::dmat4 world = shearedRotated();
  const LatticeMesh mesh = buildLatticeMesh(*grid, 1.0, world);
  const glm::dmat4 latticeFromWorld = glm::inverse(mesh.worldFromLattice);
  std::vector<std::pair<size_t, size_t>> pairs;
  for (const auto& [f, info] : faceMap(mesh))
    if (info.tets.size() == 2) pairs.push_back({info.tets[0], info.tets[1]});
  ASSERT_GT(pairs.size(), 1000u);
  glm::dvec3 lo, hi;
  mesh.worldBounds(lo, hi);
  const glm::dvec3 centre = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<size_t> pick(0, pairs.size() - 1);
  size_t checked = 0;
  for (int e = 0; e < 200; ++e) {
    // Eyes inside the volume and up to 3x its size away.
    const double reach = e < 100 ? 1.0 : 3.0;
    const glm::dvec3 eye = centre + reach * half * glm::dvec3(u(rng), u(rng), u(rng));
    const glm::dvec3 eyeLattice(latticeFromWorld * glm::dvec4(eye, 1.0));
    for (int k = 0; k < 200; ++k) {
      const auto [t0, t1] = pairs[pick(rng)];
      const auto v0 = tetVerts(mesh, t0), v1 = tetVerts(mesh, t1);
      std::vector<uint32_t> shared;
      uint32_t only0 = 0;
      for (uint32_t a : v0) {
        if (std::find(v1.begin(), v1.end(), a) != v1.end()) shared.push_back(a);
        else only0 = a;
      }
      ASSERT_EQ(shared.size(), 3u);
      const glm::dvec3 a = mesh.vertexWorld(shared[0]), b = mesh.vertexWorld(shared[1]), c = mesh.vertexWorld(shared[2]);
      const glm::dvec3 n = glm::normalize(glm::cross(b - a, c - a));
      const double eyeSide = glm::dot(n, eye - a), side0 = glm::dot(n, mesh.vertexWorld(only0) - a);
      if (std::abs(eyeSide) < 1e-9) continue;
      // The tet on the eye's side is nearer; the other one is behind the shared face.
      const size_t nearTet = (eyeSide > 0) == (side0 > 0) ? t0 : t1;
      const size_t farTet = nearTet == t0 ? t1 : t0;
      const uint32_t kNear = latticeTetKey(eyeLattice, mesh.cells[nearTet / 6].cell, int(nearTet % 6), mesh.vertexDims);
      const uint32_t kFar = latticeTetKey(eyeLattice, mesh.cells[farTet / 6].cell, int(farTet % 6), mesh.vertexDims);
      ASSERT_GT(kFar, kNear) << "eye " << eyeLattice.x << " " << eyeLattice.y << " " << eyeLattice.z << " near tet " << nearTet
                             << " far tet " << farTet;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30000u);
}

TEST(LatticeMesh, VisibilityKeyClampShiftsUniformly) {
  // Eyes far outside the lattice (beyond the clamp): the cell-distance part (key / 4) equals that of an
  // eye just outside the lattice in the same octant, up to one constant.
  const glm::ivec3 dims(4, 5, 6);
  const glm::dvec3 eyeFar(-1e6, 2.5, 1e7), eyeNear(-0.5, 2.5, 6.5);
  for (int z = 0; z < dims.z - 1; ++z)
    for (int y = 0; y < dims.y - 1; ++y)
      for (int x = 0; x < dims.x - 1; ++x)
        for (int p = 0; p < 6; ++p) {
          const glm::ivec3 c(x, y, z);
          EXPECT_EQ(int64_t(latticeTetKey(eyeFar, c, p, dims) / 4) - int64_t(latticeTetKey(eyeNear, c, p, dims) / 4),
                    int64_t(latticeTetKey(eyeFar, {0, 0, 0}, 0, dims) / 4) -
                        int64_t(latticeTetKey(eyeNear, {0, 0, 0}, 0, dims) / 4));
        }
}

TEST(LatticeMesh, MaxTetEdgeAndBounds) {
  LatticeMesh mesh = buildLatticeMesh({1, 1, 1}, {1.0f}, glm::dmat4(1.0));
  EXPECT_NEAR(mesh.maxTetEdgeMetres(), std::sqrt(3.0), 1e-12);
  mesh = buildLatticeMesh({2, 1, 1}, {1.0f, 1.0f}, glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 2.0, 3.0)));
  EXPECT_NEAR(mesh.maxTetEdgeMetres(), std::sqrt(14.0), 1e-12);
  // Sheared: the longest of e_i, e_i + e_j, e_0 + e_1 + e_2 under the linear part.
  const glm::dmat4 w = shearedRotated();
  mesh = buildLatticeMesh({1, 1, 1}, {1.0f}, w);
  const glm::dmat3 l(w);
  double longest = 0.0;
  // Every one of the 7 non-zero corner offsets is an edge of some Kuhn tet.
  for (int m = 1; m < 8; ++m) longest = std::max(longest, glm::length(l * glm::dvec3(m & 1, (m >> 1) & 1, (m >> 2) & 1)));
  EXPECT_NEAR(mesh.maxTetEdgeMetres(), longest, 1e-12);
  // Bounds: exact over the vertices.
  glm::dvec3 lo, hi, blo(INFINITY), bhi(-INFINITY);
  mesh.worldBounds(lo, hi);
  for (uint32_t v = 0; v < mesh.vertexLattice.size(); ++v) blo = glm::min(blo, mesh.vertexWorld(v)), bhi = glm::max(bhi, mesh.vertexWorld(v));
  EXPECT_EQ(lo, blo);
  EXPECT_EQ(hi, bhi);
}

// The mesh's field trilinear between its lattice points (0 where there is no vertex) at world point w.
double trilinearAt(const LatticeMesh& mesh, const glm::dvec3& w) {
  const glm::dvec3 p = glm::dvec3(glm::inverse(mesh.worldFromLattice) * glm::dvec4(w, 1.0));
  std::map<Key3, float> value;
  for (size_t v = 0; v < mesh.vertexLattice.size(); ++v) value[zyx(mesh.vertexLattice[v])] = mesh.values[v];
  const glm::dvec3 fl = glm::floor(p), t = p - fl;
  double s = 0.0;
  for (int k = 0; k < 8; ++k) {
    const glm::ivec3 o(k & 1, (k >> 1) & 1, (k >> 2) & 1), q = glm::ivec3(fl) + o;
    auto it = value.find(zyx(q));
    if (it == value.end()) continue;
    s += (o.x ? t.x : 1.0 - t.x) * (o.y ? t.y : 1.0 - t.y) * (o.z ? t.z : 1.0 - t.z) * it->second;
  }
  return s;
}

// A volume's "refine": the same trilinear field on a finer lattice (docs/scene-format.md), in the same
// place, the old points' values kept; refine 1 is the mesh itself; a finer lattice beyond the budget is
// refused before it is allocated.
TEST(LatticeMesh, RefineKeepsTheTrilinearField) {
  const glm::ivec3 n(6, 5, 4);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<float> v(size_t(n.x) * n.y * n.z);
  for (float& x : v) x = u(rng) < 0.3 ? 0.0f : float(u(rng));
  const LatticeMesh coarse = buildLatticeMesh(n, v, shearedRotated());
  EXPECT_TRUE(sameMesh(refineLatticeMesh(coarse, 1, "c"), coarse));
  for (int r : {2, 3}) {
    const LatticeMesh fine = refineLatticeMesh(coarse, r, "c");
    checkStructure(fine);
    EXPECT_LE(fine.vertexDims.x, r * (coarse.vertexDims.x - 1) + 1);
    EXPECT_GT(fine.vertexLattice.size(), size_t(r * r) * coarse.vertexLattice.size()) << r;
    glm::dvec3 clo, chi, flo, fhi;
    coarse.worldBounds(clo, chi);
    fine.worldBounds(flo, fhi);
    // The fine mesh's points lie inside the coarse one's box (its zero ring is a fine voxel wide).
    for (int a = 0; a < 3; ++a) EXPECT_TRUE(flo[a] >= clo[a] - 1e-9 && fhi[a] <= chi[a] + 1e-9) << a;
    // The field at every coarse point and at random points anywhere in the box.
    double worst = 0.0;
    for (uint32_t i = 0; i < coarse.vertexLattice.size(); ++i) {
      const glm::dvec3 w = coarse.vertexWorld(i);
      worst = std::max(worst, std::abs(trilinearAt(fine, w) - coarse.values[i]));
    }
    for (int i = 0; i < 300; ++i) {
      const glm::dvec3 p(u(rng) * (coarse.vertexDims.x - 1), u(rng) * (coarse.vertexDims.y - 1), u(rng) * (coarse.vertexDims.z - 1));
      const glm::dvec3 w = glm::dvec3(coarse.worldFromLattice * glm::dvec4(p, 1.0));
      worst = std::max(worst, std::abs(trilinearAt(fine, w) - trilinearAt(coarse, w)));
    }
    EXPECT_LT(worst, 1e-6) << "refine " << r << " (float values: ~6e-8 of values up to 1)";
  }
  // 302 points along x, 8 times finer: 2409 > 2048.
  std::vector<float> line(302 * 3 * 3, 0.0f);
  line[1 + 302 * (1 + 3 * 1)] = line[300 + 302 * (1 + 3 * 1)] = 1.0f;
  const LatticeMesh wide = buildLatticeMesh({302, 3, 3}, line, glm::dmat4(1.0));
  try {
    (void)refineLatticeMesh(wide, 8, "volumes.0 (w.vdb)");
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("volumes.0 (w.vdb) refined 8 times"), std::string::npos) << m;
    EXPECT_NE(m.find("grid budget"), std::string::npos) << m;
  }
}

// Every source goes through loadSceneVolume, which applies "refine" after the budget and the checks.
TEST(LatticeMesh, ASceneVolumeIsRefinedOnLoad) {
  VolumeDesc d;
  d.procedural.enabled = true;
  d.procedural.size = 12;
  const LatticeMesh coarse = loadSceneVolume(d, 0);
  d.refine = 2;
  const LatticeMesh fine = loadSceneVolume(d, 0);
  EXPECT_EQ(fine.maxValue(), coarse.maxValue());
  EXPECT_TRUE(sameMesh(fine, refineLatticeMesh(coarse, 2, "procedural cumulus")));
}

}  // namespace
}  // namespace nebel
