// The volumes' shadow (step 12): what every volume takes from the sun's light on its way to the terrain,
// the ground plane and the other volumes, as a sun-space map of optical depth per volume. Built once on
// the CPU (TBB) when the scene is loaded (the sun and the volumes do not move); the renderer uploads the
// maps as one 3D image that terrain.frag and ground.frag sample (glsl/shading.glsl volumeShadowDepth),
// and the radiance passes of the clouds read the other volumes' depth per vertex
// (LightingParams::volumeShadows). docs/lighting.md "Shadows between media".
//
// One volume's map. (u, v, s) is the orthonormal basis of the sun direction s (lighting.h
// orthonormalBasis); the volume's lattice box [0, dims - 1]^3 in world, projected on it, spans
// [lo, hi] (lo.z the side away from the sun, hi.z the side facing it). The map's res x res columns are
// the lines along s through u = lo.x + i (hi.x - lo.x)/(res - 1), v = lo.y + j (hi.y - lo.y)/(res - 1)
// (the rectangle's edges are columns); depth t along a column is measured from the plane s = hi.z
// away from the sun. Each column meets the box over [t_in, t_out] (its extent; a column that misses
// the box takes its neighbours' extents, so that they interpolate smoothly), and the map holds, at the
// `slices` depths t_k = t_in + k (t_out - t_in)/(slices - 1), the optical depth from the sun's side:
//   tau[i, j, k] = integral_{0}^{t_k} rho(x(i, j, t)) dt
// with rho the volume's extinction (an `optics: cloud`'s k x f, an emissive volume's absorption(s)) of
// the trilinear field of its vertex values (the lighting march's field; the mesh's tets are Kuhn-linear:
// both interpolate the same vertex values). Each slice interval is integrated with the midpoint rule in
// steps of at most half a voxel along the column's dominant lattice axis: exact where the field is
// linear along the column between knots (a uniform deck: exact at every sun direction).
// The optical depth from a point p towards the sun: its column coordinates (a, b) and depth t; the
// extent there bilinearly from the four columns around it (exact across columns that cross the same
// plane faces of the box), k = (slices - 1) clamp((t - t_in) / (t_out - t_in), 0, 1), and tau
// trilinearly at (a, b, k); 0 outside the rectangle (no column there meets the box). So a point beyond
// the box (the ground below a cloud) gets its columns' whole depth.
// Errors: the columns' bilinear interpolation (a shadow's edge is sharp to one column,
// (hi - lo)/(res - 1)) and, for points inside the box, the linear interpolation between slices of a
// depth that grows nonlinearly where the extinction varies along the column.
#pragma once

#include "optics/lighting.h"

#include <glm/glm.hpp>

#include <functional>
#include <vector>

namespace nebel {

// The most volumes that cast a shadow (glsl/shared.h NEBEL_MAX_SHADOW_MAPS).
inline constexpr size_t kMaxVolumeShadowMaps = 8;

// Whether the renderer builds the maps for this scene: a sun, quality.shadow_map >= 2, volumes, and
// something to receive their shadow (the terrain, the ground plane, a second volume).
bool sceneHasVolumeShadows(const SceneDesc& scene);

struct VolumeShadowMap {
  glm::dvec3 u{1.0, 0.0, 0.0}, v{0.0, 0.0, 1.0}, s{0.0, 1.0, 0.0};
  glm::dvec3 lo{0.0}, hi{0.0};  // the box in (u, v, s) coordinates; hi - lo > 0 on every axis
  int res = 0, slices = 0;
  std::vector<glm::vec2> extent;  // extent[i + res j] = (t_in, t_out), metres
  std::vector<float> tau;         // tau[i + res (j + res k)]
  // World point p's column coordinates (a, b: columns at integers) and depth t (metres).
  glm::dvec3 mapCoordinates(const glm::dvec3& p) const;
  // Optical depth from p towards the sun through this volume (see above).
  double opticalDepth(const glm::dvec3& p) const;
  double total() const;  // the largest column depth
};

struct VolumeShadows {
  std::vector<VolumeShadowMap> maps;
  std::vector<int> volume;  // maps[m] is scene volume volume[m]
  bool empty() const { return maps.empty(); }
  // Optical depth from p towards the sun through every mapped volume but scene volume `skip`.
  double opticalDepth(const glm::dvec3& p, int skip = -1) const;
  size_t bytes() const;
};

// The map of one volume: its vertex values on the lattice box (denseGridOf), rho(value) its extinction
// per metre (monotone or not; called per sample), s the unit direction towards the sun.
VolumeShadowMap buildVolumeShadowMap(const DensityGrid& grid, const std::function<double(float)>& rho,
                                     const glm::dvec3& sunDirection, int res, int slices);

// The maps of a scene's volumes (meshes[i] is scene.volumes[i]) that take light (an `optics: cloud`'s
// k > 0, an emissive volume whose absorption is not 0), up to `maxMaps` of them (the rest none: a
// notice in `notices`); none without a sun or with quality.shadow_map 0.
VolumeShadows buildVolumeShadows(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, size_t maxMaps,
                                 std::vector<std::string>* notices = nullptr);

}  // namespace nebel
