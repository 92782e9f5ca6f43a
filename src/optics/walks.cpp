// Random walks for the multiply scattered light (walks.h).
#include "optics/walks.h"

#include "core/progress.h"
#include "optics/grid_sampler.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>

namespace nebel {
namespace {

std::atomic<bool> gWalkProgress{false};

// The sun's optical depth per point is stored up to this (exp(-50) ~ 2e-22: none; the terrain's 1e30 too).
constexpr double kMaxSunDepth = 50.0;

// The sun lobe's sample is drawn only where the sun's optical depth is below this (its light there is
// ~exp(-8) = 3e-4 of the sun's a free path further on; the path's own estimate then carries it alone).
constexpr double kLobeMaxSunDepth = 8.0;

// A path ends after kStepsPerCollision x walkMaxCollisions + kMinSteps tentative collisions (WalkStats::truncated).
constexpr int64_t kStepsPerCollision = 64, kMinSteps = 65536;

// PCG32 (O'Neill, "PCG: A Family of Simple Fast Space-Efficient Statistically Good Algorithms for Random
// Number Generation", 2014): XSH RR output, one stream per lattice point.
struct Pcg32 {
  uint64_t state = 0, inc = 1;
  Pcg32(uint64_t seed, uint64_t stream) : inc((stream << 1u) | 1u) {
    next();
    state += seed;
    next();
  }
  uint32_t next() {
    const uint64_t old = state;
    state = old * 6364136223846793005ULL + inc;
    const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u), rot = uint32_t(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
  }
  double uniform() { return double(next()) * 0x1p-32; }  // [0, 1)
};

double hgCosine(double g, double u) {
  if (std::abs(g) < 1e-3) return 1.0 - 2.0 * u;
  const double s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
  return std::clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
}

}  // namespace

void setWalkProgress(bool on) { gWalkProgress = on; }

glm::dvec3 samplePhase(const PhaseDesc& phase, const glm::dvec3& w, double u1, double u2, double u3) {
  double c = 1.0 - 2.0 * u1;
  if (phase.type == PhaseType::HenyeyGreenstein) c = hgCosine(phase.gForward, u1);
  else if (phase.type == PhaseType::TwoLobe) c = hgCosine(u3 < phase.weight ? phase.gForward : phase.gBack, u1);
  const double s = std::sqrt(std::max(0.0, 1.0 - c * c)), phi = 2.0 * std::numbers::pi * u2;
  glm::dvec3 u, v;
  orthonormalBasis(w, u, v);
  return glm::normalize(c * w + s * std::cos(phi) * u + s * std::sin(phi) * v);
}

WalkSetup prepareWalks(const DensityGrid& grid, const LightingParams& params) {
  WalkSetup setup;
  const glm::dvec3 towardsSun(params.sunDirection);
  if (glm::length(towardsSun) > 0.0) setup.sun = glm::normalize(towardsSun);
  const glm::dvec3 sunTerm = 0.25 * glm::dvec3(params.sunRadiance), sky(params.ambient);
  const double k = params.extinctionPerDensity;
  float fMax = 0.0f;
  for (float f : grid.values) fMax = std::max(fMax, f);
  if (params.walkPaths <= 0 || grid.values.empty() || !(k * fMax > 0.0) || (sunTerm == glm::dvec3(0.0) && sky == glm::dvec3(0.0)))
    return setup;
  const glm::ivec3 n = grid.dims;
  const size_t nx = size_t(n.x), nxy = nx * size_t(n.y);
  // The points within one cell of a nonzero value (every corner of a cell with density is one).
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        bool near = false;
        for (int dz = -1; dz <= 1 && !near; ++dz)
          for (int dy = -1; dy <= 1 && !near; ++dy)
            for (int dx = -1; dx <= 1 && !near; ++dx) {
              const int a = x + dx, b = y + dy, c = z + dz;
              near = a >= 0 && b >= 0 && c >= 0 && a < n.x && b < n.y && c < n.z && grid.at(a, b, c) > 0.0f;
            }
        if (near) setup.points.push_back(uint32_t(grid.index(x, y, z)));
      }
  // The transmittance to the sun at those points: the cloud's own march and what lies outside it.
  const glm::dmat3 latticeFromWorld = glm::inverse(glm::dmat3(grid.worldFromLattice));
  setup.sunDepth.dims = n;  // the optical depth, interpolated before the exponential (exact for a linear depth)
  setup.sunDepth.worldFromLattice = grid.worldFromLattice;
  setup.sunDepth.values.assign(grid.values.size(), 0.0f);
  setup.lit = sunTerm != glm::dvec3(0.0);
  setup.majorant = k * double(fMax);
  setup.maxSteps = int64_t(kStepsPerCollision) * std::max(params.walkMaxCollisions, 1) + kMinSteps;
  if (setup.lit)
    tbb::parallel_for(tbb::blocked_range<size_t>(0, setup.points.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t j = r.begin(); j != r.end(); ++j) {
        const size_t i = setup.points[j];
        const glm::dvec3 p(double(i % nx), double((i % nxy) / nx), double(i / nxy));
        const double tau = marchOpticalDepth(grid, latticeFromWorld, p, setup.sun, params, 13.9) +
                           sunDepthOutside(params, glm::dvec3(grid.worldFromLattice * glm::dvec4(p, 1.0)));
        setup.sunDepth.values[i] = float(std::min(tau, kMaxSunDepth));
      }
    });
  return setup;
}

GpuWalkUniforms packWalkUniforms(const DensityGrid& grid, const LightingParams& params, const WalkSetup& setup,
                                 uint32_t targets) {
  GpuWalkUniforms u{};
  const glm::dmat3 worldFromLattice(grid.worldFromLattice), latticeFromWorld = glm::inverse(worldFromLattice);
  u.latticeFromWorld = glm::mat4(glm::mat3(latticeFromWorld));
  u.worldFromLattice = glm::mat4(glm::mat3(worldFromLattice));
  u.sun = glm::vec4(glm::vec3(setup.sun), setup.lit ? 1.0f : 0.0f);
  u.sunTerm = glm::vec4(0.25f * params.sunRadiance, float(setup.majorant));
  u.sky = glm::vec4(params.ambient, float(params.extinctionPerDensity));
  u.albedo = glm::vec4(params.albedo, 0.0f);
  u.phase = glm::vec4(float(int(params.phase.type)), float(params.phase.gForward), float(params.phase.gBack),
                      float(params.phase.weight));
  const glm::dvec3 eye = glm::inverse(grid.worldFromLattice) * glm::dvec4(params.walkEye, 1.0);
  u.eye = glm::vec4(glm::vec3(eye), params.walkTowardsEye ? 1.0f : 0.0f);
  u.dims = glm::ivec4(grid.dims, int(targets));
  const int paths = std::max(params.walkPaths, 1), strataU = std::max(int(std::sqrt(double(paths))), 1);
  u.counts = glm::ivec4(paths, strataU, paths / strataU, std::max(params.walkMaxCollisions, 1));
  const bool sunLobe = setup.lit && params.walkSunLobe && !params.phase.isotropic();
  u.limits = glm::ivec4(int(std::min<int64_t>(setup.maxSteps, INT32_MAX)), int(params.walkSeed), sunLobe ? 1 : 0, 0);
  return u;
}

bool walkProgress() { return gWalkProgress.load(); }

std::vector<glm::vec3> multipleScatteringWalks(const DensityGrid& grid, const LightingParams& params, WalkStats* stats,
                                               const WalkSetup* given) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<glm::vec3> out;
  WalkSetup own;
  if (!given) own = prepareWalks(grid, params);
  const WalkSetup& setup = given ? *given : own;
  if (setup.points.empty()) return out;
  const glm::dvec3 sunTerm = 0.25 * glm::dvec3(params.sunRadiance), sky(params.ambient);
  const double k = params.extinctionPerDensity;
  out.assign(grid.values.size(), glm::vec3(0.0f));
  const glm::ivec3 n = grid.dims;
  const size_t nx = size_t(n.x), nxy = nx * size_t(n.y);
  const std::vector<uint32_t>& points = setup.points;
  const glm::dmat3 latticeFromWorld = glm::inverse(glm::dmat3(grid.worldFromLattice));
  const glm::dvec3& sun = setup.sun;
  const bool lit = setup.lit;
  auto position = [&](size_t i) { return glm::dvec3(double(i % nx), double((i % nxy) / nx), double(i / nxy)); };
  const FastSampler density(grid), sunDepth(setup.sunDepth);
  const double majorant = setup.majorant;
  const glm::dvec3 hi(n - 1);
  const glm::dvec3 albedo(params.albedo);
  const int paths = params.walkPaths, maxCollisions = std::max(params.walkMaxCollisions, 1);
  const int strataU = std::max(int(std::sqrt(double(paths))), 1), strataV = paths / strataU, strata = strataU * strataV;
  // The tentative collisions a path may take: null ones cost as much as real ones, and a majorant set
  // by a dense core makes many of them across the thin rest of the box.
  const int64_t maxSteps = setup.maxSteps;
  // The sun's lobe as a second strategy for each next direction (walks.h: with a phase other than
  // isotropic), combined with the phase's by the balance heuristic.
  const bool sunLobe = lit && params.walkSunLobe && !params.phase.isotropic();
  std::atomic<uint64_t> collisionsTotal{0}, truncatedTotal{0};
  Progress progress("nebel: lighting walks", "lattice point", int64_t(points.size()), gWalkProgress.load(),
                    Progress::Lines::EachTenth);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, points.size(), 8), [&](const tbb::blocked_range<size_t>& r) {
    uint64_t collisions = 0, truncated = 0;
    for (size_t j = r.begin(); j != r.end(); ++j) {
      const size_t i = points[j];
      Pcg32 rng(params.walkSeed, i);
      const glm::dvec3 start = position(i);
      // Towards the eye: v from the eye to the point (an eye on the point itself: the mean, as without).
      const glm::dvec3 toPoint = glm::dvec3(grid.worldFromLattice * glm::dvec4(start, 1.0)) - params.walkEye;
      const bool towardsEye = params.walkTowardsEye && glm::length(toPoint) > 1e-9;
      const glm::dvec3 v = towardsEye ? glm::normalize(toPoint) : glm::dvec3(0.0, 1.0, 0.0);
      glm::dvec3 acc(0.0);
      // The sun lobe's strategy from q, after a scatter event whose phase-drawn direction has 4 pi pdf
      // phaseOf(w): a direction w2 from the phase around the sun, a free flight along it, and at its
      // collision y the sun's light weight x albedo x E x Pa Pb / (Pa + Pb) x T_sun(y), Pa = phaseOf(w2),
      // Pb = 4 pi p(w2 . s) (the balance heuristic's share of h / pdf_b).
      auto sunwardSample = [&](const glm::dvec3& q0, const glm::dvec3& weight, auto phaseOf) {
        const double r1 = rng.uniform(), r2 = rng.uniform(), r3 = rng.uniform();
        const glm::dvec3 w2 = samplePhase(params.phase, sun, r1, r2, r3);
        const glm::dvec3 d2 = latticeFromWorld * w2;
        glm::dvec3 q = q0;
        for (int64_t steps = 0; steps < maxSteps; ++steps) {
          q += (-std::log1p(-rng.uniform()) / majorant) * d2;
          if (q.x < 0.0 || q.y < 0.0 || q.z < 0.0 || q.x > hi.x || q.y > hi.y || q.z > hi.z) return;
          const double rho = k * double(density(float(q.x), float(q.y), float(q.z)));
          if (rng.uniform() * majorant >= rho) continue;
          const double pa = phaseOf(w2), pb = phase4pi(params.phase, glm::dot(w2, sun));
          acc += weight * albedo * sunTerm *
                 (pa * pb / std::max(pa + pb, 1e-300) * std::exp(-double(sunDepth(float(q.x), float(q.y), float(q.z)))));
          return;
        }
      };
      const auto startPdf = [&](const glm::dvec3& w2) { return towardsEye ? phase4pi(params.phase, glm::dot(v, w2)) : 1.0; };
      for (int path = 0; path < paths; ++path) {
        // The first direction stratified: the paths' (u1, u2) on a strataU x strataV grid, jittered.
        const double u1 = path < strata ? (double(path % strataU) + rng.uniform()) / strataU : rng.uniform();
        const double u2 = path < strata ? (double(path / strataU) + rng.uniform()) / strataV : rng.uniform();
        const double cz = 1.0 - 2.0 * u1, phi = 2.0 * std::numbers::pi * u2;
        const double sz = std::sqrt(std::max(0.0, 1.0 - cz * cz));
        glm::dvec3 w(sz * std::cos(phi), cz, sz * std::sin(phi)), p = start, weight(1.0);
        if (towardsEye) w = samplePhase(params.phase, v, 0.5 * (1.0 - cz), phi / (2.0 * std::numbers::pi), rng.uniform());
        double pa = startPdf(w);  // 4 pi x the pdf of w under the phase's strategy
        // Whether the last scatter event drew the sun lobe's sample too (not where the sun is all but gone).
        bool lobe = sunLobe && double(sunDepth(float(start.x), float(start.y), float(start.z))) < kLobeMaxSunDepth;
        if (lobe) sunwardSample(start, weight, startPdf);
        glm::dvec3 d = latticeFromWorld * w;  // lattice units per metre
        int hits = 0;
        for (int64_t steps = 0;; ++steps) {
          if (steps >= maxSteps) {  // a thin path through a box with a far denser core: given up
            ++truncated;
            break;
          }
          p += (-std::log1p(-rng.uniform()) / majorant) * d;
          if (p.x < 0.0 || p.y < 0.0 || p.z < 0.0 || p.x > hi.x || p.y > hi.y || p.z > hi.z) {
            if (hits > 0 && w.y > 0.0) acc += weight * sky;  // out of the box: the field is 0 beyond it
            break;
          }
          const double rho = k * double(density(float(p.x), float(p.y), float(p.z)));
          if (rng.uniform() * majorant >= rho) continue;  // a null collision
          ++hits;
          weight *= albedo;
          if (lit) {
            const double pb = phase4pi(params.phase, glm::dot(w, sun));
            acc += weight * sunTerm *
                   ((lobe ? pa * pb / std::max(pa + pb, 1e-300) : pb) *
                    std::exp(-double(sunDepth(float(p.x), float(p.y), float(p.z)))));
          }
          if (hits >= maxCollisions) break;
          const double wMax = std::max({weight.x, weight.y, weight.z});
          if (wMax < 1e-3) {
            if (rng.uniform() >= 0.1) break;
            weight *= 10.0;
          }
          const glm::dvec3 from = w;
          lobe = sunLobe && double(sunDepth(float(p.x), float(p.y), float(p.z))) < kLobeMaxSunDepth;
          if (lobe) sunwardSample(p, weight, [&](const glm::dvec3& w2) { return phase4pi(params.phase, glm::dot(from, w2)); });
          const double r1 = rng.uniform(), r2 = rng.uniform(), r3 = rng.uniform();
          w = samplePhase(params.phase, from, r1, r2, r3);
          pa = phase4pi(params.phase, glm::dot(from, w));
          d = latticeFromWorld * w;
        }
        collisions += uint64_t(hits);
      }
      out[i] = glm::vec3(acc / double(paths));
    }
    collisionsTotal += collisions;
    truncatedTotal += truncated;
    progress.advance(int64_t(r.size()));
  });
  if (stats) {
    stats->points = points.size();
    stats->collisions = collisionsTotal.load();
    stats->truncated = truncatedTotal.load();
    stats->ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    stats->runs = 1;
  }
  return out;
}

}  // namespace nebel
