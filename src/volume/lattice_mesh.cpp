// LatticeMesh queries (the mesh itself is built in lattice_build.cpp).
#include "volume/lattice_mesh.h"

#include "volume/kuhn.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <limits>

namespace nebel {

float LatticeMesh::maxValue() const {
  // 0 for an empty mesh; values are >= 0 by the value policy.
  float m = 0.0f;
  for (float v : values) m = std::max(m, v);
  return m;
}

double LatticeMesh::maxTetEdgeMetres() const {
  // Every edge of every Kuhn tet of a cell, under the linear part of worldFromLattice: the edges are
  // e_i, e_i + e_j and e_0 + e_1 + e_2 (all cells are translates, so one cell decides). Depends only on
  // the transform: an empty mesh reports the value its cells would have.
  const glm::dmat3 linear(worldFromLattice);
  double longest = 0.0;
  for (int p = 0; p < 6; ++p)
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b) {
        const int ca = kuhnCorner(p, a), cb = kuhnCorner(p, b);
        const glm::dvec3 d(double((cb & 1) - (ca & 1)), double(((cb >> 1) & 1) - ((ca >> 1) & 1)),
                           double(((cb >> 2) & 1) - ((ca >> 2) & 1)));
        longest = std::max(longest, glm::length(linear * d));
      }
  return longest;
}

void LatticeMesh::worldBounds(glm::dvec3& lo, glm::dvec3& hi) const {
  // Exact over the vertices. An empty mesh gives lo = hi = the world position of lattice (0,0,0).
  if (vertexLattice.empty()) {
    lo = hi = glm::dvec3(worldFromLattice[3]);
    return;
  }
  struct Box {
    glm::dvec3 lo{std::numeric_limits<double>::infinity()}, hi{-std::numeric_limits<double>::infinity()};
  };
  const Box box = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, vertexLattice.size(), 1 << 14), Box{},
      [&](const tbb::blocked_range<size_t>& r, Box b) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const glm::dvec3 w = vertexWorld(uint32_t(i));
          b.lo = glm::min(b.lo, w);
          b.hi = glm::max(b.hi, w);
        }
        return b;
      },
      [](const Box& a, const Box& b) { return Box{glm::min(a.lo, b.lo), glm::max(a.hi, b.hi)}; });
  lo = box.lo;
  hi = box.hi;
}

}  // namespace nebel
