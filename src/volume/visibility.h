// CPU twin of the GPU visibility-key shader: the exact back-to-front key of kuhn.h for one tet.
#pragma once

#include "volume/kuhn.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace nebel {

// Key of Kuhn tet p (0..5) of the lattice cell whose corner 0 is `cell` (local lattice coordinates),
// for an eye at `eyeLattice` (local lattice coordinates, i.e. inverse(worldFromLattice) x eye):
// key = 4 x sum_a d_a + inversions, with E = floor(eye) clamped per axis to [-1, vertexDims - 1],
// d_a = |c_a - E_a| and the inversions of kuhnInversions for u = eye - cell. Along every ray from the
// eye the key strictly increases: draw in decreasing key for back to front.
inline uint32_t latticeTetKey(const glm::dvec3& eyeLattice, const glm::ivec3& cell, int p, const glm::ivec3& vertexDims) {
  uint32_t sum = 0;
  for (int a = 0; a < 3; ++a) {
    double f = std::floor(eyeLattice[a]);
    // Clamp in double first: eyes far outside the lattice must not overflow the int conversion.
    f = std::clamp(f, -1.0, double(std::max(vertexDims[a] - 1, -1)));
    const int e = int(f);
    sum += uint32_t(cell[a] >= e ? cell[a] - e : e - cell[a]);
  }
  const double u[3] = {eyeLattice.x - cell.x, eyeLattice.y - cell.y, eyeLattice.z - cell.z};
  return 4u * sum + uint32_t(kuhnInversions(p, u));
}

}  // namespace nebel
