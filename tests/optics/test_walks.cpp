// The accurate lighting's random walks (optics/walks.h), against closed forms and quadratures.
//
// Tolerances. The walks are Monte Carlo estimates with a fixed seed, so each test is deterministic; its
// bound is 4.5 standard deviations of the estimate (the per-path variance computed by the same
// quadrature as the expectation, where there is one), plus the quadrature's own error (below 1e-3
// relative: 40 k directions, 256 steps along each).
#include "box_mesh.h"

#include "optics/lighting.h"
#include "optics/walks.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <numbers>

using namespace nebel;

namespace {

constexpr double kPi = std::numbers::pi;

DensityGrid uniformGrid(glm::ivec3 dims, glm::dvec3 voxel, float f) {
  DensityGrid g;
  g.dims = dims;
  g.values.assign(size_t(dims.x) * dims.y * dims.z, f);
  g.worldFromLattice = glm::scale(glm::dmat4(1.0), voxel);
  return g;
}

// Equal-area Fibonacci directions on the sphere.
glm::dvec3 fibonacci(int i, int n) {
  const double z = 1.0 - (2.0 * i + 1.0) / n, r = std::sqrt(std::max(0.0, 1.0 - z * z));
  const double phi = i * kPi * (3.0 - std::sqrt(5.0));
  return {r * std::cos(phi), z, r * std::sin(phi)};
}

// The distance (metres) from p (world) along unit w to the box [0, size].
double exitDistance(const glm::dvec3& p, const glm::dvec3& w, const glm::dvec3& size) {
  double t = 1e300;
  for (int a = 0; a < 3; ++a) {
    if (w[a] > 1e-12) t = std::min(t, (size[a] - p[a]) / w[a]);
    if (w[a] < -1e-12) t = std::min(t, -p[a] / w[a]);
  }
  return t;
}

struct Moments {
  double mean = 0.0, second = 0.0;  // E[X], E[X^2] of one path's contribution
};

// One collision's light (walkMaxCollisions 1) in a uniform box of extinction k, the sun straight up:
// X = sunRadiance / 4 x phase4pi(w . s) x exp(-k (H - y)) at the first collision, 0 if the path leaves;
// the first direction from `start` (a density on the sphere).
template <class StartDensity>
Moments oneCollision(const glm::dvec3& x, const glm::dvec3& size, double k, double sunRadiance, const PhaseDesc& phase,
                     StartDensity start) {
  const int dirs = 40000, steps = 256;
  Moments m;
  for (int i = 0; i < dirs; ++i) {
    const glm::dvec3 w = fibonacci(i, dirs);
    const double l = exitDistance(x, w, size), weight = start(w) * 4.0 * kPi / dirs;
    const double c = 0.25 * sunRadiance * phase4pi(phase, w.y);
    double a = 0.0, b = 0.0;
    for (int s = 0; s < steps; ++s) {  // midpoint rule over the free path t in [0, l]
      const double t = (s + 0.5) * l / steps, pdf = k * std::exp(-k * t) * l / steps;
      const double xv = c * std::exp(-k * (size.y - (x.y + t * w.y)));
      a += pdf * xv, b += pdf * xv * xv;
    }
    m.mean += weight * a, m.second += weight * b;
  }
  return m;
}

size_t at(const DensityGrid& g, int x, int y, int z) { return size_t(x) + size_t(g.dims.x) * (y + size_t(g.dims.y) * z); }

}  // namespace

TEST(Walks, PhaseSamplingFollowsThePhase) {
  // The cosine between w and the sampled direction, binned, against the phase's own probabilities
  // (phase4pi / 2 integrated over each bin by Simpson's rule): within 5 binomial standard deviations.
  const PhaseDesc phases[] = {{PhaseType::Isotropic, 0.0, 0.0, 1.0},
                              {PhaseType::HenyeyGreenstein, 0.6, 0.0, 1.0},
                              {PhaseType::HenyeyGreenstein, 0.85, 0.0, 1.0},
                              {PhaseType::HenyeyGreenstein, -0.3, 0.0, 1.0},
                              {PhaseType::TwoLobe, 0.8, -0.3, 0.7}};
  const int n = 200000, bins = 20;
  const glm::dvec3 w = glm::normalize(glm::dvec3(0.3, -0.5, 0.8));
  uint64_t state = 12345;
  auto uniform = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(state >> 11) * 0x1p-53;
  };
  for (const PhaseDesc& ph : phases) {
    std::vector<int> count(bins, 0);
    double meanCos = 0.0;
    for (int i = 0; i < n; ++i) {
      const double u1 = uniform(), u2 = uniform(), u3 = uniform();
      const glm::dvec3 d = samplePhase(ph, w, u1, u2, u3);
      ASSERT_NEAR(glm::length(d), 1.0, 1e-9);
      const double mu = std::clamp(glm::dot(w, d), -1.0, 1.0);
      count[std::min(int((mu + 1.0) / 2.0 * bins), bins - 1)]++;
      meanCos += mu / n;
    }
    for (int b = 0; b < bins; ++b) {
      const double lo = -1.0 + 2.0 * b / bins, hi = lo + 2.0 / bins;
      double p = 0.0;
      const int sub = 200;
      for (int s = 0; s <= sub; ++s) {
        const double mu = lo + (hi - lo) * s / sub, wt = (s == 0 || s == sub) ? 1 : (s % 2 ? 4 : 2);
        p += wt * 0.5 * phase4pi(ph, mu);
      }
      p *= (hi - lo) / (3.0 * sub);
      const double expected = p * n, sigma = std::sqrt(n * p * (1.0 - p));
      EXPECT_NEAR(count[b], expected, 5.0 * sigma + 2.0) << "phase type " << int(ph.type) << " g " << ph.gForward << " bin " << b;
    }
    const double g = ph.type == PhaseType::Isotropic        ? 0.0
                     : ph.type == PhaseType::TwoLobe ? ph.weight * ph.gForward + (1.0 - ph.weight) * ph.gBack
                                                             : ph.gForward;
    EXPECT_NEAR(meanCos, g, 5.0 * std::sqrt(1.0 / n)) << "mean cosine";
  }
}

TEST(Walks, OneCollisionMatchesItsQuadrature) {
  // A uniform box of anisotropic voxels (2 x 1 x 3 m, 4 cells a side), the sun straight up, paths ended at
  // their first collision: the walks' J is then the light scattered once more before the point, whose
  // expectation is a double integral (oneCollision). The sun's depth is linear in y, so its trilinear
  // interpolation is exact. Checked at the centre and off it; isotropic (mean over directions) and a
  // forward HG phase towards an eye (the first direction from the phase around eye -> point).
  const glm::dvec3 voxel(2.0, 1.0, 3.0);
  const DensityGrid grid = uniformGrid({5, 5, 5}, voxel, 1.0f);
  const glm::dvec3 size = 4.0 * voxel;
  LightingParams p;
  p.sunDirection = glm::vec3(0.0f, 1.0f, 0.0f);
  p.sunRadiance = glm::vec3(2.0f);
  p.ambient = glm::vec3(0.0f);
  p.albedo = glm::vec3(1.0f);
  p.extinctionPerDensity = 0.3;  // optical depth 1.2 across y, 2.4 across x, 3.6 across z
  p.walkPaths = 60000;
  p.walkMaxCollisions = 1;
  const glm::ivec3 points[] = {{2, 2, 2}, {1, 3, 1}};
  for (int mode = 0; mode < 2; ++mode) {
    LightingParams q = p;
    if (mode == 1) {
      q.phase = {PhaseType::HenyeyGreenstein, 0.6, 0.0, 1.0};
      q.walkTowardsEye = true;
      q.walkEye = glm::dvec3(-30.0, 2.0, 5.0);
    }
    WalkStats stats;
    const std::vector<glm::vec3> j = multipleScatteringWalks(grid, q, &stats);
    ASSERT_EQ(j.size(), grid.values.size());
    EXPECT_EQ(stats.points, grid.values.size());
    for (const glm::ivec3& pt : points) {
      const glm::dvec3 x = glm::dvec3(pt) * voxel;
      const glm::dvec3 v = glm::normalize(x - q.walkEye);
      const Moments m = oneCollision(x, size, q.extinctionPerDensity, 2.0, q.phase, [&](const glm::dvec3& w) {
        return mode == 0 ? 1.0 / (4.0 * kPi) : phase4pi(q.phase, glm::dot(v, w)) / (4.0 * kPi);
      });
      const double sigma = std::sqrt((m.second - m.mean * m.mean) / q.walkPaths);
      const double got = j[at(grid, pt.x, pt.y, pt.z)].x;
      std::printf("mode %d point (%d, %d, %d): walks %.5f quadrature %.5f (sigma %.1e)\n", mode, pt.x, pt.y, pt.z, got,
                  m.mean, sigma);
      EXPECT_GT(m.mean, 0.05);
      EXPECT_NEAR(got, m.mean, 4.5 * sigma + 1e-3 * m.mean) << "mode " << mode;
      EXPECT_EQ(j[at(grid, pt.x, pt.y, pt.z)].x, j[at(grid, pt.x, pt.y, pt.z)].z) << "grey albedo, grey sun";
    }
  }
}

TEST(Walks, ThinBoxSeesHalfTheSkyOnceMore) {
  // No sun, a sky of radiance A, an optically thin box (depth 0.05 across): the light scattered once
  // more is, to first order in the depth, A / 2 x k x (the mean distance to the box's edge over all
  // directions) (a collision within reach, then half the sphere is the sky). The second order (the box's
  // own attenuation, more collisions) is below 3% here; the noise 4.5 sigma ~ 2.5%.
  const DensityGrid grid = uniformGrid({3, 3, 3}, glm::dvec3(1.0), 1.0f);
  LightingParams p;
  p.sunRadiance = glm::vec3(0.0f);
  p.ambient = glm::vec3(1.5f);
  p.extinctionPerDensity = 0.025;
  p.walkPaths = 400000;
  const std::vector<glm::vec3> j = multipleScatteringWalks(grid, p);
  ASSERT_EQ(j.size(), grid.values.size());
  double meanChord = 0.0;
  const int dirs = 40000;
  for (int i = 0; i < dirs; ++i) meanChord += exitDistance(glm::dvec3(1.0), fibonacci(i, dirs), glm::dvec3(2.0)) / dirs;
  const double expected = 0.5 * 1.5 * p.extinctionPerDensity * meanChord;
  const double got = j[at(grid, 1, 1, 1)].y;
  std::printf("thin box, sky only: walks %.5e first order %.5e (ratio %.4f)\n", got, expected, got / expected);
  EXPECT_NEAR(got / expected, 1.0, 0.055);
}

TEST(Walks, DeterministicLocalAndOnlyWhereLit) {
  // A blob in the middle of a larger grid: the same numbers twice (any thread count), 0 at every point
  // farther than one cell from density, finite and non-negative everywhere; nothing without light or
  // without paths.
  DensityGrid grid = uniformGrid({12, 10, 11}, glm::dvec3(0.5), 0.0f);
  size_t dense = 0;
  for (int z = 4; z <= 6; ++z)
    for (int y = 3; y <= 6; ++y)
      for (int x = 4; x <= 7; ++x) grid.values[at(grid, x, y, z)] = 1.0f + 0.1f * float(x - y), ++dense;
  LightingParams p;
  p.sunDirection = glm::normalize(glm::vec3(0.4f, 0.8f, -0.3f));
  p.sunRadiance = glm::vec3(1.0f, 0.9f, 0.8f);
  p.ambient = glm::vec3(0.2f, 0.3f, 0.5f);
  p.albedo = glm::vec3(0.99f, 0.95f, 0.9f);
  p.extinctionPerDensity = 3.0;
  p.walkPaths = 64;
  WalkStats s1, s2;
  const std::vector<glm::vec3> a = multipleScatteringWalks(grid, p, &s1), b = multipleScatteringWalks(grid, p, &s2);
  ASSERT_EQ(a.size(), grid.values.size());
  EXPECT_EQ(a, b);
  EXPECT_EQ(s1.collisions, s2.collisions);
  EXPECT_GT(s1.collisions, 0u);
  EXPECT_EQ(s1.points, size_t(6 * 6 * 5)) << "the blob (4 x 4 x 3 points) and one point around it";
  EXPECT_LT(dense, s1.points);
  for (int z = 0; z < grid.dims.z; ++z)
    for (int y = 0; y < grid.dims.y; ++y)
      for (int x = 0; x < grid.dims.x; ++x) {
        const glm::vec3 v = a[at(grid, x, y, z)];
        for (int c = 0; c < 3; ++c) {
          ASSERT_TRUE(std::isfinite(v[c]));
          ASSERT_GE(v[c], 0.0f);
        }
        const bool near = x >= 3 && x <= 8 && y >= 2 && y <= 7 && z >= 3 && z <= 7;
        if (!near) ASSERT_EQ(v, glm::vec3(0.0f)) << x << " " << y << " " << z;
      }
  EXPECT_GT(a[at(grid, 5, 5, 5)].x, 0.0f);
  EXPECT_LT(a[at(grid, 5, 5, 5)].z, a[at(grid, 5, 5, 5)].x) << "a redder albedo keeps less blue";
  LightingParams dark = p;
  dark.sunRadiance = glm::vec3(0.0f), dark.ambient = glm::vec3(0.0f);
  EXPECT_TRUE(multipleScatteringWalks(grid, dark).empty());
  LightingParams none = p;
  none.walkPaths = 0;
  EXPECT_TRUE(multipleScatteringWalks(grid, none).empty());
  LightingParams other = p;
  other.walkSeed = 2;
  EXPECT_NE(multipleScatteringWalks(grid, other), a) << "the seed matters";
  // Towards an eye that sits on a lattice point (a camera inside the cloud): finite everywhere.
  LightingParams eye = p;
  eye.phase = {PhaseType::HenyeyGreenstein, 0.85, 0.0, 1.0};
  eye.walkTowardsEye = true;
  eye.walkEye = glm::dvec3(grid.worldFromLattice * glm::dvec4(5.0, 5.0, 5.0, 1.0));
  for (const glm::vec3& v : multipleScatteringWalks(grid, eye))
    for (int c = 0; c < 3; ++c) ASSERT_TRUE(std::isfinite(v[c]) && v[c] >= 0.0f);
}

TEST(Walks, ReplaceTheOctavesInTheLighting) {
  // With walks, g = the octaves' N = 1 terms + the walks' J_ms at each vertex, and the GPU's uniforms ask
  // for one octave; the bound covers the deterministic part.
  LatticeMesh m = test::makeBox({9, 8, 7}, [](glm::ivec3 q) { return 0.2f + 0.1f * float(q.x % 3) + 0.05f * float(q.y); },
                                glm::scale(glm::dmat4(1.0), glm::dvec3(1.5)));
  LightingParams p;
  p.sunDirection = glm::normalize(glm::vec3(-0.3f, 0.9f, 0.2f));
  p.sunRadiance = glm::vec3(2.0f);
  p.ambient = glm::vec3(0.3f);
  p.albedo = glm::vec3(0.98f);
  p.extinctionPerDensity = 0.8;
  p.walkPaths = 32;
  LightingParams single = p;
  single.walkPaths = 0;
  single.octaves = 1;
  EXPECT_EQ(deterministicPart(p).octaves, 1);
  EXPECT_EQ(deterministicPart(single).octaves, 1);
  const std::vector<glm::vec3> g = computeVertexRadiance(m, p), g1 = computeVertexRadiance(m, single);
  const std::vector<glm::vec3> walks = multipleScatteringWalks(denseGridOf(m), p);
  ASSERT_EQ(g.size(), m.values.size());
  const DensityGrid grid = denseGridOf(m);
  double added = 0.0;
  for (size_t v = 0; v < g.size(); ++v) {
    const glm::ivec3 q = m.vertexLattice[v];
    const glm::vec3 j = walks[at(grid, q.x, q.y, q.z)];
    EXPECT_EQ(g[v], g1[v] + j) << v;
    added += j.x;
  }
  EXPECT_GT(added / double(g.size()), 0.01);
  EXPECT_EQ(packLightingUniforms(m, p).counts.x, 1);
  EXPECT_EQ(radianceUpperBound(p), radianceUpperBound(single));
}

TEST(Walks, AFarDenserCoreGivesUpThePathsCrossingTheThinRest) {
  // One lattice point a billion times denser than the rest of a 5 m box: the majorant (1e6 per metre)
  // makes the walks through the thin rest take millions of tentative collisions; they are given up
  // (counted) instead of running for hours, and the result stays finite.
  DensityGrid grid = uniformGrid({6, 6, 6}, glm::dvec3(1.0), 1e-3f);
  grid.values[at(grid, 3, 3, 3)] = 1e6f;
  LightingParams p;
  p.sunRadiance = glm::vec3(1.0f);
  p.extinctionPerDensity = 1.0;
  p.walkPaths = 1;
  WalkStats stats;
  const std::vector<glm::vec3> j = multipleScatteringWalks(grid, p, &stats);
  ASSERT_EQ(j.size(), grid.values.size());
  EXPECT_GT(stats.truncated, 0u);
  for (const glm::vec3& v : j) ASSERT_TRUE(std::isfinite(v.x) && v.x >= 0.0f);
}

TEST(Walks, TheSunLobeLowersTheNoiseNotTheMean) {
  // The sun lobe's strategy (LightingParams::walkSunLobe) is the same integral sampled another way: in a
  // uniform box (optical depth 4 across; then 12, where the lower points lie beyond the sun depth of 8
  // below which alone the lobe is sampled) lit from straight above and seen from above (front-lit, the
  // light turned back by ~160 degrees), HG g = 0.85, the lattice's total J with it and without agree
  // within 4.5 sigma of the difference of their means over 8 seeds each (sigma from the seeds' spread),
  // and the per-point noise (the mean relative difference between two seeds) is lower with it.
  const DensityGrid grid = uniformGrid({9, 9, 9}, glm::dvec3(1.0), 1.0f);
  LightingParams p;
  p.sunDirection = glm::vec3(0.0f, 1.0f, 0.0f);
  p.sunRadiance = glm::vec3(1.0f);
  p.ambient = glm::vec3(0.0f);
  p.albedo = glm::vec3(0.99f);
  p.extinctionPerDensity = 0.5;
  p.phase = {PhaseType::HenyeyGreenstein, 0.85, 0.0, 1.0};
  p.walkPaths = 512;
  p.walkTowardsEye = true;
  p.walkEye = glm::dvec3(4.0, 40.0, 16.0);
  constexpr int kSeeds = 8;
  struct Runs {
    std::vector<std::vector<glm::vec3>> j;
    double mean = 0.0, variance = 0.0;  // of the totals
  };
  auto runs = [&](bool lobe) {
    Runs r;
    std::vector<double> totals;
    for (int seed = 1; seed <= kSeeds; ++seed) {
      LightingParams q = p;
      q.walkSunLobe = lobe;
      q.walkSeed = uint32_t(seed);
      r.j.push_back(multipleScatteringWalks(grid, q));
      double t = 0.0;
      for (const glm::vec3& v : r.j.back()) t += v.x;
      totals.push_back(t);
      r.mean += t / kSeeds;
    }
    for (double t : totals) r.variance += (t - r.mean) * (t - r.mean) / (kSeeds - 1);
    return r;
  };
  auto noise = [](const Runs& r) {  // mean over points and seed pairs (1, 2), (3, 4), ...
    double s = 0.0;
    size_t n = 0;
    for (int k = 0; k + 1 < kSeeds; k += 2)
      for (size_t i = 0; i < r.j[k].size(); ++i, ++n) {
        const double a = r.j[k][i].x, b = r.j[k + 1][i].x;
        s += std::abs(a - b) / (0.5 * (a + b) + 1e-30);
      }
    return s / double(n);
  };
  for (double k : {0.5, 1.5}) {
  p.extinctionPerDensity = k;
  const Runs lobe = runs(true), phase = runs(false);
  const double sigma = std::sqrt((lobe.variance + phase.variance) / kSeeds), diff = lobe.mean - phase.mean;
  const double nLobe = noise(lobe), nPhase = noise(phase);
  std::printf("k %.1f, sun lobe: total %.4f (sd %.4f), phase only %.4f (sd %.4f): difference %.2f sigma; per-point noise "
              "%.1f%% vs %.1f%%\n",
              k, lobe.mean, std::sqrt(lobe.variance), phase.mean, std::sqrt(phase.variance), diff / sigma, 100.0 * nLobe,
              100.0 * nPhase);
  EXPECT_GT(lobe.mean, 0.0);
  EXPECT_LE(std::abs(diff), 4.5 * sigma);
  EXPECT_LT(nLobe, 0.9 * nPhase);
  }
}
