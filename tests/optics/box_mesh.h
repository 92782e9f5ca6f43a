// A hand-built lattice mesh for optics tests: every lattice point of `dims` is a vertex (x fastest)
// and every cell with a non-zero corner a cell, without the value policy or the one-voxel dilation of
// buildLatticeMesh, so tests control exactly which cells exist.
#pragma once

#include "core/transfer.h"
#include "volume/lattice_mesh.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <functional>
#include <utility>

namespace nebel::test {

inline LatticeMesh makeBox(glm::ivec3 dims, const std::function<float(glm::ivec3)>& value,
                           const glm::dmat4& worldFromLattice) {
  LatticeMesh m;
  m.worldFromLattice = worldFromLattice;
  m.vertexDims = dims;
  auto vid = [&](glm::ivec3 p) { return uint32_t(p.x + dims.x * (p.y + dims.y * p.z)); };
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        m.vertexLattice.push_back({x, y, z});
        m.values.push_back(value({x, y, z}));
      }
  for (int z = 0; z + 1 < dims.z; ++z)
    for (int y = 0; y + 1 < dims.y; ++y)
      for (int x = 0; x + 1 < dims.x; ++x) {
        LatticeCell c;
        c.cell = {x, y, z};
        bool any = false;
        for (int k = 0; k < 8; ++k) {
          c.corners[k] = vid(c.cell + glm::ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1));
          any |= m.values[c.corners[k]] != 0.0f;
        }
        if (any) m.cells.push_back(c);
      }
  return m;
}

// World box [lo, hi] from a 5^3 lattice (4 cells per axis).
inline glm::dmat4 boxTransform(glm::dvec3 lo, glm::dvec3 hi) {
  return glm::scale(glm::translate(glm::dmat4(1.0), lo), (hi - lo) / 4.0);
}

// Ray/box slab intersection in planar-depth t; returns false on a miss.
inline bool slab(glm::dvec3 o, glm::dvec3 d, glm::dvec3 lo, glm::dvec3 hi, double& t0, double& t1) {
  t0 = -1e300;
  t1 = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    double u = (lo[a] - o[a]) / d[a], w = (hi[a] - o[a]) / d[a];
    if (u > w) std::swap(u, w);
    t0 = std::max(t0, u);
    t1 = std::min(t1, w);
  }
  return t1 > t0;
}

// Constant transfer functions.
inline TransferRGB constE(glm::vec3 e) { return TransferRGB{{0.0f}, {e}}; }
inline TransferScalar constRho(float r) { return TransferScalar{{0.0f}, {r}}; }

}  // namespace nebel::test
