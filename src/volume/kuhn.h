// The Kuhn (Freudenthal) split of a unit cube into 6 tetrahedra around the diagonal 0 -> 7, and the
// exact back-to-front order of the tets of a lattice mesh for any eye position (any affine lattice).
//
// Tet p (0..5) walks from corner 0 along axis kKuhnAxes[p][0], then [1], then [2] to corner 7; it is
// the region u[a0] >= u[a1] >= u[a2] of the cube's local coordinates u in [0,1]^3.
//
// Order (proof in docs/architecture.md): let E = floor(eye) in lattice coordinates. Along each axis the
// cell distance d_a = c_a - E_a for c_a >= E_a, else E_a - c_a; a ray leaving the eye crosses cell faces
// only outward, each crossing raising sum(d_a) by one. Inside a cell the ray crosses each plane
// u_i = u_j at most once, from the eye's side to the other, raising the number of pairs whose order
// disagrees with the eye's (inversions, 0..3) by one. So key = 4 x sum(d_a) + inversions strictly
// increases along every ray: drawing in decreasing key is back to front. Equal keys never overlap
// along a ray. Clamping E to [-1, vertexDims - 1] per axis shifts all keys of a mesh equally.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace nebel {

inline constexpr int kKuhnAxes[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};

// Cube-corner index (0..7) of vertex j (0..3) of Kuhn tet p.
constexpr int kuhnCorner(int p, int j) {
  int corner = 0;
  for (int k = 0; k < j; ++k) corner |= 1 << kKuhnAxes[p][k];
  return corner;
}

// Number of pairs (i < j) in tet p's axis order that the eye's local coordinates u order differently.
inline int kuhnInversions(int p, const double u[3]) {
  const int* a = kKuhnAxes[p];
  // The tet region has u[a0] >= u[a1] >= u[a2]; count pairs where the eye has u[a_i] < u[a_j] (i < j).
  return int(u[a[0]] < u[a[1]]) + int(u[a[0]] < u[a[2]]) + int(u[a[1]] < u[a[2]]);
}

// The trilinear field of the same lattice (the lighting's: src/optics/lighting.h DensityGrid::sample) at
// lattice point q, q clamped to [0, n - 1]: lerps along x, then y, then z, in double.
template <class At>
double trilinearFieldAt(glm::ivec3 n, glm::dvec3 q, const At& at) {
  double w[3];
  int i0[3], i1[3];
  for (int a = 0; a < 3; ++a) {
    const double x = std::clamp(q[a], 0.0, double(n[a] - 1));
    int i = int(std::floor(x));
    if (i > n[a] - 2) i = std::max(n[a] - 2, 0);
    i0[a] = i;
    i1[a] = std::min(i + 1, n[a] - 1);
    w[a] = std::clamp(x - double(i), 0.0, 1.0);
  }
  auto v = [&](int x, int y, int z) { return double(at(glm::ivec3(x, y, z))); };
  const double c00 = v(i0[0], i0[1], i0[2]) + w[0] * (v(i1[0], i0[1], i0[2]) - v(i0[0], i0[1], i0[2]));
  const double c10 = v(i0[0], i1[1], i0[2]) + w[0] * (v(i1[0], i1[1], i0[2]) - v(i0[0], i1[1], i0[2]));
  const double c01 = v(i0[0], i0[1], i1[2]) + w[0] * (v(i1[0], i0[1], i1[2]) - v(i0[0], i0[1], i1[2]));
  const double c11 = v(i0[0], i1[1], i1[2]) + w[0] * (v(i1[0], i1[1], i1[2]) - v(i0[0], i1[1], i1[2]));
  const double c0 = c00 + w[1] * (c10 - c00), c1 = c01 + w[1] * (c11 - c01);
  return c0 + w[2] * (c1 - c0);
}

// The Kuhn-linear field (the lattice mesh's) at lattice point q (real coordinates; outside the lattice
// the nearest point of it) of a lattice of n points an axis whose value at point p is at(p): in the
// cell holding q, along the path 0 -> e_a0 -> e_a0 + e_a1 -> 7 of the tet holding it (axes by
// decreasing coordinate, ties in index order, as glsl/volume_raster.glsl kuhnTet).
template <class At>
double kuhnFieldAt(glm::ivec3 n, glm::dvec3 q, const At& at) {
  const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(q)), glm::ivec3(0), glm::max(n - 2, glm::ivec3(0)));
  const glm::dvec3 u = glm::clamp(q - glm::dvec3(c), 0.0, 1.0);
  auto corner = [&](int k) { return double(at(glm::min(c + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1), n - 1))); };
  int a[3] = {0, 1, 2};
  std::sort(a, a + 3, [&](int i, int j) { return u[i] > u[j] || (u[i] == u[j] && i < j); });
  const int k1 = 1 << a[0], k2 = k1 | (1 << a[1]);
  return corner(0) + (corner(k1) - corner(0)) * u[a[0]] + (corner(k2) - corner(k1)) * u[a[1]] +
         (corner(7) - corner(k2)) * u[a[2]];
}

}  // namespace nebel
