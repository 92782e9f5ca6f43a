// Terrain shadows (step 12): the sun's horizon over the terrain's grid. For each grid point, the lowest
// height at which a point above it sees the sun past the terrain: the highest of h(q) - d(p, q) tan(e)
// over the grid points q towards the sun, d their horizontal distance and e the sun's elevation. A point
// at (x, y, z) inside the grid's extent is in the terrain's shadow where y < horizon(x, z); outside it,
// lit. The terrain's own surface compares the grid's height there (bilinear, the full-resolution
// surface) rather than the LOD mesh's, so a lit slope does not shadow itself where the mesh dips below
// the grid. One line sweep over the grid from the sun's side (each point from its predecessor one
// column or row towards the sun, linear between the two grid points there), at load: O(S^2).
#pragma once

#include "terrain/terrain_lod.h"

#include <glm/glm.hpp>

#include <vector>

namespace nebel {

// No occluder towards the sun (a point at any height sees it).
inline constexpr float kSunHorizonNone = -1e9f;

struct SunHorizon {
  int size = 0;                    // S: the grid is S x S (the terrain LOD's resampled grid)
  glm::dvec2 origin{0.0}, spacing{1.0};  // grid point (i, j) at x = origin.x + i spacing.x, z = origin.y + j spacing.y
  // Per grid point (horizon, the grid's own height): S x S pairs, metres, row j on z; horizon
  // kSunHorizonNone where nothing occludes. The GPU's texture (RG32F) as it is.
  std::vector<glm::vec2> texels;

  bool empty() const { return texels.empty(); }
  // Both bilinear between grid points; (kSunHorizonNone, 0) outside the grid.
  glm::dvec2 at(double x, double z) const;
  // Whether the sun reaches world point p past the terrain (true without a horizon).
  bool lit(const glm::dvec3& p) const { return empty() || p.y >= at(p.x, p.z).x; }
  // Whether it reaches the terrain's surface at (x, z).
  bool surfaceLit(double x, double z) const {
    const glm::dvec2 h = at(x, z);
    return empty() || h.y >= h.x;
  }
};

// The horizon of `lod`'s grid for unit direction `toSun`; the sun overhead: none (empty); at or below
// the horizon: every point in shadow (horizon +1e9).
SunHorizon sunHorizon(const TerrainLod& lod, const glm::dvec3& toSun);

}  // namespace nebel
