// The volumes' shadow (step 12): what every volume takes from the sun's light on its way to the terrain,
// the ground plane and the other volumes, as a sun-space map of optical depth per volume. Built once on
// the CPU (TBB) when the scene is loaded (the sun and the volumes do not move); the renderer uploads the
// maps as one 3D image that terrain.frag and ground.frag sample (glsl/shading.glsl volumeShadowDepth),
// and the radiance passes of the clouds read the other volumes' depth per vertex
// (LightingParams::volumeShadows). docs/lighting.md "Shadows between media".
//
// One volume's map. (u, v, s) is an orthonormal basis of the sun direction s (lighting.h
// orthonormalBasis turned about s to the smallest rectangle around the box's projection); the volume's
// lattice box [0, dims - 1]^3 in world, projected on it, spans
// [lo, hi] (lo.z the side away from the sun, hi.z the side facing it). The map's res x res columns are
// the lines along s through u = lo.x + i (hi.x - lo.x)/(res - 1), v = lo.y + j (hi.y - lo.y)/(res - 1)
// (the rectangle's edges are columns); depth t along a column is measured from the plane s = hi.z
// away from the sun. Each column meets the box over [t_in, t_out] (its extent; a column that misses
// the box takes its neighbours' extents, so that they interpolate smoothly), and the map holds, at the
// `slices` depths t_k = t_in + k (t_out - t_in)/(slices - 1), the optical depth from the sun's side:
//   tau[i, j, k] = integral_{0}^{t_k} rho(x(i, j, t)) dt
// with rho the volume's extinction (an `optics: cloud`'s k x f, an emissive volume's absorption(s)) of
// the mesh's own field, linear in each cell's Kuhn tets (DensityGrid::sampleKuhn: what the renderer
// draws and the reference's shadow rays integrate; the trilinear field of the same vertex values, which
// the maps took before session 15, differs at a dense cloud's edge: a shadow's edge on the ground was
// up to 0.27 darker than the reference's). Each slice interval is integrated with the midpoint rule in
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

// The volumes' occlusion of the sky (docs/lighting.md "Sky light through the volumes"): the same maps,
// built along each of the lighting's K sky directions w_k (lighting.h skyDirections: equal-area points
// on the upper hemisphere) instead of the sun's. The uniform sky of radiance `ambient` reaches a point
// p along w_k with the transmittance exp(-tau_k(p)), tau_k the sum over the volumes' maps along w_k;
//   a horizontal surface (terrain, ground): V(p) = 1 - sum_k c_k (1 - exp(-tau_k(p))),
//     c_k = cos(w_k) / sum_j cos(w_j) (the cosine-weighted quadrature of its irradiance; V = 1 exactly
//     where no volume is in the way); its `ambient` term becomes ambient x V;
//   a cloud vertex: the sky term's tau_i of direction i gains the other volumes' tau_i (radiance.comp
//     binding 4 holds them after the sun's depth).
// Direct transmission only (the light the volumes scatter down is not added), like the sun's shadow.
// Closed form of the quadrature under a uniform deck of vertical optical depth tau:
// sum_k c_k exp(-tau / cos(w_k)), against the exact 2 E_3(tau) of the direct transmission.
struct SkyShadows {
  std::vector<glm::dvec3> directions;  // w_k (world, upward)
  std::vector<double> weights;         // c_k, sum 1
  std::vector<VolumeShadows> along;    // along[k]: the volumes' maps along w_k (same volumes for every k)
  bool empty() const { return along.empty() || along.front().empty(); }
  size_t mapCount() const { return along.empty() ? 0 : along.size() * along.front().maps.size(); }
  // Optical depth from p along w_k through every mapped volume but scene volume `skip`.
  double opticalDepth(size_t k, const glm::dvec3& p, int skip = -1) const { return along[k].opticalDepth(p, skip); }
  // V(p) of a horizontal surface (see above); 1 without maps.
  double visibility(const glm::dvec3& p) const;
  size_t bytes() const;
};

// The sky's visibility V on the surfaces (terrain, ground plane), for their shading: V(x, h(x, z), z)
// at size x size grid points over a rectangle of the (x, z) plane, h the surface's height
// there; bilinear between them (the GPU's texture, R32F, texel (i, j) = grid point (i, j)), 1 outside.
// One fetch a fragment whatever the number of maps; V is soft (the sky maps are), so the grid's spacing
// blurs little of it.
struct SkyVisibilityGrid {
  int size = 0;
  glm::dvec2 origin{0.0}, spacing{1.0};  // grid point (i, j) at x = origin.x + i spacing.x, z = origin.y + j spacing.y
  std::vector<float> texels;             // V, row j on z
  bool empty() const { return texels.empty(); }
  double at(double x, double z) const;
};
// Its size for a quality: 8 x quality.sky_map points a side (at most 4096).
int skyVisibilityGridSize(const QualityDesc& quality);
// The grid of `sky` over the rectangle where its maps can occlude a surface no lower than `lowest`: each
// map's box and its projection along its direction onto the plane y = lowest (the union of their (x, z)
// bounds); `height(x, z)` the surface's height. Empty for empty maps.
SkyVisibilityGrid skyVisibilityGrid(const SkyShadows& sky, const std::vector<LatticeMesh>& meshes, double lowest,
                                    const std::function<double(double, double)>& height, int size);

// Whether the renderer builds the sky maps for this scene: an `ambient` not 0, quality.sky_map >= 2,
// volumes, and something to receive their occlusion (the terrain, the ground plane, a second volume).
bool sceneHasSkyShadows(const SceneDesc& scene);

// The map of one volume: its vertex values on the lattice box (denseGridOf), rho(value) its extinction
// per metre (monotone or not; called per sample), s the unit direction towards the sun.
VolumeShadowMap buildVolumeShadowMap(const DensityGrid& grid, const std::function<double(float)>& rho,
                                     const glm::dvec3& sunDirection, int res, int slices);

// The maps of a scene's volumes (meshes[i] is scene.volumes[i]) that take light (an `optics: cloud`'s
// k > 0, an emissive volume whose absorption is not 0), up to `maxMaps` of them (the rest none: a
// notice in `notices`); none without a sun or with quality.shadow_map 0.
VolumeShadows buildVolumeShadows(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, size_t maxMaps,
                                 std::vector<std::string>* notices = nullptr);
// The sky maps of the same volumes along the K = `directions` sky directions (lighting.h
// skyDirections(directions)), quality.sky_map columns a side and quality.shadow_slices slices, up to
// `maxVolumes` volumes; none where sceneHasSkyShadows is false.
SkyShadows buildSkyShadows(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, int directions,
                           size_t maxVolumes, std::vector<std::string>* notices = nullptr);

}  // namespace nebel
