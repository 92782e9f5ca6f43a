// A hand-built lattice mesh for optics tests: every lattice point of `dims` is a vertex (x fastest)
// and every cell with a non-zero corner a cell, without the value policy or the one-voxel dilation of
// buildLatticeMesh, so tests control exactly which cells exist.
#pragma once

#include "volume/lattice_mesh.h"

#include <functional>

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

}  // namespace nebel::test
