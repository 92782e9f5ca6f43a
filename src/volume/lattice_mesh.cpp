// LatticeMesh queries (the mesh itself is built in lattice_build.cpp).
#include "volume/lattice_mesh.h"

#include "core/error.h"
#include "volume/kuhn.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <limits>

namespace nebel {

void checkGridBudget(const glm::ivec3& d, const std::string& what) {
  const uint64_t points = uint64_t(std::max(d.x, 0)) * uint64_t(std::max(d.y, 0)) * uint64_t(std::max(d.z, 0));
  if (d.x > kMaxGridDims.x || d.y > kMaxGridDims.y || d.z > kMaxGridDims.z || points > kMaxGridPoints)
    fail("{}: the grid spans {}x{}x{} lattice points; a volume may span at most {}x{}x{} and {} M points in all "
         "(the grid budget, docs/scene-format.md)",
         what, d.x, d.y, d.z, kMaxGridDims.x, kMaxGridDims.y, kMaxGridDims.z, kMaxGridPoints >> 20);
}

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

std::vector<LatticeSlab> planSlabs(const LatticeMesh& mesh, size_t maxVertices, size_t maxCells) {
  const int layers = std::max(mesh.vertexDims.z - 1, 1);
  if (mesh.values.size() <= maxVertices && mesh.cells.size() <= maxCells) return {{0, layers}};
  // Per layer: its cells, and the vertices on its lower plane (a slab [a, b) uses at most the vertices
  // on planes a..b).
  std::vector<size_t> cellsAt(size_t(layers), 0), vertsAt(size_t(layers) + 1, 0);
  for (const LatticeCell& c : mesh.cells) ++cellsAt[size_t(c.cell.z)];
  for (const glm::ivec3& p : mesh.vertexLattice) ++vertsAt[size_t(std::clamp(p.z, 0, layers))];
  std::vector<LatticeSlab> slabs;
  int begin = 0;
  size_t cells = 0, verts = vertsAt[0];
  for (int z = 0; z < layers; ++z) {
    const size_t c = cellsAt[size_t(z)], v = vertsAt[size_t(z) + 1];
    if (c > maxCells || vertsAt[size_t(z)] + v > maxVertices)
      fail("cell layer z = {} alone has {} cells and up to {} vertices, more than one storage buffer holds ({} cells, "
           "{} vertices): use quality.lod_error > 0 for this volume",
           z, c, vertsAt[size_t(z)] + v, maxCells, maxVertices);
    if (z > begin && (cells + c > maxCells || verts + v > maxVertices)) {
      slabs.push_back({begin, z});
      begin = z;
      cells = 0;
      verts = vertsAt[size_t(z)];
    }
    cells += c;
    verts += v;
  }
  slabs.push_back({begin, layers});
  return slabs;
}

LatticeMesh slabOf(const LatticeMesh& mesh, const LatticeSlab& slab) {
  LatticeMesh out;
  out.worldFromLattice = mesh.worldFromLattice;
  out.indexMin = mesh.indexMin;
  out.vertexDims = mesh.vertexDims;
  constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
  std::vector<uint32_t> remap(mesh.values.size(), kUnused);
  for (const LatticeCell& c : mesh.cells)
    if (c.cell.z >= slab.zBegin && c.cell.z < slab.zEnd)
      for (uint32_t v : c.corners) remap[v] = 0;
  for (size_t v = 0; v < remap.size(); ++v) {
    if (remap[v] == kUnused) continue;
    remap[v] = uint32_t(out.values.size());
    out.values.push_back(mesh.values[v]);
    out.vertexLattice.push_back(mesh.vertexLattice[v]);
  }
  for (const LatticeCell& c : mesh.cells) {
    if (c.cell.z < slab.zBegin || c.cell.z >= slab.zEnd) continue;
    LatticeCell d = c;
    for (uint32_t& v : d.corners) v = remap[v];
    out.cells.push_back(d);
  }
  return out;
}

}  // namespace nebel
