// Loading OpenVDB grids and turning them into a LatticeMesh (lattice_mesh.h). No OpenVDB types here:
// this header is included by code that must not depend on OpenVDB (the overload that takes an
// openvdb grid lives in vdb_mesh.h).
//
// Value policy (applied to every voxel before meshing, identically by every entry point):
//   - voxel values are samples at voxel centres (integer index coordinates);
//   - only active voxels carry values: everything outside the active set is 0, whatever the grid's
//     background value says (inactive voxels inside leaves are 0 too); active tiles count as voxels;
//   - NaN -> 0, negative (including -Inf) -> 0, +Inf -> the largest finite value present among the
//     active values; then s = densityScale x value, at most kMaxVolumeScalar (1e38, core/scene.h;
//     beyond, a UserError naming the file and grid; the dense overload clamps to FLT_MAX, for values
//     that never reach it: a PVM's and a procedural cloud's). +Inf is an error (UserError
//     naming the file and grid) where nothing can stand for it: in a grid saved as half float (values
//     above 65504 were saved as +Inf), and when no active value is finite and above 0;
//   - afterwards every value is finite and >= 0.
// Level-set grids (class "level set") are first converted to fog volumes with
// openvdb::tools::sdfToFogVolume: 0 outside, rising linearly from 0 at the zero crossing to 1 at the
// inner narrow-band boundary, 1 in the interior.
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace nebel {

struct GridSummary {
  std::string name;
  std::string valueType;  // OpenVDB's name: "float", "double", "vec3s", ...
  std::string gridClass;  // "fog volume", "level set", "staggered", "unknown"
  uint64_t activeVoxels = 0;  // active tiles counted voxel by voxel
  glm::ivec3 indexMin{0}, indexMax{0};  // inclusive bbox of the active voxels (0,0,0 when empty)
  glm::dvec3 voxelSize{0.0};
  double minValue = 0.0, maxValue = 0.0;  // over the active values (raw, before any policy)
  bool hasValueRange = false;             // scalar grids with at least one active value
  std::string transformType;              // OpenVDB map type, e.g. "UniformScaleMap", "FrustumMap"
};

// Every grid in an OpenVDB file (for `nebel info`), in file order. Throws UserError naming the file for
// a missing, empty, truncated or non-VDB file, or one that holds no grids.
std::vector<GridSummary> describeVdbFile(const std::filesystem::path& file);

// Loads desc.grid from desc.file and builds the mesh (world = desc.worldFromFile x grid index-to-world),
// values = desc.densityScale x voxel value under the value policy above. UserError for: a bad file (see
// describeVdbFile), a missing grid (the message lists the file's grids), a non-scalar grid, a frustum
// (non-linear) transform, a negative or non-finite density scale, more than 2^32 - 1 vertices.
LatticeMesh loadVolumeMesh(const VolumeDesc& desc);

// A volume's voxel, before and after the scene's transform: the file's index-to-file map must scale
// by [1e-6, 1e6] (file units a voxel) and the world's by [1e-6, 1e9] metres a voxel, each with its
// largest scale factor at most 1e6 times its smallest (beyond, the reference's matrices turn singular
// and the GPU's float geometry overflows or degenerates). UserError naming `what` otherwise.
void checkVoxelMap(const glm::dmat4& fileFromIndex, const glm::dmat4& worldFromFile, const std::string& what);

// Builds the mesh from a dense box of values (x fastest: value(x,y,z) = values[x + dims.x*(y + dims.y*z)]),
// voxel (x,y,z) at index coordinate (x,y,z), all voxels active, density scale 1, same value policy.
LatticeMesh buildLatticeMesh(const glm::ivec3& dims, const std::vector<float>& valuesXFastest,
                             const glm::dmat4& worldFromIndex);

// The same field on a lattice `factor` times finer along each axis (a volume's "refine"): point p of the
// new lattice sits at lattice coordinate p / factor of the old one and takes the old cell's trilinear
// interpolant there (the old points keep their values). A trilinear function restricted to a sub-cell
// is trilinear, so the lighting's field (trilinear between lattice points) is unchanged, while the
// renderers' (linear in each Kuhn tet) and the per-vertex lighting (g, T_sun) resolve it `factor` times
// finer, at factor^3 the points. UserError naming `what` when the finer lattice is beyond the grid budget.
LatticeMesh refineLatticeMesh(const LatticeMesh& mesh, int factor, const std::string& what);

}  // namespace nebel
