// The OpenVDB side of vdb_volume.h: mesh building from in-memory openvdb grids (tests, generators).
// Only for code that links OpenVDB itself; the value policy is the one described in vdb_volume.h.
#pragma once

#include "volume/lattice_mesh.h"

#include <openvdb/openvdb.h>

#include <glm/glm.hpp>

#include <string>

namespace nebel {

// World from index for an OpenVDB transform, in glm's column-vector convention (OpenVDB's matrices
// are row-vector: world = index x M, so glm's m[c][r] = M(c, r)). UserError naming `what` for a
// non-linear (frustum) transform.
glm::dmat4 worldFromIndexOf(const openvdb::math::Transform& transform, const std::string& what);

// Mesh of a float or double grid (copied; level sets converted to fog as in vdb_volume.h):
// world = worldFromFile x the grid's index-to-world, s = densityScale x voxel value.
LatticeMesh buildLatticeMesh(const openvdb::FloatGrid& grid, double densityScale = 1.0,
                             const glm::dmat4& worldFromFile = glm::dmat4(1.0));
LatticeMesh buildLatticeMesh(const openvdb::DoubleGrid& grid, double densityScale = 1.0,
                             const glm::dmat4& worldFromFile = glm::dmat4(1.0));

namespace detail {
// Same, consuming the grid (modified in place: tiles voxelized, level set converted, policy applied).
LatticeMesh consumeGrid(openvdb::FloatGrid& grid, double densityScale, const glm::dmat4& worldFromFile, const std::string& what);
LatticeMesh consumeGrid(openvdb::DoubleGrid& grid, double densityScale, const glm::dmat4& worldFromFile, const std::string& what);
// The mesh of a tree whose active voxels (no active tiles) hold values that are finite and >= 0 already;
// voxels that are inactive or 0 count as 0.
LatticeMesh meshFromDensityTree(const openvdb::FloatTree& density, const glm::dmat4& worldFromIndex);
}  // namespace detail

}  // namespace nebel
