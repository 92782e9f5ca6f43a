// The longest-edge bisection hierarchy: nested errors (a gather, finest level first) and the per-frame
// top-down selection in back-to-front order. Model and proofs: tet_hierarchy.h.
#include "volume/tet_hierarchy.h"

#include "core/error.h"
#include "volume/kuhn.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

namespace nebel {
namespace {

constexpr double kDelta = 1.0 / 64.0;
// rho by tag (index 1..3), the solution of the nesting inequalities in the header.
constexpr double kRho3 = 4.0 + 1.7320508075688772 + 6.0 * kDelta;
constexpr double kRho[4] = {0.0, kRho3 - 2.0 - 2.0 * kDelta, kRho3 - 1.0 - kDelta, kRho3};

// The largest padded box allowed: 1.5 x the cells + 64^3 points.
constexpr double kPadSlack = 1.5;
constexpr double kPadAllowance = 64.0 * 64.0 * 64.0;
constexpr int kMaxPacked[3] = {2047, 2047, 1023};

// err as bfloat16, rounded up (monotone, so max and nesting commute with it; > 0 stays > 0).
uint16_t encodeError(double e) {
  if (!(e > 0.0)) return 0;
  float f = float(e);
  if (double(f) < e) f = std::nextafter(f, std::numeric_limits<float>::infinity());
  const uint32_t bits = std::bit_cast<uint32_t>(f);
  return uint16_t(std::min<uint32_t>((bits + 0xFFFFu) >> 16, 0x7F80u));  // at most +Inf
}
float decodeError(uint16_t q) { return std::bit_cast<float>(uint32_t(q) << 16); }

int trailingZeros(int c) { return c == 0 ? 64 : std::countr_zero(unsigned(c)); }

// Largest singular value of a 3x3 matrix: sqrt of the largest eigenvalue of A^T A (trigonometric
// closed form for symmetric 3x3), inflated a little so it never falls below the true value.
double largestSingularValue(const glm::dmat3& a) {
  const glm::dmat3 g = glm::transpose(a) * a;
  const double p1 = g[0][1] * g[0][1] + g[0][2] * g[0][2] + g[1][2] * g[1][2];
  const double q = (g[0][0] + g[1][1] + g[2][2]) / 3.0;
  double lambda;
  if (p1 <= 1e-300) {
    lambda = std::max({g[0][0], g[1][1], g[2][2]});
  } else {
    const double p2 = (g[0][0] - q) * (g[0][0] - q) + (g[1][1] - q) * (g[1][1] - q) + (g[2][2] - q) * (g[2][2] - q) + 2.0 * p1;
    const double p = std::sqrt(p2 / 6.0);
    const glm::dmat3 b = (1.0 / p) * (g - q * glm::dmat3(1.0));
    const double r = std::clamp(glm::determinant(b) / 2.0, -1.0, 1.0);
    const double phi = std::acos(r) / 3.0;
    lambda = q + 2.0 * p * std::cos(phi);
  }
  // Frobenius norm bounds sigma_max from above: never exceed it, never fall below the estimate.
  const double frob = std::sqrt(g[0][0] + g[1][1] + g[2][2]);
  return std::min(std::sqrt(std::max(lambda, 0.0)) * (1.0 + 1e-9) + 1e-300, frob * (1.0 + 1e-12));
}

int chooseRootSize(const glm::ivec3& cells) {
  const double cellVolume = double(cells.x) * double(cells.y) * double(cells.z);
  const int maxCells = std::max({cells.x, cells.y, cells.z});
  int best = 0;
  for (int s = 2; s <= 1024; s *= 2) {
    bool fits = true;
    double volume = 1.0;
    for (int a = 0; a < 3; ++a) {
      const int padded = (cells[a] + s - 1) / s * s;
      fits &= padded <= kMaxPacked[a];
      volume *= double(padded + 1);
    }
    if (fits && (best == 0 || volume <= kPadSlack * cellVolume + kPadAllowance)) best = s;
    if (s >= maxCells) break;
  }
  return best;
}

struct Node {
  int v[4][3];
  int tag;   // Maubach's k: the split edge is v[0]-v[k]
  int span;  // per-axis extent of the split edge (2h; 1 at the leaves)
};

}  // namespace

double lodFocalPixels(double fovYDeg, int imageHeight) {
  return double(imageHeight) / (2.0 * std::tan(0.5 * fovYDeg * 3.14159265358979323846 / 180.0));
}

LodView makeLodView(const glm::dmat4& worldFromLattice, const glm::dvec3& eyeWorld, double fovYDeg, int imageHeight,
                    const std::array<glm::dvec4, 6>* frustumPlanes) {
  LodView view;
  view.worldFromLattice = worldFromLattice;
  view.eyeLattice = glm::dvec3(glm::inverse(worldFromLattice) * glm::dvec4(eyeWorld, 1.0));
  view.focalPixels = lodFocalPixels(fovYDeg, imageHeight);
  if (frustumPlanes) view.frustumPlanes = *frustumPlanes;
  return view;
}

float latticeValue(const glm::ivec3& dims, std::span<const float> values, const glm::ivec3& p) {
  if (p.x < 0 || p.y < 0 || p.z < 0 || p.x >= dims.x || p.y >= dims.y || p.z >= dims.z) return 0.0f;
  return values[size_t(p.x) + size_t(dims.x) * (size_t(p.y) + size_t(dims.y) * size_t(p.z))];
}

double lodLeafField(const glm::ivec3& dims, std::span<const float> values, const glm::dvec3& p) {
  // Reflect the unit cube so that its all-even corner is the local origin, then walk Freudenthal's path.
  glm::ivec3 origin, step;
  double u[3];
  for (int a = 0; a < 3; ++a) {
    const int c = int(std::floor(p[a]));
    const bool even = (c & 1) == 0;
    origin[a] = even ? c : c + 1;
    step[a] = even ? 1 : -1;
    u[a] = even ? p[a] - c : c + 1 - p[a];
  }
  int order[3] = {0, 1, 2};
  std::sort(order, order + 3, [&](int i, int j) { return u[i] > u[j]; });
  glm::ivec3 q = origin;
  double f = (1.0 - u[order[0]]) * latticeValue(dims, values, q);
  for (int k = 0; k < 3; ++k) {
    q[order[k]] += step[order[k]];
    const double w = k < 2 ? u[order[k]] - u[order[k + 1]] : u[order[2]];
    f += w * latticeValue(dims, values, q);
  }
  return f;
}

double TetHierarchy::radiusFactor(int tag) { return tag >= 1 && tag <= 3 ? kRho[tag] : 0.0; }

TetHierarchy::TetHierarchy(const glm::ivec3& dims, std::span<const float> values, const TetHierarchyOptions& options)
    : dims_(dims) {
  if (dims.x < 1 || dims.y < 1 || dims.z < 1) fail("tet hierarchy: grid dims {}x{}x{} must be >= 1", dims.x, dims.y, dims.z);
  const size_t count = size_t(dims.x) * size_t(dims.y) * size_t(dims.z);
  if (values.size() != count)
    fail("tet hierarchy: {} values for a {}x{}x{} grid ({} expected)", values.size(), dims.x, dims.y, dims.z, count);
  const glm::ivec3 cells = glm::max(dims - 1, glm::ivec3(1));
  if (options.rootSize != 0) {
    if (options.rootSize < 2 || options.rootSize > 1024 || !std::has_single_bit(unsigned(options.rootSize)))
      fail("tet hierarchy: rootSize {} is not a power of two in [2, 1024]", options.rootSize);
    rootSize_ = options.rootSize;
  } else {
    rootSize_ = chooseRootSize(cells);
    if (rootSize_ == 0) rootSize_ = 2;  // reported below
  }
  levels_ = std::countr_zero(unsigned(rootSize_));
  for (int a = 0; a < 3; ++a) {
    roots_[a] = (cells[a] + rootSize_ - 1) / rootSize_;
    padded_[a] = roots_[a] * rootSize_ + 1;
    if (padded_[a] - 1 > kMaxPacked[a])
      fail("tet hierarchy: a {}x{}x{} grid pads to {}x{}x{} points with root cubes of {}; the packed vertices hold "
           "at most 2048x2048x1024",
           dims.x, dims.y, dims.z, roots_.x * rootSize_ + 1, roots_.y * rootSize_ + 1, roots_.z * rootSize_ + 1,
           rootSize_);
  }
  for (float v : values) fmax_ = std::max(fmax_, std::abs(v));
  bricks_ = (padded_ + 3) / 4;
  err_.assign(size_t(bricks_.x) * size_t(bricks_.y) * size_t(bricks_.z) * 64, 0);
  if (fmax_ == 0.0f) return;
  const double invMax = 1.0 / double(fmax_);
  const glm::ivec3 P = padded_;
  auto f = [&](int x, int y, int z) -> double {
    if (x >= dims.x || y >= dims.y || z >= dims.z) return 0.0;
    return values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z))];
  };
  auto inside = [&](int x, int y, int z) { return x >= 0 && y >= 0 && z >= 0 && x < P.x && y < P.y && z < P.z; };

  // Finest level first; within a level edge midpoints (1 odd axis), face centres (2), cube centres (3):
  // each class reads only classes done before it, and writes only its own points.
  for (int t = 0; t < levels_; ++t) {
    const int h = 1 << t;
    for (int odd = 1; odd <= 3; ++odd) {
      for (int mask = 1; mask < 8; ++mask) {
        if (std::popcount(unsigned(mask)) != odd) continue;
        int first[3], n[3];
        for (int a = 0; a < 3; ++a) {
          first[a] = (mask >> a & 1) ? h : 0;
          n[a] = first[a] > P[a] - 1 ? 0 : (P[a] - 1 - first[a]) / (2 * h) + 1;
        }
        if (n[0] == 0 || n[1] == 0 || n[2] == 0) continue;
        const int dir[3] = {mask & 1, mask >> 1 & 1, mask >> 2 & 1};
        tbb::parallel_for(tbb::blocked_range<int>(0, n[2]), [&](const tbb::blocked_range<int>& r) {
          for (int iz = r.begin(); iz < r.end(); ++iz)
            for (int iy = 0; iy < n[1]; ++iy)
              for (int ix = 0; ix < n[0]; ++ix) {
                const int x = first[0] + 2 * h * ix, y = first[1] + 2 * h * iy, z = first[2] + 2 * h * iz;
                // The split edge m +- h d: below the roots a cube's diagonal (and so its face
                // diagonals) points from its parent's centre to its parent's corner, so d_a = +1 where
                // m_a = h mod 4h and -1 where m_a = 3h mod 4h; root cubes have d = (1, 1, 1).
                int d[3] = {dir[0], dir[1], dir[2]};
                if (odd >= 2 && 2 * h < rootSize_) {
                  const int c[3] = {x, y, z};
                  for (int a = 0; a < 3; ++a)
                    if (dir[a]) d[a] = (c[a] & (4 * h - 1)) == h ? 1 : -1;
                }
                const double mid = 0.5 * (f(x - h * d[0], y - h * d[1], z - h * d[2]) +
                                          f(x + h * d[0], y + h * d[1], z + h * d[2]));
                uint16_t e = encodeError(std::abs(f(x, y, z) - mid) * invMax);
                auto child = [&](int cx, int cy, int cz) {
                  if (inside(cx, cy, cz)) e = std::max(e, err_[index(cx, cy, cz)]);
                };
                if (odd == 3) {  // cube centre: the 6 face centres
                  for (int a = 0; a < 3; ++a)
                    for (int s = -1; s <= 1; s += 2)
                      child(x + s * h * (a == 0), y + s * h * (a == 1), z + s * h * (a == 2));
                } else if (odd == 2) {  // face centre: its 4 edge midpoints
                  for (int a = 0; a < 3; ++a)
                    if (dir[a])
                      for (int s = -1; s <= 1; s += 2)
                        child(x + s * h * (a == 0), y + s * h * (a == 1), z + s * h * (a == 2));
                } else if (h > 1) {  // edge midpoint: the 8 half-size cube centres around it
                  const int g = h / 2;
                  for (int c = 0; c < 8; ++c)
                    child(x + ((c & 1) ? g : -g), y + ((c & 2) ? g : -g), z + ((c & 4) ? g : -g));
                }
                err_[index(x, y, z)] = e;
              }
        });
      }
    }
  }
}

int TetHierarchy::splitTag(const glm::ivec3& p) const {
  if (p.x < 0 || p.y < 0 || p.z < 0 || p.x >= padded_.x || p.y >= padded_.y || p.z >= padded_.z) return 0;
  const int t = std::min({trailingZeros(p.x), trailingZeros(p.y), trailingZeros(p.z)});
  if (t >= levels_) return 0;
  return int(trailingZeros(p.x) == t) + int(trailingZeros(p.y) == t) + int(trailingZeros(p.z) == t);
}

float TetHierarchy::error(const glm::ivec3& p) const {
  if (splitTag(p) == 0) return 0.0f;
  return decodeError(err_[index(p.x, p.y, p.z)]);
}

double TetHierarchy::radius(const glm::ivec3& p) const {
  const int tag = splitTag(p);
  if (tag == 0) return 0.0;
  const int t = std::min({trailingZeros(p.x), trailingZeros(p.y), trailingZeros(p.z)});
  return kRho[tag] * double(1 << t);
}

namespace {

// Per-call constants of select().
struct SelectContext {
  const uint16_t* err = nullptr;
  glm::ivec3 bricks{0}, padded{0};
  glm::dmat3 A{1.0};
  glm::dvec3 eye{0.0};
  double sigma = 1.0, gain = 0.0;
  bool byError = false;
  struct Plane {
    glm::dvec3 n;  // lattice normal A^T n
    double d;      // dot(n, t) + d
    double len;    // |n| (world), to compare with world radii
  } planes[6];
  int planeCount = 0;
};

struct Counters {
  size_t splits = 0;
  size_t activeUnits = 0;  // diamond sizes in units of 1/24 (6 -> 4, 4 -> 6, 2 -> 12, 8 -> 3): exact distinct counts
};

size_t brickIndex(const glm::ivec3& bricks, int x, int y, int z) {
  const size_t brick = size_t(x >> 2) + size_t(bricks.x) * (size_t(y >> 2) + size_t(bricks.y) * size_t(z >> 2));
  return brick * 64 + size_t((x & 3) | (y & 3) << 2 | (z & 3) << 4);
}

// Is the node's split vertex m active? (m is written when the node is no leaf.)
inline bool isActive(const SelectContext& c, const Node& node, int m[3]) {
  const int span = node.span;
  if (span == 1) return false;
  const int* a = node.v[0];
  const int* b = node.v[node.tag];
  for (int i = 0; i < 3; ++i) m[i] = (a[i] + b[i]) >> 1;
  const uint16_t q = c.err[brickIndex(c.bricks, m[0], m[1], m[2])];
  if (q == 0) return false;
  const double R = kRho[node.tag] * 0.5 * double(span) * c.sigma;
  if (c.byError) {
    const glm::dvec3 w = c.A * (glm::dvec3(m[0], m[1], m[2]) - c.eye);
    const double limit = R * (1.0 + double(decodeError(q)) * c.gain);
    if (!(glm::dot(w, w) < limit * limit)) return false;
  }
  for (int i = 0; i < c.planeCount; ++i)
    if (c.planes[i].n.x * m[0] + c.planes[i].n.y * m[1] + c.planes[i].n.z * m[2] + c.planes[i].d < -R * c.planes[i].len)
      return false;
  return true;
}

inline void emit(const Node& node, std::vector<LodTet>& out) {
  LodTet tet;
  for (int j = 0; j < 4; ++j) tet.v[j] = packLattice(node.v[j][0], node.v[j][1], node.v[j][2]);
  out.push_back(tet);
}

// Bisects an active node at m: `far` (drawn first) and `near` (may alias nothing else). Counts the split.
[[gnu::always_inline]] inline void bisect(const SelectContext& c, const Node& node, const int m[3], Node& far,
                                          Node& near, Counters& counters) {
  const int k = node.tag;
  const int span = node.span;
  const int* a = node.v[0];
  ++counters.splits;
  // The diamond: 6 tets around a cube centre, 2 per cube (side span) around a face or edge; each of the
  // split vertex's even axes (m_i a multiple of span) on the box halves it.
  const int h = span >> 1;
  int halvings = 0;
  for (int i = 0; i < 3; ++i) halvings += int((m[i] & h) == 0 && (m[i] == 0 || m[i] == c.padded[i] - 1));
  counters.activeUnits += size_t(k == 3 ? 4 : k == 2 ? 6 : 3) << halvings;
  // The bisection plane through m and the two vertices off the split edge; is the eye on x0's side?
  const int o0 = k == 1 ? 2 : 1, o1 = k == 3 ? 2 : 3;
  const int p0[3] = {node.v[o0][0] - m[0], node.v[o0][1] - m[1], node.v[o0][2] - m[2]};
  const int p1[3] = {node.v[o1][0] - m[0], node.v[o1][1] - m[1], node.v[o1][2] - m[2]};
  const int64_t nx = int64_t(p0[1]) * p1[2] - int64_t(p0[2]) * p1[1];
  const int64_t ny = int64_t(p0[2]) * p1[0] - int64_t(p0[0]) * p1[2];
  const int64_t nz = int64_t(p0[0]) * p1[1] - int64_t(p0[1]) * p1[0];
  const int64_t sideA = nx * (a[0] - m[0]) + ny * (a[1] - m[1]) + nz * (a[2] - m[2]);
  const double sideEye = double(nx) * (c.eye.x - m[0]) + double(ny) * (c.eye.y - m[1]) + double(nz) * (c.eye.z - m[2]);
  const bool eyeOnA = sideEye != 0.0 && (sideEye > 0.0) == (sideA > 0);
  // Maubach's children: c1 keeps x0 (xk replaced by m), c2 = (x1..xk, m, x(k+1)..x3). The eye on x0's
  // side makes c1 the near one.
  Node& c1 = eyeOnA ? near : far;
  Node& c2 = eyeOnA ? far : near;
  for (int j = 0; j < 4; ++j) {
    const int* q1 = j == k ? m : node.v[j];
    const int* q2 = j < k ? node.v[j + 1] : q1;
    for (int i = 0; i < 3; ++i) {
      c1.v[j][i] = q1[i];
      c2.v[j][i] = q2[i];
    }
  }
  c1.tag = c2.tag = k > 1 ? k - 1 : 3;
  c1.span = c2.span = k > 1 ? span : span / 2;
}

// Depth first from `root`, far child first: appends the emitted tets to out.
[[gnu::flatten]] void traverse(const SelectContext& c, const Node& root, std::vector<Node>& stack,
                               std::vector<LodTet>& out, Counters& counters) {
  stack.clear();
  Node buffer[2];  // the current node and its far child, alternately
  int cur = 0;
  buffer[0] = root;
  for (;;) {
    Node& node = buffer[cur];
    int m[3];
    if (isActive(c, node, m)) {
      Node& far = buffer[cur ^ 1];
      Node& near = stack.emplace_back();
      bisect(c, node, m, far, near, counters);
      if (far.span > 1) {
        cur ^= 1;
        continue;
      }
      emit(far, out);  // both children are unit-cube leaves
      emit(near, out);
      stack.pop_back();
    } else {
      emit(node, out);
    }
    if (stack.empty()) return;
    node = stack.back();
    stack.pop_back();
  }
}

}  // namespace

size_t TetHierarchy::index(int x, int y, int z) const { return brickIndex(bricks_, x, y, z); }

LodStats TetHierarchy::select(const LodView& view, double lodErrorPixels, std::vector<LodTet>& out) const {
  NEBEL_CHECK(std::isfinite(view.focalPixels) && view.focalPixels > 0.0, "focal {}", view.focalPixels);
  out.clear();
  SelectContext c;
  c.err = err_.data();
  c.bricks = bricks_;
  c.padded = padded_;
  c.A = glm::dmat3(view.worldFromLattice);
  c.sigma = largestSingularValue(c.A);
  c.byError = lodErrorPixels > 0.0;
  c.gain = c.byError ? view.focalPixels / lodErrorPixels : 0.0;
  c.eye = view.eyeLattice;
  // Frustum planes in lattice coordinates: dot(A^T n, p) + (dot(n, t) + d) >= -R_world |n|.
  const glm::dvec3 t(view.worldFromLattice[3]);
  for (const glm::dvec4& pl : view.frustumPlanes) {
    const glm::dvec3 n(pl);
    if (n == glm::dvec3(0.0) && pl.w >= 0.0) continue;
    c.planes[c.planeCount++] = {glm::transpose(c.A) * n, glm::dot(n, t) + pl.w, glm::length(n)};
  }

  // The root tets in order. Root cubes: per axis the slabs below the eye's ascending, those above
  // descending, the eye's last; a cube's 6 tets by decreasing inversions.
  std::vector<Node> roots;
  roots.reserve(rootTetCount());
  {
    std::vector<int> order[3];
    for (int ax = 0; ax < 3; ++ax) {
      const int E = int(std::clamp(std::floor(c.eye[ax] / rootSize_), -1.0, double(roots_[ax])));
      for (int i = 0; i < std::min(E, roots_[ax]); ++i) order[ax].push_back(i);
      for (int i = roots_[ax] - 1; i > std::max(E, -1); --i) order[ax].push_back(i);
      if (E >= 0 && E < roots_[ax]) order[ax].push_back(E);
    }
    const int S = rootSize_;
    for (int cz : order[2])
      for (int cy : order[1])
        for (int cx : order[0]) {
          const glm::ivec3 o(cx * S, cy * S, cz * S);
          const double u[3] = {c.eye.x - o.x, c.eye.y - o.y, c.eye.z - o.z};
          int tets[6] = {0, 1, 2, 3, 4, 5};
          int inv[6];
          for (int p = 0; p < 6; ++p) inv[p] = kuhnInversions(p, u);
          std::stable_sort(tets, tets + 6, [&](int x, int y) { return inv[x] > inv[y]; });
          for (int p : tets) {
            Node root;
            root.tag = 3;
            root.span = S;
            for (int j = 0; j < 4; ++j) {
              const int corner = kuhnCorner(p, j);
              root.v[j][0] = o.x + S * (corner & 1);
              root.v[j][1] = o.y + S * (corner >> 1 & 1);
              root.v[j][2] = o.z + S * (corner >> 2 & 1);
            }
            roots.push_back(root);
          }
        }
  }

  Counters counters;
  std::vector<Node> stack;
  stack.reserve(size_t(4 * levels_ + 8));
  const int threads = tbb::this_task_arena::max_concurrency();
  if (threads <= 1) {
    for (const Node& root : roots) traverse(c, root, stack, out, counters);
  } else {
    // Expand a frontier breadth first (in order: a node becomes its far, then its near child) until it
    // has enough subtrees for the threads; then traverse them in parallel and concatenate in order.
    struct Item {
      Node node;
      bool done;  // evaluated inactive: emitted as is
    };
    std::vector<Item> frontier, next;
    for (const Node& root : roots) frontier.push_back({root, false});
    const size_t target = size_t(64) * size_t(threads);
    for (bool grew = true; grew && frontier.size() < target;) {
      grew = false;
      next.clear();
      for (const Item& item : frontier) {
        int m[3];
        if (item.done || !isActive(c, item.node, m)) {
          next.push_back({item.node, true});
          continue;
        }
        Node far, near;
        bisect(c, item.node, m, far, near, counters);
        next.push_back({far, false});
        next.push_back({near, false});
        grew = true;
      }
      std::swap(frontier, next);
    }
    // Chunks of consecutive frontier items, each into its own buffer.
    const size_t chunkCount = std::min(frontier.size(), size_t(16) * size_t(threads));
    std::vector<std::vector<LodTet>> chunks(chunkCount);
    std::vector<Counters> chunkCounters(chunkCount);
    tbb::parallel_for(size_t(0), chunkCount, [&](size_t ch) {
      std::vector<Node> localStack;
      localStack.reserve(size_t(4 * levels_ + 8));
      const size_t begin = frontier.size() * ch / chunkCount, end = frontier.size() * (ch + 1) / chunkCount;
      for (size_t i = begin; i < end; ++i) {
        if (frontier[i].done)
          emit(frontier[i].node, chunks[ch]);
        else
          traverse(c, frontier[i].node, localStack, chunks[ch], chunkCounters[ch]);
      }
    });
    std::vector<size_t> offsets(chunkCount + 1, 0);
    for (size_t ch = 0; ch < chunkCount; ++ch) {
      offsets[ch + 1] = offsets[ch] + chunks[ch].size();
      counters.splits += chunkCounters[ch].splits;
      counters.activeUnits += chunkCounters[ch].activeUnits;
    }
    out.resize(offsets.back());
    tbb::parallel_for(size_t(0), chunkCount, [&](size_t ch) {
      std::copy(chunks[ch].begin(), chunks[ch].end(), out.begin() + std::ptrdiff_t(offsets[ch]));
    });
  }
  LodStats stats;
  stats.tets = out.size();
  stats.splits = counters.splits;
  stats.activeVertices = counters.activeUnits / 24;  // exact: a conforming mesh splits whole diamonds
  return stats;
}

}  // namespace nebel
