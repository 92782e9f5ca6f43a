// A conforming tetrahedral mesh over the dual grid of a voxel lattice: every cell (8 neighbouring
// voxel centres) with a non-zero corner is split into the 6 Kuhn (Freudenthal) tetrahedra that share
// its main diagonal. The same split in every cell makes the mesh conforming, and its inner faces lie
// on the planes u_i = u_j, which gives an exact visibility order in closed form (see kuhn.h).
#pragma once

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <string>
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

// The grid budget (docs/scene-format.md), one rule for every path that reads a volume (render,
// reference, level of detail, cloud lighting): the lattice of a volume, the bounding box of its
// non-zero voxels and their neighbours in vertices, spans at most kMaxGridDims (the renderer's packed
// vertex coordinates) and kMaxGridPoints points in all (the reference, the LOD hierarchy and the
// lighting grid hold per-point arrays over the box: about 1 GiB a 2^28 points for the reference).
// Checked by every loader before it voxelizes or samples anything (a VDB's active box, tiles included,
// and one point around it; a PVM's or procedural cloud's voxel dimensions), and by loadSceneVolume on
// the mesh built: a 594-byte VDB with one active 4096^3 tile, or two voxels 1000 apart, is refused
// before a byte of the box is allocated.
inline constexpr glm::ivec3 kMaxGridDims{2048, 2048, 1024};
inline constexpr uint64_t kMaxGridPoints = uint64_t(1) << 28;
// UserError naming `what` (the file and grid) when a lattice of `vertexDims` is beyond the budget.
void checkGridBudget(const glm::ivec3& vertexDims, const std::string& what);

// Device limits: one volume's buffers must each fit a storage buffer's range (maxStorageBufferRange,
// 128 MiB on lavapipe). A mesh with more vertices or cells than one buffer holds is drawn as slabs of
// whole cell layers along lattice z, each a LatticeMesh in the same lattice frame (worldFromLattice,
// indexMin and vertexDims unchanged) holding the cells of its layers and the vertices they use, in the
// same relative order. Slabs are convex-separable (the planes z = const): drawn farthest first from the
// eye's side of each plane they are in visibility order, and a ray's fragments meet the blending in the
// same order as the whole mesh's.
struct LatticeSlab {
  int zBegin = 0, zEnd = 0;  // cell layers [zBegin, zEnd)
};
// The fewest contiguous slabs (covering every cell layer of the mesh) with at most maxVertices vertices
// and maxCells cells each; one slab when the whole mesh fits. UserError when one cell layer alone does
// not fit.
std::vector<LatticeSlab> planSlabs(const LatticeMesh& mesh, size_t maxVertices, size_t maxCells);
// The cells of layers [slab.zBegin, slab.zEnd) and their vertices.
LatticeMesh slabOf(const LatticeMesh& mesh, const LatticeSlab& slab);

}  // namespace nebel
