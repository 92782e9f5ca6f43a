// The view-dependent tet hierarchy (volume/tet_hierarchy.h): the full hierarchy's structure and nesting,
// exactness at lodError 0, conformity, back-to-front order, LOD behaviour and odd grid sizes.
#include "core/error.h"
#include "volume/kuhn.h"
#include "volume/tet_hierarchy.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <random>

namespace nebel {
namespace {

struct Grid {
  glm::ivec3 dims{0};
  std::vector<float> values;
};

Grid makeGrid(const glm::ivec3& dims, const std::function<double(double, double, double)>& fn) {
  Grid g;
  g.dims = dims;
  g.values.resize(size_t(dims.x) * size_t(dims.y) * size_t(dims.z));
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        g.values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z))] = float(fn(x, y, z));
  return g;
}

// A smooth random-ish field: a sum of random plane waves, clipped at 0 so it has flat (zero) regions.
Grid smoothNoise(const glm::ivec3& dims, uint32_t seed, double frequency = 0.25, double clip = 0.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct Wave {
    glm::dvec3 k;
    double phase, amp;
  };
  std::vector<Wave> waves;
  for (int i = 0; i < 6; ++i)
    waves.push_back({glm::dvec3(u(rng), u(rng), u(rng)) * frequency, 3.0 * u(rng), 0.5 + 0.5 * u(rng)});
  return makeGrid(dims, [&](double x, double y, double z) {
    double s = 0.0;
    for (const Wave& w : waves) s += w.amp * std::sin(glm::dot(w.k, glm::dvec3(x, y, z)) + w.phase);
    return std::max(0.0, 0.3 + 0.25 * s - clip);
  });
}

glm::dmat4 shearedRotated() {
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(3.0, -2.0, 7.5));
  m = glm::rotate(m, 0.7, glm::normalize(glm::dvec3(1.0, 2.0, -0.5)));
  glm::dmat4 shear(1.0);
  shear[1][0] = 0.4;
  shear[2][1] = -0.3;
  return m * shear * glm::scale(glm::dmat4(1.0), glm::dvec3(0.5, 1.25, 2.0));
}

LodView viewAt(const glm::dvec3& eyeLattice, const glm::dmat4& worldFromLattice = glm::dmat4(1.0), double focal = 1000.0) {
  LodView v;
  v.eyeLattice = eyeLattice;
  v.worldFromLattice = worldFromLattice;
  v.focalPixels = focal;
  return v;
}

glm::dvec3 P(uint32_t v) { return glm::dvec3(unpackLattice(v)); }

double length2(const glm::ivec3& a, const glm::ivec3& b) { return glm::dot(glm::dvec3(a - b), glm::dvec3(a - b)); }

// The renderer's field: the Kuhn split 0 -> 7 of every unit cube (LatticeMesh), 0 outside the grid.
double kuhnField(const Grid& g, const glm::dvec3& p) {
  const glm::ivec3 c = glm::ivec3(glm::floor(p));
  const double u[3] = {p.x - c.x, p.y - c.y, p.z - c.z};
  int o[3] = {0, 1, 2};
  std::sort(o, o + 3, [&](int i, int j) { return u[i] > u[j]; });
  glm::ivec3 q = c;
  double f = (1.0 - u[o[0]]) * latticeValue(g.dims, g.values, q);
  for (int k = 0; k < 3; ++k) {
    q[o[k]] += 1;
    f += (k < 2 ? u[o[k]] - u[o[k + 1]] : u[o[2]]) * latticeValue(g.dims, g.values, q);
  }
  return f;
}

int64_t det6(const LodTet& t) {  // 6 x signed volume, exact
  const glm::i64vec3 a(unpackLattice(t.v[0])), b(unpackLattice(t.v[1])), c(unpackLattice(t.v[2])), d(unpackLattice(t.v[3]));
  const glm::i64vec3 e1 = b - a, e2 = c - a, e3 = d - a;
  return e1.x * (e2.y * e3.z - e2.z * e3.y) - e1.y * (e2.x * e3.z - e2.z * e3.x) + e1.z * (e2.x * e3.y - e2.y * e3.x);
}

struct Face {
  std::array<uint32_t, 3> key;  // sorted packed vertices
  uint32_t tet;
  uint32_t apex;  // the tet's fourth vertex
  bool operator<(const Face& o) const { return key != o.key ? key < o.key : tet < o.tet; }
};

std::vector<Face> facesOf(const std::vector<LodTet>& tets) {
  std::vector<Face> faces;
  faces.reserve(tets.size() * 4);
  for (uint32_t i = 0; i < tets.size(); ++i)
    for (int skip = 0; skip < 4; ++skip) {
      Face f;
      int n = 0;
      for (int j = 0; j < 4; ++j)
        if (j != skip) f.key[size_t(n++)] = tets[i].v[j];
      std::sort(f.key.begin(), f.key.end());
      f.tet = i;
      f.apex = tets[i].v[skip];
      faces.push_back(f);
    }
  std::sort(faces.begin(), faces.end());
  return faces;
}

bool onBoundary(const std::array<uint32_t, 3>& key, const glm::ivec3& padded) {
  const glm::ivec3 a = unpackLattice(key[0]), b = unpackLattice(key[1]), c = unpackLattice(key[2]);
  for (int ax = 0; ax < 3; ++ax)
    for (int side : {0, padded[ax] - 1})
      if (a[ax] == side && b[ax] == side && c[ax] == side) return true;
  return false;
}

// Conformity: every face is shared by exactly one other tet (lying on its other side) or lies on the
// box; total volume = the box's; the stats' distinct active vertices = distinct vertices - root corners.
void checkConforming(const TetHierarchy& h, const std::vector<LodTet>& tets, const LodStats& stats) {
  ASSERT_EQ(stats.tets, tets.size());
  const glm::ivec3 padded = h.paddedDims();
  int64_t volume6 = 0;
  for (const LodTet& t : tets) {
    const int64_t d = det6(t);
    ASSERT_NE(d, 0) << "degenerate tet";
    volume6 += std::abs(d);
    for (uint32_t v : t.v) {
      const glm::ivec3 p = unpackLattice(v);
      ASSERT_TRUE(p.x < padded.x && p.y < padded.y && p.z < padded.z);
    }
  }
  EXPECT_EQ(volume6, 6 * int64_t(padded.x - 1) * int64_t(padded.y - 1) * int64_t(padded.z - 1));
  const std::vector<Face> faces = facesOf(tets);
  size_t unmatched = 0, overlaps = 0, multiple = 0;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i;
    while (j < faces.size() && faces[j].key == faces[i].key) ++j;
    if (j - i == 1) {
      unmatched += !onBoundary(faces[i].key, padded);
    } else if (j - i == 2) {
      // The two apexes on opposite sides of the face.
      const glm::dvec3 a = P(faces[i].key[0]), b = P(faces[i].key[1]), c = P(faces[i].key[2]);
      const glm::dvec3 n = glm::cross(b - a, c - a);  // exact: small integers
      const double s0 = glm::dot(n, P(faces[i].apex) - a);
      const double s1 = glm::dot(n, P(faces[i + 1].apex) - a);
      overlaps += (s0 > 0) == (s1 > 0);
      overlaps += onBoundary(faces[i].key, padded);
    } else {
      ++multiple;
    }
    i = j;
  }
  EXPECT_EQ(unmatched, 0u) << "faces without a neighbour inside the box (cracks or T-junctions)";
  EXPECT_EQ(overlaps, 0u);
  EXPECT_EQ(multiple, 0u);
  std::vector<uint32_t> vertices;
  vertices.reserve(tets.size() * 4);
  for (const LodTet& t : tets) vertices.insert(vertices.end(), t.v, t.v + 4);
  std::sort(vertices.begin(), vertices.end());
  vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
  const glm::ivec3 r = h.rootCubes();
  EXPECT_EQ(stats.activeVertices, vertices.size() - size_t(r.x + 1) * size_t(r.y + 1) * size_t(r.z + 1));
}

size_t unmatchedFaces(const TetHierarchy& h, const std::vector<LodTet>& tets) {
  const std::vector<Face> faces = facesOf(tets);
  size_t unmatched = 0;
  for (size_t i = 0; i < faces.size(); ++i) {
    const bool prev = i > 0 && faces[i - 1].key == faces[i].key, next = i + 1 < faces.size() && faces[i + 1].key == faces[i].key;
    unmatched += !prev && !next && !onBoundary(faces[i].key, h.paddedDims());
  }
  return unmatched;
}

// Back to front: for every face shared by two tets, the one behind it (the eye on the other's side)
// comes first. Returns the number of violations (and the number of pairs checked).
size_t orderViolations(const std::vector<LodTet>& tets, const glm::dvec3& eye, size_t* pairs = nullptr) {
  const std::vector<Face> faces = facesOf(tets);
  size_t bad = 0, checked = 0;
  for (size_t i = 0; i + 1 < faces.size(); ++i) {
    if (faces[i].key != faces[i + 1].key) continue;
    const glm::dvec3 a = P(faces[i].key[0]), b = P(faces[i].key[1]), c = P(faces[i].key[2]);
    const glm::dvec3 n = glm::cross(b - a, c - a);  // exact: small integers
    const double sEye = glm::dot(n, eye - a);
    if (sEye == 0.0) continue;  // the eye on the face's plane: no ray passes through both
    const double s0 = glm::dot(n, P(faces[i].apex) - a);
    // faces[i].tet is in front iff it lies on the eye's side; the one behind must come first.
    const uint32_t front = (s0 > 0.0) == (sEye > 0.0) ? faces[i].tet : faces[i + 1].tet;
    const uint32_t back = front == faces[i].tet ? faces[i + 1].tet : faces[i].tet;
    bad += back > front;
    ++checked;
  }
  if (pairs) *pairs = checked;
  return bad;
}

// Point location over emitted tets: a bucket per unit cell of the padded box.
class TetLocator {
 public:
  TetLocator(const std::vector<LodTet>& tets, const glm::ivec3& padded) : tets_(tets), cells_(padded - 1) {
    start_.assign(size_t(cells_.x) * cells_.y * cells_.z + 1, 0);
    auto forCells = [&](const LodTet& t, auto&& fn) {
      glm::ivec3 lo(INT32_MAX), hi(INT32_MIN);
      for (uint32_t v : t.v) lo = glm::min(lo, unpackLattice(v)), hi = glm::max(hi, unpackLattice(v));
      for (int z = lo.z; z < hi.z; ++z)
        for (int y = lo.y; y < hi.y; ++y)
          for (int x = lo.x; x < hi.x; ++x) fn(cell(x, y, z));
    };
    for (const LodTet& t : tets) forCells(t, [&](size_t c) { ++start_[c + 1]; });
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    ids_.resize(start_.back());
    std::vector<size_t> fill(start_.begin(), start_.end() - 1);
    for (uint32_t i = 0; i < tets.size(); ++i) forCells(tets[i], [&](size_t c) { ids_[fill[c]++] = i; });
  }
  // The tet containing p and its barycentric coordinates; -1 if none.
  int locate(const glm::dvec3& p, double bary[4]) const {
    const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(p)), glm::ivec3(0), cells_ - 1);
    for (size_t k = start_[cell(c.x, c.y, c.z)]; k < start_[cell(c.x, c.y, c.z) + 1]; ++k) {
      const LodTet& t = tets_[ids_[k]];
      const glm::dvec3 a = P(t.v[0]);
      const glm::dmat3 m(P(t.v[1]) - a, P(t.v[2]) - a, P(t.v[3]) - a);
      const glm::dvec3 l = glm::inverse(m) * (p - a);
      const double b0 = 1.0 - l.x - l.y - l.z;
      if (b0 >= -1e-9 && l.x >= -1e-9 && l.y >= -1e-9 && l.z >= -1e-9) {
        bary[0] = b0, bary[1] = l.x, bary[2] = l.y, bary[3] = l.z;
        return int(ids_[k]);
      }
    }
    return -1;
  }

 private:
  size_t cell(int x, int y, int z) const { return size_t(x) + size_t(cells_.x) * (size_t(y) + size_t(cells_.y) * size_t(z)); }
  const std::vector<LodTet>& tets_;
  glm::ivec3 cells_;
  std::vector<size_t> start_;
  std::vector<uint32_t> ids_;
};

// The emitted mesh's linear interpolation vs lodLeafField at random points of the grid box; returns the
// largest difference relative to fmax, and (optionally) the largest difference to the Kuhn field.
double fieldError(const Grid& g, const TetHierarchy& h, const std::vector<LodTet>& tets, int samples, uint32_t seed,
                  double* kuhnDifference = nullptr) {
  TetLocator locator(tets, h.paddedDims());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0, kuhn = 0.0;
  for (int s = 0; s < samples; ++s) {
    const glm::dvec3 p(u(rng) * (g.dims.x - 1), u(rng) * (g.dims.y - 1), u(rng) * (g.dims.z - 1));
    double bary[4];
    const int t = locator.locate(p, bary);
    EXPECT_GE(t, 0) << "no tet contains " << p.x << " " << p.y << " " << p.z;
    if (t < 0) return 1e30;
    double f = 0.0;
    for (int j = 0; j < 4; ++j) f += bary[j] * latticeValue(g.dims, g.values, unpackLattice(tets[size_t(t)].v[j]));
    worst = std::max(worst, std::abs(f - lodLeafField(g.dims, g.values, p)));
    kuhn = std::max(kuhn, std::abs(f - kuhnField(g, p)));
  }
  const double fmax = std::max<double>(h.maxAbsValue(), 1e-30);
  if (kuhnDifference) *kuhnDifference = kuhn / fmax;
  return worst / fmax;
}

// The full hierarchy, walked independently of select(): Maubach bisection of every root tet to the
// unit cubes. visit(tet vertices, tag, split vertex, children's split vertices (or none at leaves)).
void walkFullHierarchy(const TetHierarchy& h,
                       const std::function<void(const glm::ivec3 (&)[4], int, bool, const glm::ivec3&)>& visit) {
  const int S = h.rootSize();
  const glm::ivec3 r = h.rootCubes();
  std::function<void(const glm::ivec3 (&)[4], int)> rec = [&](const glm::ivec3 (&v)[4], int k) {
    const glm::ivec3 d = v[k] - v[0];
    const bool leaf = k == 3 && std::abs(d.x) == 1;
    const glm::ivec3 m = (v[0] + v[k]) / 2;
    visit(v, k, leaf, m);
    if (leaf) return;
    glm::ivec3 c1[4] = {v[0], v[1], v[2], v[3]}, c2[4] = {v[0], v[1], v[2], v[3]};
    c1[k] = m;
    for (int j = 0; j < k; ++j) c2[j] = v[j + 1];
    c2[k] = m;
    const int nk = k > 1 ? k - 1 : 3;
    rec(c1, nk);
    rec(c2, nk);
  };
  for (int z = 0; z < r.z; ++z)
    for (int y = 0; y < r.y; ++y)
      for (int x = 0; x < r.x; ++x)
        for (int p = 0; p < 6; ++p) {
          glm::ivec3 v[4];
          for (int j = 0; j < 4; ++j) {
            const int c = kuhnCorner(p, j);
            v[j] = glm::ivec3(x, y, z) * S + S * glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1);
          }
          rec(v, 3);
        }
}

TEST(TetHierarchy, FullHierarchyIsLongestEdgeNestedAndEndsInUnitCubes) {
  // Random values (nothing is flat, no padding), 3 x 2 x 2 root cubes of 4.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.1, 1.0);
  const Grid g = makeGrid({13, 9, 9}, [&](double, double, double) { return u(rng); });
  const TetHierarchy h(g.dims, g.values, {.rootSize = 4});
  ASSERT_EQ(h.rootCubes(), glm::ivec3(3, 2, 2));
  ASSERT_EQ(h.paddedDims(), glm::ivec3(13, 9, 9));
  size_t leaves = 0, inner = 0, level3 = 0;
  std::map<std::array<int, 3>, int> diamond;  // split vertex -> tets splitting it
  walkFullHierarchy(h, [&](const glm::ivec3(&v)[4], int k, bool leaf, const glm::ivec3& m) {
    if (leaf) {
      ++leaves;
      // A unit cube's tet, its diagonal v0-v3 from the all-even to the all-odd corner.
      glm::ivec3 lo = glm::min(glm::min(v[0], v[1]), glm::min(v[2], v[3]));
      glm::ivec3 hi = glm::max(glm::max(v[0], v[1]), glm::max(v[2], v[3]));
      EXPECT_EQ(hi - lo, glm::ivec3(1));
      const glm::ivec3 e = (v[0] % 2 == glm::ivec3(0)) ? v[0] : v[3], o = e == v[0] ? v[3] : v[0];
      EXPECT_EQ(e % 2, glm::ivec3(0));
      EXPECT_EQ(o % 2, glm::ivec3(1));
      return;
    }
    ++inner;
    // The split edge is the unique longest edge; the tag is the vertex's type.
    const double split = length2(v[0], v[k]);
    int longest = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) {
        EXPECT_LE(length2(v[i], v[j]), split);
        longest += length2(v[i], v[j]) == split;
      }
    EXPECT_EQ(longest, 1);
    EXPECT_EQ(h.splitTag(m), k);
    ++diamond[{m.x, m.y, m.z}];
    // Own error <= nested error; the children's errors and spheres nest strictly inside.
    const double own = std::abs(latticeValue(g.dims, g.values, m) -
                                0.5 * (latticeValue(g.dims, g.values, v[0]) + latticeValue(g.dims, g.values, v[k]))) /
                       h.maxAbsValue();
    EXPECT_GE(h.error(m), own * (1.0 - 1e-7));
    glm::ivec3 c1[4] = {v[0], v[1], v[2], v[3]}, c2[4] = {v[0], v[1], v[2], v[3]};
    c1[k] = m;
    for (int j = 0; j < k; ++j) c2[j] = v[j + 1];
    c2[k] = m;
    const int nk = k > 1 ? k - 1 : 3;
    for (const auto* c : {&c1, &c2}) {
      const glm::ivec3 d = (*c)[nk] - (*c)[0];
      if (nk == 3 && std::abs(d.x) == 1) continue;
      const glm::ivec3 cm = ((*c)[0] + (*c)[nk]) / 2;
      EXPECT_LE(h.error(cm), h.error(m));
      EXPECT_LT(std::sqrt(length2(cm, m)) + h.radius(cm), h.radius(m) - 1e-3);
    }
    // The sphere holds the tet.
    for (int j = 0; j < 4; ++j) EXPECT_LE(std::sqrt(length2(v[j], m)), h.radius(m));
    level3 += k == 3 && std::abs(v[3].x - v[0].x) == h.rootSize() / 2;
  });
  const int64_t cells = 12 * 8 * 8;
  EXPECT_EQ(leaves, size_t(6 * cells));
  EXPECT_EQ(inner, leaves - h.rootTetCount());
  EXPECT_EQ(level3, size_t(6 * cells / 8));  // after 3 levels: the 6 tets of each half-size cube
  // Diamonds: 6 tets per cube centre, 4 (2 on the box) per face centre, 8 (4, 2) per edge midpoint.
  for (const auto& [p, n] : diamond) {
    const glm::ivec3 m(p[0], p[1], p[2]);
    const int tag = h.splitTag(m);
    int onBox = 0;
    for (int a = 0; a < 3; ++a) onBox += m[a] == 0 || m[a] == h.paddedDims()[a] - 1;
    const int expected = tag == 3 ? 6 : tag == 2 ? (onBox ? 2 : 4) : 8 >> onBox;
    EXPECT_EQ(n, expected) << m.x << "," << m.y << "," << m.z;
  }
  // Lattice points = root corners + split vertices.
  EXPECT_EQ(diamond.size() + 4 * 3 * 3, size_t(13 * 9 * 9));
  // The nested errors of a select at lodError 0 on this (nowhere linear) field: full resolution.
  std::vector<LodTet> out;
  const LodStats s = h.select(viewAt({-5, 3, 4}), 0.0, out);
  EXPECT_EQ(s.tets, leaves);
  EXPECT_EQ(s.splits, inner);
}

// Test 1: lodError 0 reproduces the leaves' field; flat (linear) regions stay coarse.
TEST(TetHierarchy, ZeroErrorReproducesTheFullResolutionField) {
  // Exactly linear (dyadic values, so midpoints are exact) plus a compact bump and a clipped wave.
  const Grid g = makeGrid({21, 19, 14}, [](double x, double y, double z) {
    double f = (x + 2.0 * y + 3.0 * z) / 64.0;
    const double r2 = (x - 12) * (x - 12) + (y - 9) * (y - 9) + (z - 6) * (z - 6);
    if (r2 < 20.0) f += 0.7 * (1.0 - r2 / 20.0) * (1.0 - r2 / 20.0);
    if (x < 6) f += 0.3 * std::max(0.0, std::sin(0.9 * y + 0.4 * z));
    return f;
  });
  const TetHierarchy h(g.dims, g.values);
  EXPECT_EQ(h.rootSize(), 32);
  std::vector<LodTet> out;
  for (const glm::dmat4& world : {glm::dmat4(1.0), shearedRotated()}) {
    const LodStats s = h.select(viewAt({40.0, -7.0, 3.5}, world, 800.0), 0.0, out);
    checkConforming(h, out, s);
    double kuhn = 0.0;
    const double err = fieldError(g, h, out, 4000, 11, &kuhn);
    EXPECT_LT(err, 1e-5);
    // Coarse where linear: far fewer tets than the 6 x 32^3 of full resolution.
    EXPECT_LT(s.tets, size_t(6 * 32 * 32 * 32 / 2));
    // The limitation in the header: inside non-linear cells the leaves' split differs from LatticeMesh's.
    EXPECT_GT(kuhn, 1e-3);
    std::printf("lodError 0: %zu tets (full resolution 196608), max |leaf - Kuhn field| = %.4f fmax\n", s.tets, kuhn);
  }
  // Where the field is linear the two splits agree: a linear grid gives only the root tets in the
  // grid's interior and equals the Kuhn field everywhere in the box.
  const Grid lin = makeGrid({33, 33, 33}, [](double x, double y, double z) { return (x + 2.0 * y + 3.0 * z) / 64.0; });
  const TetHierarchy hl(lin.dims, lin.values);
  const LodStats sl = hl.select(viewAt({16, 16, 16}), 0.0, out);
  EXPECT_EQ(sl.tets, 6u);
  double kuhn = 0.0;
  EXPECT_LT(fieldError(lin, hl, out, 500, 3, &kuhn), 1e-6);
  EXPECT_LT(kuhn, 1e-6);
}

// Test 2 on a rough field (white noise on a smooth base: fine levels err as much as coarse ones, so
// only the nesting of errors and spheres keeps the mesh conforming), many eyes near the grid.
TEST(TetHierarchy, ConformingOnRoughField) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Grid g = makeGrid({17, 17, 17}, [&](double x, double, double) { return 0.2 + 0.02 * x + 0.5 * u(rng) * u(rng) * u(rng); });
  const TetHierarchy h(g.dims, g.values, {.rootSize = 8});
  std::vector<LodTet> out;
  std::uniform_real_distribution<double> e(-8.0, 24.0);
  // Near eyes (the distance term varies across the grid) and far ones (the error term decides).
  for (int i = 0; i < 16; ++i) {
    const glm::dvec3 eye = i < 8 ? glm::dvec3(e(rng), e(rng), e(rng)) : glm::dvec3(8.0) + 20.0 * glm::dvec3(e(rng), e(rng), e(rng));
    for (double lodError : {1.0, 4.0, 30.0}) {
      SCOPED_TRACE(testing::Message() << "eye " << eye.x << "," << eye.y << "," << eye.z << " lodError " << lodError);
      const LodStats s = h.select(viewAt(eye, glm::dmat4(1.0), 1000.0 / std::sqrt(1.0 + glm::dot(eye, eye))), lodError, out);
      checkConforming(h, out, s);
    }
  }
  // The check itself can fail: bisect one inner tet of the last mesh at its longest edge (a T-junction).
  for (LodTet& t : out) {
    glm::ivec3 v[4];
    for (int j = 0; j < 4; ++j) v[j] = unpackLattice(t.v[j]);
    int bi = 0, bj = 1;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j)
        if (length2(v[i], v[j]) > length2(v[bi], v[bj])) bi = i, bj = j;
    const glm::ivec3 m = (v[bi] + v[bj]) / 2;
    if (m * 2 != v[bi] + v[bj] || glm::any(glm::equal(m, glm::ivec3(0))) || glm::any(glm::equal(m, h.paddedDims() - 1))) continue;
    LodTet second = t;
    t.v[bi] = packLattice(m);
    second.v[bj] = packLattice(m);
    out.push_back(second);
    break;
  }
  EXPECT_GT(unmatchedFaces(h, out), 0u);
}

// Test 2: no cracks or T-junctions, full volume, for several eyes, errors and maps (and a frustum).
TEST(TetHierarchy, ConformingForAnyViewAndError) {
  const Grid g = smoothNoise({26, 23, 17}, 5, 0.3, 0.05);
  for (int rootSize : {0, 8}) {
    const TetHierarchy h(g.dims, g.values, {.rootSize = rootSize});
    std::vector<LodTet> out;
    const std::pair<glm::dvec3, glm::dmat4> views[] = {
        {{-20.0, 13.0, 9.0}, glm::dmat4(1.0)},
        {{15.2, 13.7, 10.1}, glm::dmat4(1.0)},
        {{70.0, 80.0, -40.0}, shearedRotated()},
        {{8.0, 8.0, 3.3}, glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1.0, 4.0))},
    };
    for (const auto& [eye, world] : views)
      for (double lodError : {0.0, 1.0, 10.0}) {
        SCOPED_TRACE(testing::Message() << "root " << h.rootSize() << " eye " << eye.x << "," << eye.y << ","
                                        << eye.z << " lodError " << lodError);
        const LodStats s = h.select(viewAt(eye, world, 600.0), lodError, out);
        checkConforming(h, out, s);
      }
    // A frustum looking at one corner: spheres outside stay coarse, the mesh stays conforming.
    LodView v = viewAt({-10.0, -10.0, -10.0});
    const glm::dvec3 dir = glm::normalize(glm::dvec3(1.0, 1.0, 0.2));
    v.frustumPlanes = {glm::dvec4(dir, -glm::dot(dir, v.eyeLattice) - 25.0), glm::dvec4(-dir, glm::dot(dir, v.eyeLattice) + 60.0),
                       glm::dvec4(0, 0, 0, 1), glm::dvec4(0, 0, 0, 1), glm::dvec4(0, 0, 0, 1), glm::dvec4(0, 0, 0, 1)};
    const LodStats culled = h.select(v, 0.0, out);
    checkConforming(h, out, culled);
    const LodStats all = h.select(viewAt(v.eyeLattice), 0.0, out);
    EXPECT_LT(culled.tets, all.tets);
    EXPECT_GT(culled.tets, h.rootTetCount());
  }
}

// Test 3: back-to-front order for eyes outside, inside, on lattice planes and on root-cube planes.
TEST(TetHierarchy, EmittedBackToFront) {
  const Grid g = smoothNoise({25, 22, 18}, 9, 0.35, 0.0);
  for (int rootSize : {0, 4}) {
    const TetHierarchy h(g.dims, g.values, {.rootSize = rootSize});
    std::vector<LodTet> out;
    const glm::dvec3 eyes[] = {
        {-30.0, 12.3, 9.1},    // outside, one side
        {45.0, 40.0, 33.0},    // outside, beyond the far corner
        {13.37, 11.1, 8.6},    // inside
        {8.0, 11.3, 7.7},      // on a lattice plane (and a root-cube plane for root 4 and 8)
        {12.0, 12.0, 6.25},    // on two lattice planes and a diagonal plane x = y
        {16.0, 16.0, 16.0},    // a lattice point (a root corner for root 4 and 16)
        {3.5, -0.5, 40.0},     // outside, on half-integer planes
    };
    for (const glm::dvec3& eye : eyes)
      for (double lodError : {0.0, 2.0}) {
        const LodStats s = h.select(viewAt(eye, shearedRotated(), 700.0), lodError, out);
        size_t pairs = 0;
        EXPECT_EQ(orderViolations(out, eye, &pairs), 0u)
            << "root " << h.rootSize() << " eye " << eye.x << "," << eye.y << "," << eye.z << " lodError " << lodError;
        EXPECT_GT(pairs, s.tets);  // most faces are inner faces
      }
    // The check itself can fail: the reversed output has a violation for every pair.
    h.select(viewAt(eyes[0]), 0.0, out);
    std::reverse(out.begin(), out.end());
    size_t pairs = 0;
    EXPECT_EQ(orderViolations(out, eyes[0], &pairs), pairs);
  }
}

// Test 4: LOD behaviour: distance, error threshold, monotonicity, the empty grid.
TEST(TetHierarchy, LevelOfDetailFollowsDistanceAndError) {
  const Grid g = smoothNoise({65, 65, 65}, 21, 0.3, 0.0);
  const TetHierarchy h(g.dims, g.values);
  EXPECT_EQ(h.rootSize(), 64);
  std::vector<LodTet> out;
  const double focal = lodFocalPixels(45.0, 1000);
  const glm::dvec3 centre(32.0), dir = glm::normalize(glm::dvec3(1.0, 0.4, 0.7));
  auto tetsAt = [&](double distance, double lodError) {
    return h.select(viewAt(centre + distance * dir, glm::dmat4(1.0), focal), lodError, out).tets;
  };
  const size_t near = tetsAt(100.0, 2.0), far = tetsAt(400.0, 2.0);
  std::printf("65^3: %zu tets at 100 m, %zu at 400 m (full resolution %d)\n", near, far, 6 * 64 * 64 * 64);
  EXPECT_LT(far * 4, near);
  EXPECT_GT(far, h.rootTetCount());
  size_t last = SIZE_MAX;
  for (double lodError : {0.0, 0.25, 1.0, 4.0, 16.0, 64.0}) {
    const size_t n = tetsAt(100.0, lodError);
    EXPECT_LE(n, last);
    last = n;
  }
  EXPECT_LT(tetsAt(100.0, 16.0) * 2, tetsAt(100.0, 2.0));
  // Radii and distances are measured in world metres: a uniform scale changes nothing (angles stay),
  // stretching z by 4 (the eye's world position scaled with it) refines more.
  const glm::dmat4 scale4 = glm::scale(glm::dmat4(1.0), glm::dvec3(4.0));
  EXPECT_EQ(h.select(viewAt(centre + 100.0 * dir, scale4, focal), 2.0, out).tets, near);
  const glm::dmat4 stretch = glm::scale(glm::dmat4(1.0), glm::dvec3(1.0, 1.0, 4.0));
  EXPECT_GT(h.select(viewAt(centre + 100.0 * dir, stretch, focal), 2.0, out).tets, near * 3 / 2);
  // The constant-zero grid: only the root tets, nothing active, for any eye and error.
  const Grid zero = makeGrid({40, 20, 33}, [](double, double, double) { return 0.0; });
  const TetHierarchy hz(zero.dims, zero.values);
  for (const glm::dvec3& eye : {glm::dvec3(10.0, 10.0, 10.0), glm::dvec3(-100.0, 5.0, 7.0)}) {
    const LodStats s = hz.select(viewAt(eye), 0.0, out);
    EXPECT_EQ(s.tets, hz.rootTetCount());
    EXPECT_EQ(s.activeVertices, 0u);
    checkConforming(hz, out, s);
  }
}

// Test 5: a non-cubic, non-power-of-two grid (the storm data's 28x28x23), and the root-size choice.
TEST(TetHierarchy, StormSizedGrid) {
  const Grid g = smoothNoise({28, 28, 23}, 33, 0.4, 0.1);
  for (int rootSize : {0, 8, 2}) {
    const TetHierarchy h(g.dims, g.values, {.rootSize = rootSize});
    SCOPED_TRACE(testing::Message() << "root " << h.rootSize());
    const glm::ivec3 roots = rootSize == 0 ? glm::ivec3(1) : rootSize == 8 ? glm::ivec3(4, 4, 3) : glm::ivec3(14, 14, 11);
    EXPECT_EQ(h.rootCubes(), roots);
    std::vector<LodTet> out;
    LodStats s = h.select(viewAt({14.0, -20.0, 11.0}, glm::dmat4(1.0), 500.0), 0.0, out);
    checkConforming(h, out, s);
    EXPECT_LT(fieldError(g, h, out, 1500, 17), 1e-5);
    EXPECT_EQ(orderViolations(out, {14.0, -20.0, 11.0}), 0u);
    s = h.select(viewAt({30.0, 31.0, 25.0}, shearedRotated(), 500.0), 1.0, out);
    checkConforming(h, out, s);
    EXPECT_EQ(orderViolations(out, {30.0, 31.0, 25.0}), 0u);
  }
  // Flat grids get several roots instead of padding to a cube.
  const std::vector<float> flat(size_t(256) * 32 * 256, 0.0f);
  const TetHierarchy hf({256, 32, 256}, flat);
  EXPECT_EQ(hf.rootSize(), 32);
  EXPECT_EQ(hf.rootCubes(), glm::ivec3(8, 1, 8));
  const std::vector<float> cube(size_t(128) * 128 * 128, 0.0f);
  EXPECT_EQ(TetHierarchy({128, 128, 128}, cube).rootCubes(), glm::ivec3(1));
}

// The parallel selection (frontier of subtrees, concatenated in order) equals the sequential one.
TEST(TetHierarchy, SameOutputForAnyThreadCount) {
  const Grid g = smoothNoise({40, 33, 29}, 41, 0.3, 0.05);
  const TetHierarchy h(g.dims, g.values, {.rootSize = 8});
  for (double lodError : {0.0, 1.5}) {
    const LodView v = viewAt({-12.0, 50.0, 14.5}, shearedRotated(), 900.0);
    std::vector<LodTet> one, many;
    LodStats s1, s2;
    {
      tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
      s1 = h.select(v, lodError, one);
    }
    {
      tbb::global_control four(tbb::global_control::max_allowed_parallelism, 4);
      s2 = h.select(v, lodError, many);
    }
    ASSERT_EQ(one.size(), many.size());
    EXPECT_TRUE(std::equal(one.begin(), one.end(), many.begin(),
                           [](const LodTet& a, const LodTet& b) { return std::equal(a.v, a.v + 4, b.v); }));
    EXPECT_EQ(s1.activeVertices, s2.activeVertices);
    EXPECT_EQ(s1.splits, s2.splits);
  }
}

TEST(TetHierarchy, RejectsBadInput) {
  const std::vector<float> v(64, 1.0f);
  EXPECT_THROW(TetHierarchy({4, 4, 5}, v), UserError);
  EXPECT_THROW(TetHierarchy({4, 4, 4}, v, {.rootSize = 3}), UserError);
  EXPECT_THROW(TetHierarchy({4, 4, 4}, v, {.rootSize = 2048}), UserError);
  const std::vector<float> wide(size_t(2048) * 2 * 2, 1.0f);
  EXPECT_THROW(TetHierarchy({2048, 2, 2}, wide), UserError);  // pads to 2049 points: beyond the packing
  const std::vector<float> deep(size_t(2) * 2 * 1024, 1.0f);
  EXPECT_THROW(TetHierarchy({2, 2, 1024}, deep), UserError);
  const std::vector<float> ok(size_t(2047) * 2 * 2, 1.0f);
  EXPECT_NO_THROW(TetHierarchy({2047, 2, 2}, ok));
}

// Timings (not a test): ./test_tet_hierarchy --gtest_also_run_disabled_tests --gtest_filter=*Timing*
TEST(TetHierarchy, DISABLED_Timing) {
  using Clock = std::chrono::steady_clock;
  for (int n : {64, 128}) {
    const Grid g = smoothNoise({n, n, n}, 3, 0.2, 0.05);
    auto t0 = Clock::now();
    const TetHierarchy h(g.dims, g.values);
    const double buildMs = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::printf("%d^3: build %.1f ms, state %.2f bytes per grid point\n", n, buildMs,
                double(h.stateBytes()) / double(g.values.size()));
    std::vector<LodTet> out;
    const double focal = lodFocalPixels(45.0, 1080);
    for (double distance : {1.0, 2.0, 4.0})
      for (double lodError : {0.5, 2.0, 8.0}) {
        const LodView v = viewAt(glm::dvec3(n / 2.0) + distance * n * glm::normalize(glm::dvec3(1.0, 0.5, 0.8)),
                                 glm::dmat4(1.0), focal);
        // The fastest of the runs within 300 ms (the machine may be shared), on 1 thread and on all.
        double best[2] = {1e30, 1e30};
        LodStats s;
        for (int all = 0; all < 2; ++all) {
          tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                      all ? size_t(tbb::this_task_arena::max_concurrency()) : 1);
          h.select(v, lodError, out);  // warm
          const auto start = Clock::now();
          do {
            const auto r0 = Clock::now();
            s = h.select(v, lodError, out);
            best[all] = std::min(best[all], std::chrono::duration<double, std::milli>(Clock::now() - r0).count());
          } while (Clock::now() - start < std::chrono::milliseconds(300));
        }
        std::printf("  distance %.0f x size, lodError %.1f px: %zu tets, %zu active; 1 thread %.2f ms (%.2f ms per 100k "
                    "tets), %d threads %.2f ms (%.2f ms per 100k tets)\n",
                    distance, lodError, s.tets, s.activeVertices, best[0], best[0] * 1e5 / double(s.tets),
                    tbb::this_task_arena::max_concurrency(), best[1], best[1] * 1e5 / double(s.tets));
      }
  }
}

}  // namespace
}  // namespace nebel
