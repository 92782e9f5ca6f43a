// The accurate lighting setting (scene key `quality.walks`; docs/lighting.md "Random walks"): the multiply
// scattered part of a cloud's source function, J_ms, by Monte Carlo random walks from every lattice point,
// on the CPU (TBB) once before the first frame. It replaces the octaves (lighting.h: N = 1 then), so
//   g = E / (4 pi) T_sun + ambient / 2 x (1/K) sum_i exp(-tau_i) + J_ms,
// the first two terms as lighting.h computes them (single scattering of the sun, its phase per pixel; the
// unscattered sky), J_ms the light that scattered at least once more before reaching the vertex:
//   J_ms(x) = (1 / 4 pi) integral over the sphere of L_ms(x, w) dw   (its mean over outgoing directions).
// With a phase other than isotropic (LightingParams::walkTowardsEye) the mean over directions loses the
// forward lobe of the multiply scattered light (measured: 30-170% per pixel at g = 0.6-0.85), so J_ms is
// then the in-scattered radiance towards the eye, J_ms(x, v) = integral p(v . w) L_ms(x, w) dw with
// v = (x - eye) / |x - eye|, and the per-pixel phase of the single scattering stays as it is.
// Estimator, per path (adjoint: the path follows the light backwards from x):
//   - a direction w uniform on the sphere (J is the mean over directions), or drawn from the phase around
//     v (towards the eye), weight 1 (per colour channel); the paths' first directions are stratified (a
//     jittered sqrt(N) x N/sqrt(N) grid of the two numbers that draw them);
//   - free flights by delta tracking in the trilinear field rho = k f (the lighting's field, lighting.h)
//     with the majorant k max f: a tentative collision at y is real with probability rho(y) / majorant;
//   - at a real collision: weight x= albedo; next-event estimation of the sun,
//       weight x E x p(w . s) x T_sun(y),   p the volume's phase (HG or two-lobe, normalised: 1/(4 pi) iso),
//     T_sun(y) trilinear in the per-point transmittance to the sun (the cloud's own march plus what lies
//     outside it: the other volumes' shadow maps, the terrain's shadow; lighting.h sunDepthOutside);
//     then a new direction from the phase around w (the scattering angle's cosine w . w');
//   - with a phase other than isotropic (LightingParams::walkSunLobe), at the start and at each collision
//     the path goes on, a second strategy for the next direction: w2 from the phase around the sun s, a
//     free flight along it and the sun at its collision y2, combined with the phase's strategy (the
//     path's own next direction, whose next collision's sun estimate it shares) by the balance heuristic
//     (Veach 1997): with Pa = 4 pi p(w . w2) (1 after a uniform first direction), Pb = 4 pi p(w2 . s),
//       the extra sample adds weight x albedo x E x Pa Pb / (Pa + Pb) x T_sun(y2),
//       the path's next sun estimate is weighted Pa / (Pa + Pb) (its own Pa, Pb).
//     Unbiased (each part of the one-scatter-more integral counted once); the forward lobe's rare
//     alignments with the sun, which the phase alone finds by chance, are drawn on purpose: at g = 0.6 on
//     the test blob the per-vertex noise falls from 6.0% to 3.2% at 64 walks, at the cost of a free
//     flight per collision;
//   - on leaving the lattice box after at least one collision, going up (w.y > 0): weight x ambient (the
//     sky's radiance; the other volumes' occlusion of it and light from below are not counted, as in the
//     octaves); a path ends there, or after LightingParams::walkMaxCollisions collisions; below a weight
//     of 1e-3 Russian roulette (survival 1/10) ends it without bias. A path that makes 64 x
//     walkMaxCollisions + 65536 tentative collisions (a majorant set by a far denser core, crossing the
//     thin rest of the box) is given up (WalkStats::truncated; RadiancePass names it in a notice).
// Each point's random numbers depend only on its lattice index and the seed (PCG32), so the result is
// the same with any number of threads, and a renderer with quality.walk_device "cpu" and the reference
// read the same values. The GPU's walks (glsl/walks.comp, render/walk_pass.h) are the same estimator in
// float with their own random numbers (a counter-based hash per path): the same J_ms within its noise.
#pragma once

#include "optics/lighting.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace nebel {

struct WalkStats {
  size_t points = 0;        // lattice points walked from (within one cell of a nonzero value)
  uint64_t collisions = 0;  // real collisions over all paths
  uint64_t truncated = 0;   // paths given up after 64 x walkMaxCollisions + 65536 tentative collisions
  double ms = 0.0;          // wall time
  int runs = 0;             // the calls summed (a view-dependent pass redoes its walks as the eye moves)
};

// What the walks start from, on the CPU or the GPU: the points walked from and the sun's optical depth.
struct WalkSetup {
  std::vector<uint32_t> points;  // lattice indices (x fastest) within one cell (Chebyshev) of a nonzero value
  DensityGrid sunDepth;          // optical depth to the sun at those points (at most 50), 0 elsewhere
  glm::dvec3 sun{0.0, 1.0, 0.0};  // unit, towards the sun (params.sunDirection normalised; up if zero)
  double majorant = 0.0;         // k x max f: the delta tracking's
  bool lit = false;              // a sun lights the cloud (else only the sky: no next-event estimation)
  int64_t maxSteps = 0;          // tentative collisions before a path is given up (WalkStats::truncated)
};
// Empty points when params.walkPaths <= 0 or nothing lights the cloud. Independent of the eye.
WalkSetup prepareWalks(const DensityGrid& grid, const LightingParams& params);

// J_ms (rgb) at every point of `grid` (x fastest), params.walkPaths paths from each point within one cell
// (Chebyshev distance) of a nonzero value, 0 elsewhere (no cell containing such a point has any density).
// Empty when params.walkPaths <= 0 or nothing lights the cloud. `setup`: prepareWalks(grid, params) when
// the caller keeps it (a view-dependent pass redoing its walks), else computed here.
std::vector<glm::vec3> multipleScatteringWalks(const DensityGrid& grid, const LightingParams& params,
                                               WalkStats* stats = nullptr, const WalkSetup* setup = nullptr);
bool walkProgress();  // setWalkProgress's value

// Whether multipleScatteringWalks reports its progress on stderr (core/progress.h: lattice points, once
// it has run for a second); off by default (tests, libraries), on for the CLI unless --quiet.
void setWalkProgress(bool on);

// A direction drawn from the phase function around the unit vector w (cos(w, result) distributed as the
// phase: Henyey-Greenstein's inversion; a two-lobe mix picks its lobe with u3 < weight), from uniform
// numbers u1 (the cosine), u2 (the azimuth) and u3 in [0, 1).
glm::dvec3 samplePhase(const PhaseDesc& phase, const glm::dvec3& w, double u1, double u2, double u3);

// glsl/walks.comp's uniforms (std140, 224 bytes), filled by packWalkUniforms.
struct GpuWalkUniforms {
  glm::mat4 latticeFromWorld;  // the linear part: world directions to lattice units per metre
  glm::mat4 worldFromLattice;  // the linear part
  glm::vec4 sun;               // xyz world unit towards the sun; w = 1: next-event estimation (setup.lit)
  glm::vec4 sunTerm;           // rgb = sunRadiance / 4 (E p = this x 4 pi p); w = the majorant
  glm::vec4 sky;               // rgb = ambient (collected on leaving upwards); w = k (rho = k f)
  glm::vec4 albedo;            // rgb; w unused
  glm::vec4 phase;             // x = PhaseType (0 isotropic, 1 HG, 2 two-lobe), y = g_forward, z = g_back, w = weight
  glm::vec4 eye;               // xyz = the eye in lattice coordinates; w = 1: towards the eye
  glm::ivec4 dims;             // xyz = the grid's; w = the targets
  glm::ivec4 counts;           // x = paths per point, y, z = the first direction's strata (u, v), w = max collisions
  glm::ivec4 limits;           // x = max tentative collisions a path, y = the seed, z = 1: the sun's lobe; w unused
};
static_assert(sizeof(GpuWalkUniforms) == 272);
GpuWalkUniforms packWalkUniforms(const DensityGrid& grid, const LightingParams& params, const WalkSetup& setup,
                                 uint32_t targets);

}  // namespace nebel
