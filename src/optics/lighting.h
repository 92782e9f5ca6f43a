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
//   tau_s  = optical depth from x towards the sun s (to the lattice bbox),
//   tau_j  = optical depths along the 2 + R escape directions: +s (tau_s), -s, and R directions evenly
//            spaced around the sun's equator (cos(2 pi j/R) u + sin(2 pi j/R) v, (u, v, s) the
//            orthonormal basis of Frisvad 2012 built from s with +y as its pole; continuous in s except
//            for a sun straight below); -s and the ring stop at depth 7,
//   P      = (1/(2 + R)) sum_j exp(-tau_j)     (probability that a photon scattered isotropically at x
//            leaves the medium without interacting again: the escape probability),
//   W      = 1 - P                             (the probability that it scatters again),
//   tau_i  = optical depth along K fixed upward directions w_i (equal-area Fibonacci points on the
//            upper hemisphere: cos(theta_i) = 1 - (i + 1/2)/K, phi_i = i x golden angle),
//   M(tau) = exp(-tau) + sum_{n=1}^{N-1} (b albedo W)^n exp(-a^n tau)      (per colour channel),
//   g      = E / (4 pi) x M(tau_s) + ambient / 2 x (1/K) sum_i M(tau_i).
// The n >= 1 terms are the multiple-scattering octaves of Wrenninge, Kulla & Lundqvist, "Oz: the Great
// and Volumetric", SIGGRAPH 2013 Talks (extinction attenuated by a^n, contribution b^n; their phase
// eccentricity c^n is moot for the isotropic phase), each weighted by W^n: octave n needs n more
// interactions, and each happens with the escape-probability estimate W (the first-flight escape
// probability of escape-probability methods in radiative transfer, e.g. Rybicki, "Escape probability
// methods", in Methods in Radiative Transfer, Kalkofen (ed.), Cambridge University Press 1984). In a
// thin medium W ~ tau, so octave n is O(tau^n): single scattering is exact to first order and the
// second-order term has the right order; deep in a thick cloud W -> 1 and the sum is plain Oz. a and b
// were fitted against Mitsuba 3 path tracing on one cloud, N and R chosen (tools/mitsuba_compare.py,
// docs/lighting.md, which also records the checks on other optical thicknesses, another cloud and the
// sky term). Every term of M decreases with tau and W < 1: g <= radianceUpperBound(params).
//
// March: the ray x + t w (t in metres, w unit in world) is clipped to the lattice bbox [0, dims - 1]^3
// (the mesh field is 0 outside it) and integrated with the midpoint rule; the step is stepVoxels
// lattice units along the ray's dominant lattice axis. For an axis-aligned ray from a vertex the
// midpoints fall at half-integers, where the trilinear field is linear between samples: the optical
// depth is then exact (to float rounding of the samples). Otherwise the error is the midpoint rule's,
// O(step^2 x f''), plus the difference between trilinear and the mesh's Kuhn-linear field (both
// interpolate the same vertex values; they agree on cell edges along axes). The sun and sky rays stop once
// tau > min(kLightingMaxDepth, 13.9 / a^(N-1)) (every term above is then below 1e-6 of its value at
// tau = 0). The sky rays march with the coarse step stepVoxels x skyStepFactor, the escape rays (-s and
// the ring) with stepVoxels x escapeStepFactor, and stop at depth kEscapeMaxDepth (exp(-7) < 1e-3).
// With N = 1 (single scattering only) the escape rays are not marched.
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace nebel {

struct SunHorizon;
struct VolumeShadows;
struct SkyShadows;

struct LightingParams {
  glm::vec3 sunDirection{0.0f, 1.0f, 0.0f};  // world, towards the sun (normalised here; 0 -> +y)
  glm::vec3 sunRadiance{0.0f};               // color x intensity (E = pi x this); 0 = no sun
  glm::vec3 ambient{0.0f};                   // sky radiance over the upper hemisphere
  glm::vec3 albedo{1.0f};                    // single-scattering albedo (the octaves use albedo^n)
  double extinctionPerDensity = 0.1;         // rho(f) = extinctionPerDensity x f, per metre
  double stepVoxels = 1.0;                   // march step, lattice units along the dominant axis
  double skyStepFactor = 2.0;                // sky rays: step x this
  double escapeStepFactor = 3.0;             // escape rays: step x this
  int marchSteps = 4096;                     // at most this many steps per ray
  int skyDirections = 6;                     // K; 0 = the sky is unoccluded (tau_i = 0)
  int octaves = 12;                          // N (1 = single scattering only)
  double octaveExtinction = 0.82;            // a (fitted, docs/lighting.md)
  double octaveContribution = 0.89;          // b (fitted, docs/lighting.md)
  int escapeRing = 6;                        // R: escape directions around the sun's equator (plus +-s)
  // The terrain's shadow (not owned; null or empty: none): the sun's terms of a vertex the terrain hides
  // the sun from are 0 (terrain/sun_horizon.h SunHorizon::lit at its world position; the sky's stay).
  const SunHorizon* terrainShadow = nullptr;
  // The other volumes' shadow (not owned; null: none): their optical depth towards the sun
  // (optics/volume_shadow.h) at a vertex adds to its own tau_s in the sun's terms (M(tau_s + outside):
  // the octaves see the other cloud as more of the medium on the sun's path; W stays the cloud's own).
  const VolumeShadows* volumeShadows = nullptr;
  int shadowSelf = -1;  // the scene volume lit: its own map is not counted (its march is)
  // The other volumes' occlusion of the sky (not owned; null: none; used where its directions are the K
  // sky directions): their optical depth along sky direction i at a vertex adds to its own tau_i.
  const SkyShadows* skyShadows = nullptr;
  // The phase function of single scattering (docs/lighting.md "Phase functions"). g itself is always the
  // isotropic source; a view of direction w adds (4 pi p(s . w) - 1) x E/(4 pi) x T_sun per vertex
  // (singleScatteringPhaseGain), per pixel in the raster and per ray in the reference.
  PhaseDesc phase;
  // The accurate setting (scene key quality.walks; optics/walks.h): above 0, the multiply scattered light
  // is this many random walks per vertex instead of the octaves (which are then off: N = 1 above).
  int walkPaths = 0;
  int walkMaxCollisions = 1024;  // a walk ends after this many collisions (its later light is dropped)
  uint32_t walkSeed = 1;
  // With a phase other than isotropic, each next direction also drawn from the phase around the sun
  // (multiple importance sampling with the phase's own; optics/walks.h).
  bool walkSunLobe = true;
  // Where the renderer runs them (the reference always on the CPU: multipleScatteringWalks).
  WalkDevice walkDevice = WalkDevice::Gpu;
  // View-dependent walks (cloudLighting: walks with a phase other than isotropic): J_ms per vertex
  // towards this eye (world) instead of its mean over directions (optics/walks.h).
  bool walkTowardsEye = false;
  glm::dvec3 walkEye{0.0};
};

// 4 pi p(mu) for mu = cos of the angle between the sun's direction s and a view ray's direction w
// (mu = 1: looking into the sun, forward scattering); 1 for the isotropic phase. Henyey-Greenstein:
// (1 - g^2) / (1 + g^2 - 2 g mu)^1.5; two-lobe: weight HG(g_forward) + (1 - weight) HG(g_back).
double phase4pi(const PhaseDesc& phase, double mu);
// Its largest value over mu (the pre-integration table's g axis: radianceUpperBound).
double phase4piMax(const PhaseDesc& phase);
// The octaves' depth scale s = 1 - mean cosine of the phase (similarity: a forward phase's multiply
// scattered light sees the transport extinction (1 - g) rho; 1 for the isotropic phase, clamped to
// [0.01, 1.99]): every octave n >= 1 and the escape weight W see s tau, the single scattering tau.
double octaveDepthScale(const PhaseDesc& phase);

// Optical depth between world point p and the sun outside the lit volume's own lattice: the other
// volumes' (params.volumeShadows), or kBehindTerrain where the terrain hides the sun
// (params.terrainShadow). radiance.comp's binding 4 holds it per vertex.
inline constexpr double kBehindTerrain = 1e30;
// The most sky directions whose other volumes' depths binding 4 carries (more: the sky unoccluded by them).
inline constexpr int kMaxSkyDirectionsOutside = 8;
double sunDepthOutside(const LightingParams& params, const glm::dvec3& p);
// Whether params has anything sunDepthOutside would not give 0 for.
bool hasSunDepthOutside(const LightingParams& params);
// Whether the sky's terms see other volumes: an ambient, params.skyShadows along the K sky directions,
// and a volume in it other than params.shadowSelf.
bool hasSkyDepthOutside(const LightingParams& params);
// radiance.comp binding 4 per vertex: 0 floats (nothing outside), or 1 (sunDepthOutside) + K (where
// hasSkyDepthOutside: the other volumes' optical depth along each sky direction, skyDirections(K)).
int depthOutsideStride(const LightingParams& params);
// Those floats at world point p (out[0, stride)), stride = depthOutsideStride(params) (computed once by
// the caller: it is the same for every point).
void depthsOutside(const LightingParams& params, int stride, const glm::dvec3& p, float* out);

// Stop marching beyond this optical depth (see above).
inline constexpr double kLightingMaxDepth = 120.0;
// The escape rays stop beyond this depth (exp(-7) < 1e-3 of the escape probability).
inline constexpr double kEscapeMaxDepth = 7.0;

// The scene's sun and ambient (no sun when scene.sun.enabled is false).
LightingParams lightingFromScene(const SceneDesc& scene, double extinctionPerDensity);
// The lighting of one `optics: cloud` volume: the scene's sun and sky, the volume's k and albedo.
LightingParams cloudLighting(const SceneDesc& scene, const VolumeDesc& volume);
// An upper bound of every channel of g (with walks, of the deterministic part: the walks' J_ms not
// included, the caller adds its largest value): every term of M decreases with tau and W <= 1, so
// M(tau) <= M(0)|_{W=1} = 1 + sum_{n=1}^{N-1} (b albedo)^n; the pre-integration table's g axis (with a
// phase, the single-scattering term's gain up to phase4piMax - 1 added).
double radianceUpperBound(const LightingParams& params);

// A dense box of density values in lattice coordinates (x fastest): the march's random-access input,
// and what the GPU pass reads as a 3D texture.
struct DensityGrid {
  glm::ivec3 dims{0};
  std::vector<float> values;  // f(x, y, z) = values[x + dims.x * (y + dims.y * z)]
  glm::dmat4 worldFromLattice{1.0};
  size_t index(int x, int y, int z) const { return size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z)); }
  size_t index(const glm::ivec3& p) const { return index(p.x, p.y, p.z); }
  float at(int x, int y, int z) const { return values[index(x, y, z)]; }
  double sample(const glm::dvec3& p) const;  // trilinear, p clamped to [0, dims - 1]
  // The mesh's own field (lattice_mesh.h: linear in each cell's Kuhn tets, the renderer's and the
  // reference's), p clamped alike.
  double sampleKuhn(const glm::dvec3& p) const;
};

// The mesh's vertex values on its lattice bbox (vertexDims), 0 where the mesh has no vertex.
// UserError above 2^30 lattice points (4 GiB).
DensityGrid denseGridOf(const LatticeMesh& mesh);

// Optical depth of `grid` from lattice point p along the world unit direction dirWorld (clipped to the
// bbox; stops beyond maxDepth), with rho = extinctionPerDensity x f.
double marchOpticalDepth(const DensityGrid& grid, const glm::dmat3& latticeFromWorld, const glm::dvec3& p,
                         const glm::dvec3& dirWorld, const LightingParams& params, double maxDepth = kLightingMaxDepth);

// Frisvad's orthonormal basis (u, v, s) of the unit vector s with +y as its pole (JGT 16(3), 2012):
// continuous in s except near s = -y, where a fixed basis takes over.
void orthonormalBasis(const glm::dvec3& s, glm::dvec3& u, glm::dvec3& v);

// The K upward directions (world) of the sky estimate.
std::vector<glm::dvec3> skyDirections(int k);
// The escape directions (world) for the sun direction s: +s, -s, then the ring of `ring` around s.
std::vector<glm::dvec3> escapeDirections(const glm::dvec3& s, int ring);

// The escape-probability weight W at lattice point p (see above), for the params' sun direction.
double scatterAgainProbability(const DensityGrid& grid, const glm::dvec3& p, const LightingParams& params);

// g at lattice point p (see above).
glm::vec3 vertexRadianceAt(const DensityGrid& grid, const glm::dvec3& p, const LightingParams& params);

// g at every vertex of the mesh (index = vertex index), and at every point of a dense grid (x fastest).
// Deterministic: each vertex is computed on its own.
std::vector<glm::vec3> computeVertexRadiance(const LatticeMesh& mesh, const LightingParams& params);
// And each vertex's transmittance to the sun, exp(-(tau_s + sunDepthOutside)) (the radiance pass's alpha).
// With params.walkPaths > 0 the octaves are off and the walks' J_ms (optics/walks.h) is added; walkStats
// (may be null) then gets their counts.
struct WalkStats;
std::vector<glm::vec3> computeVertexRadiance(const LatticeMesh& mesh, const LightingParams& params,
                                             std::vector<float>& sunTransmittance, WalkStats* walkStats = nullptr);
// params with the octaves off where the walks replace them (walkPaths > 0): the deterministic terms'
// parameters (what radiance.comp computes; the walks' J_ms is added to it).
LightingParams deterministicPart(const LightingParams& params);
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
  glm::ivec4 counts;         // x = octaves N, y = sky directions K, z = marchSteps, w = escape ring R
  glm::vec4 coarse;          // x = sky step (stepVoxels x skyStepFactor), y = escape-ray depth cap (7),
                             // z = escape step (stepVoxels x escapeStepFactor), w = 1 when binding 4
                             // holds depthsOutside per vertex (RadiancePass)
  glm::vec4 escapeU;         // xyz = u, the escape ring's first axis (world unit, _|_ s); w = octaveDepthScale
  glm::vec4 escapeV;         // xyz = v, its second axis ((u, v, s) orthonormal); w = the sky depths per
                             // vertex in binding 4 after the sun's (0 or K: depthOutsideStride - 1)
  glm::vec4 walks;           // x = 1 when binding 5 holds the walks' J_ms per vertex (RadiancePass); yzw 0
};
static_assert(sizeof(GpuLightingUniforms) == 224);
GpuLightingUniforms packLightingUniforms(const LatticeMesh& mesh, const LightingParams& params);

}  // namespace nebel
