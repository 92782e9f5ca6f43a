// A conforming tetrahedral mesh over the dual grid of a voxel lattice: every cell (8 neighbouring
// voxel centres) with a non-zero corner is split into the 6 Kuhn (Freudenthal) tetrahedra that share
// its main diagonal. The same split in every cell makes the mesh conforming, and its inner faces lie
// on the planes u_i = u_j, which gives an exact visibility order in closed form (see kuhn.h).
#pragma once

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace nebel {

struct LatticeCell {
  std::array<uint32_t, 8> corners;  // vertex indices; corner k sits at cell + (k & 1, (k >> 1) & 1, (k >> 2) & 1)
  glm::ivec3 cell;                  // local lattice coordinate of corner 0
};

struct LatticeMesh {
  // World from local lattice coordinates: local (0,0,0) is index coordinate indexMin; affine (the scene
  // transform times the grid's linear index-to-world map). Voxel centres sit at integer coordinates.
  glm::dmat4 worldFromLattice{1.0};
  glm::ivec3 indexMin{0};           // index-space coordinate of lattice (0,0,0)
  glm::ivec3 vertexDims{0};         // extent of the lattice bbox in vertices (cells: vertexDims - 1)
  std::vector<glm::ivec3> vertexLattice;  // per vertex: local lattice coordinate
  std::vector<float> values;              // per vertex: scalar s (after density_scale and the value policy)
  std::vector<LatticeCell> cells;         // cells with at least one non-zero corner, in a deterministic order

  size_t tetCount() const { return cells.size() * 6; }
  glm::dvec3 vertexWorld(uint32_t v) const { return glm::dvec3(worldFromLattice * glm::dvec4(glm::dvec3(vertexLattice[v]), 1.0)); }
  float maxValue() const;
  // Longest edge of any tet in world metres (the cell's longest diagonal): bounds every segment length.
  double maxTetEdgeMetres() const;
  // World-space bounding box of all vertices.
  void worldBounds(glm::dvec3& lo, glm::dvec3& hi) const;
};

}  // namespace nebel
