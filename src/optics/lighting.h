// Cloud lighting: the in-scattered radiance g at every vertex of a lattice mesh (or voxel of a dense
// grid), on the CPU (TBB). glsl/radiance.comp is the GPU twin (same algorithm, same constants); the
// `radiance` pass in --stats. Full description, model limits and the Mitsuba 3 comparison:
// docs/lighting.md.
//
// What g is. The medium has extinction rho(x) = extinctionPerDensity x f(x) per metre and single-
// scattering albedo `albedo` (scattering = albedo x rho). g is the in-scattered radiance per unit
// scattering coefficient, i.e. the source function J(x) = integral over the sphere of p(w) L(x, w) dw
// with the isotropic phase p = 1/(4 pi). The renderer's emission is then kappa(g) rho(f) =
// albedo x g x rho(f) (radiance per metre) and its absorption rho(f).
//
// Units (the scene's convention, src/optics/shading.cpp): a white Lambertian surface facing the sun
// shows radiance sunRadiance = color x intensity, so the sun's physical irradiance is
// E = pi x sunRadiance; `ambient` is the radiance of a uniform sky over the upper hemisphere (a white
// upward surface under it shows radiance ambient). So, with no medium at all,
//   g = E / (4 pi) + ambient / 2 = sunRadiance / 4 + ambient / 2.
//
// Model, per vertex x (lattice coordinates; the field is sampled TRILINEARLY from the vertex values,
// which on the GPU is one 3D-texture fetch):
//   tau_s  = optical depth from x towards the sun (to the lattice bbox), tau_b = the same away from it,
//   tau_i  = optical depth along K fixed upward directions w_i (equal-area Fibonacci points on the
//            upper hemisphere: cos(theta_i) = 1 - (i + 1/2)/K, phi_i = i x golden angle),
//   w      = 1 - exp(-(tau_s + tau_b))           (how much medium surrounds x along the sun's line),
//   M(tau) = exp(-tau) + w x sum_{n=1}^{N-1} (b albedo)^n exp(-a^n tau)      (per colour channel),
//   g      = E / (4 pi) x M(tau_s) + ambient / 2 x (1/K) sum_i M(tau_i).
// The n >= 1 terms are the multiple-scattering octaves of Wrenninge, Kulla & Lundqvist, "Oz: the Great
// and Volumetric", SIGGRAPH 2013 Talks (extinction attenuated by a^n, contribution b^n; their phase
// eccentricity c^n is moot for the isotropic phase). The weight w is ours, in the spirit of the
// "powder" term of Schneider & Vos, "The Real-time Volumetric Cloudscapes of Horizon: Zero Dawn",
// SIGGRAPH 2015 Advances: it switches the octaves off where there is no medium to scatter light back,
// so thin fog gets exact single scattering (the plain Oz sum would brighten it by sum b^n). a, b, N
// were fitted against Mitsuba 3 path tracing (tools/mitsuba_compare.py, docs/lighting.md).
//
// March: the ray x + t w (t in metres, w unit in world) is clipped to the lattice bbox [0, dims - 1]^3
// (the mesh field is 0 outside it) and integrated with the midpoint rule; the step is stepVoxels
// lattice units along the ray's dominant lattice axis. For an axis-aligned ray from a vertex the
// midpoints fall at half-integers, where the trilinear field is linear between samples: the optical
// depth is then exact (to float rounding of the samples). Otherwise the error is the midpoint rule's,
// O(step^2 x f''), plus the difference between trilinear and the mesh's Kuhn-linear field (both
// interpolate the same vertex values; they agree on cell edges along axes). The march stops once
// tau > min(kLightingMaxDepth, 13.9 / a^(N-1)) (every term above is then below 1e-6 of its value at
// tau = 0). The back ray (tau_b) and the sky rays march with the coarse step stepVoxels x skyStepFactor;
// the back ray stops at depth 7 (w is then within 1e-3 of 1).
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace nebel {

struct LightingParams {
  glm::vec3 sunDirection{0.0f, 1.0f, 0.0f};  // world, towards the sun (normalised here; 0 -> +y)
  glm::vec3 sunRadiance{0.0f};               // color x intensity (E = pi x this); 0 = no sun
  glm::vec3 ambient{0.0f};                   // sky radiance over the upper hemisphere
  glm::vec3 albedo{1.0f};                    // single-scattering albedo (the octaves use albedo^n)
  double extinctionPerDensity = 0.1;         // rho(f) = extinctionPerDensity x f, per metre
  double stepVoxels = 1.0;                   // march step, lattice units along the dominant axis
  double skyStepFactor = 2.0;                // sky rays and the back ray: step x this
  int marchSteps = 4096;                     // at most this many steps per ray
  int skyDirections = 6;                     // K; 0 = the sky is unoccluded (tau_i = 0)
  int octaves = 4;                           // N (1 = single scattering only)
  double octaveExtinction = 0.8;             // a (fitted, docs/lighting.md)
  double octaveContribution = 0.8;           // b (fitted, docs/lighting.md)
};

// Stop marching beyond this optical depth (see above).
inline constexpr double kLightingMaxDepth = 120.0;

// The scene's sun and ambient (no sun when scene.sun.enabled is false).
LightingParams lightingFromScene(const SceneDesc& scene, double extinctionPerDensity);
// The lighting of one `optics: cloud` volume: the scene's sun and sky, the volume's k and albedo.
LightingParams cloudLighting(const SceneDesc& scene, const VolumeDesc& volume);
// An upper bound of every channel of g (M(tau) <= M(0) and w <= 1): the pre-integration table's g axis.
double radianceUpperBound(const LightingParams& params);

// A dense box of density values in lattice coordinates (x fastest): the march's random-access input,
// and what the GPU pass reads as a 3D texture.
struct DensityGrid {
  glm::ivec3 dims{0};
  std::vector<float> values;  // f(x, y, z) = values[x + dims.x * (y + dims.y * z)]
  glm::dmat4 worldFromLattice{1.0};
  float at(int x, int y, int z) const { return values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z))]; }
  double sample(const glm::dvec3& p) const;  // trilinear, p clamped to [0, dims - 1]
};

// The mesh's vertex values on its lattice bbox (vertexDims), 0 where the mesh has no vertex.
// UserError above 2^30 lattice points (4 GiB).
DensityGrid denseGridOf(const LatticeMesh& mesh);

// Optical depth of `grid` from lattice point p along the world unit direction dirWorld (clipped to the
// bbox; stops beyond maxDepth), with rho = extinctionPerDensity x f.
double marchOpticalDepth(const DensityGrid& grid, const glm::dmat3& latticeFromWorld, const glm::dvec3& p,
                         const glm::dvec3& dirWorld, const LightingParams& params, double maxDepth = kLightingMaxDepth);

// The K upward directions (world) of the sky estimate.
std::vector<glm::dvec3> skyDirections(int k);

// g at lattice point p (see above).
glm::vec3 vertexRadianceAt(const DensityGrid& grid, const glm::dvec3& p, const LightingParams& params);

// g at every vertex of the mesh (index = vertex index), and at every point of a dense grid (x fastest).
// Deterministic: each vertex is computed on its own.
std::vector<glm::vec3> computeVertexRadiance(const LatticeMesh& mesh, const LightingParams& params);
std::vector<glm::vec3> computeGridRadiance(const DensityGrid& grid, const LightingParams& params);

// Uniform block of glsl/radiance.comp (std140; binding 0). See the shader's header for the rest.
struct GpuLightingUniforms {
  glm::mat4 latticeFromRel;  // linear part: lattice offsets from world offsets (vertex positions are
                             // world minus the lattice origin, as in gpu::VolumeVertex)
  glm::vec4 sunDirection;    // xyz world unit towards the sun; w = extinctionPerDensity
  glm::vec4 sunRadiance;     // rgb = E / (4 pi) = sunRadiance / 4; w = stepVoxels
  glm::vec4 ambient;         // rgb = ambient / 2; w = octaveExtinction a
  glm::vec4 albedo;          // rgb; w = octaveContribution b
  glm::ivec4 vertexDims;     // xyz lattice bbox; w = vertex count
  glm::ivec4 counts;         // x = octaves N, y = sky directions K, z = marchSteps, w = 0
  glm::vec4 coarse;          // x = coarse step (stepVoxels x skyStepFactor), y = back-ray depth cap (7), zw = 0
};
static_assert(sizeof(GpuLightingUniforms) == 176);
GpuLightingUniforms packLightingUniforms(const LatticeMesh& mesh, const LightingParams& params);

}  // namespace nebel
