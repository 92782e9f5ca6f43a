// Cloud lighting (optics/lighting.h) against closed forms and the exact optical depth of the mesh's
// Kuhn-linear field (the reference renderer's), plus the timing bound and the hook that
// tools/mitsuba_compare.py drives (NEBEL_LIGHTING_INPUT).
#include "box_mesh.h"
#include "optics/lighting.h"
#include "optics/reference.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <sstream>
#include <string>

using namespace nebel;

namespace {

using test::makeBox;

uint32_t vid(const LatticeMesh& m, glm::ivec3 p) { return uint32_t(p.x + m.vertexDims.x * (p.y + m.vertexDims.y * p.z)); }

LightingParams singleOnly() {
  LightingParams p;
  p.sunRadiance = glm::vec3(4.0f, 2.0f, 1.0f);
  p.octaves = 1;
  p.skyDirections = 0;
  return p;
}

// A smooth blob with a noisy edge, values in [0, 1], zero on the bbox faces.
float blob(glm::ivec3 p, int n) {
  const glm::dvec3 c(0.5 * (n - 1)), q = (glm::dvec3(p) - c) / (0.5 * (n - 1));
  const double r2 = glm::dot(q, q);
  const double wobble = 0.15 * std::sin(5.0 * q.x + 1.0) * std::cos(4.0 * q.y) * std::sin(3.0 * q.z + 2.0);
  const double v = std::exp(-3.0 * r2) * (1.0 + wobble) - 0.05;
  return p.x == 0 || p.y == 0 || p.z == 0 || p.x == n - 1 || p.y == n - 1 || p.z == n - 1 ? 0.0f : float(std::max(v, 0.0));
}

}  // namespace

TEST(Lighting, SlabFromAboveIsBeerLambertExactly) {
  // Uniform slab f = 0.7, 2 m voxels, sun straight down the y axis: tau = rho x (top - y) exactly.
  const glm::ivec3 dims(5, 9, 4);
  LatticeMesh m = makeBox(dims, [](glm::ivec3) { return 0.7f; }, glm::scale(glm::dmat4(1.0), glm::dvec3(2.0)));
  LightingParams p = singleOnly();
  p.extinctionPerDensity = 0.3;
  const std::vector<glm::vec3> g = computeVertexRadiance(m, p);
  for (int y = 0; y < dims.y; ++y)
    for (int x = 0; x < dims.x; ++x) {
      const double tau = 0.3 * 0.7 * 2.0 * (dims.y - 1 - y);
      const glm::vec3 got = g[vid(m, {x, y, 2})];
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(got[c], p.sunRadiance[c] / 4.0 * std::exp(-tau), 2e-6 * p.sunRadiance[c]) << x << " " << y;
    }
  // The same along -x (sun towards -x), with a step that does not divide the depth: still exact for the
  // uniform part; the tests's step 0.3 leaves a partial last step.
  p.sunDirection = glm::vec3(-1.0f, 0.0f, 0.0f);
  p.stepVoxels = 0.3;
  const std::vector<glm::vec3> h = computeVertexRadiance(m, p);
  for (int x = 0; x < dims.x; ++x) {
    const double tau = 0.3 * 0.7 * 2.0 * x;
    EXPECT_NEAR(h[vid(m, {x, 4, 1})].x, 1.0 * std::exp(-tau), 2e-6) << x;
  }
}

TEST(Lighting, AxisMarchExactForPiecewiseLinearColumn) {
  // A density that varies along y only (arbitrary vertex values): trilinear = Kuhn-linear = linear between
  // vertices, and the midpoints of unit steps integrate it exactly (trapezoid sum of the vertex values).
  const float col[7] = {0.0f, 0.9f, 0.2f, 1.5f, 0.4f, 0.4f, 0.0f};
  LatticeMesh m = makeBox({3, 7, 3}, [&](glm::ivec3 q) { return col[q.y]; }, glm::dmat4(1.0));
  LightingParams p = singleOnly();
  p.extinctionPerDensity = 1.0;
  const std::vector<glm::vec3> g = computeVertexRadiance(m, p);
  for (int y = 0; y < 7; ++y) {
    double tau = 0.0;
    for (int k = y; k < 6; ++k) tau += 0.5 * (col[k] + col[k + 1]);
    EXPECT_NEAR(g[vid(m, {1, y, 1})].x, std::exp(-tau), 1e-6) << y;
  }
}

TEST(Lighting, ObliqueMarchMatchesExactOpticalDepth) {
  // Oblique rays through a smooth blob, anisotropic affine lattice: the midpoint march of the trilinear
  // field against the exact optical depth of the mesh's Kuhn-linear field (reference renderer).
  const int n = 20;
  const glm::dmat4 M = glm::translate(glm::dmat4(1.0), glm::dvec3(-3.0, 1.0, 2.0)) *
                       glm::scale(glm::dmat4(1.0), glm::dvec3(1.5, 1.0, 2.0));
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return blob(q, n); }, M);
  SceneDesc scene;
  VolumeDesc vol;
  vol.emission.knots = {0.0f, 1.0f};
  vol.emission.values = {glm::vec3(0.0f), glm::vec3(0.0f)};
  const double k = 0.25;
  vol.absorption.knots = {0.0f, 1.0f};
  vol.absorption.values = {0.0f, float(k)};
  scene.volumes.push_back(vol);
  std::vector<LatticeMesh> meshes{m};
  ReferenceRenderer ref(scene, meshes);
  const DensityGrid grid = denseGridOf(m);
  const glm::dmat3 lfw = glm::inverse(glm::dmat3(M));
  LightingParams p;
  p.extinctionPerDensity = k;
  double worst = 0.0, sumErr = 0.0, sumTau = 0.0;
  const glm::dvec3 dirs[3] = {glm::normalize(glm::dvec3(0.3, 1.0, 0.2)), glm::normalize(glm::dvec3(-1.0, 0.5, 0.7)),
                              glm::normalize(glm::dvec3(0.1, -0.2, 1.0))};
  for (const glm::dvec3& d : dirs)
    for (int z = 3; z < n - 3; z += 3)
      for (int y = 3; y < n - 3; y += 3)
        for (int x = 3; x < n - 3; x += 3) {
          const glm::dvec3 p0(x, y, z);
          const glm::dvec3 w0 = glm::dvec3(M * glm::dvec4(p0, 1.0));
          const double exact = ref.traceMedia(w0, d, 0.0, 1e4).opticalDepth;
          p.stepVoxels = 0.5;
          const double got = marchOpticalDepth(grid, lfw, p0, d, p, 1e9);
          worst = std::max(worst, std::abs(got - exact));
          sumErr += std::abs(got - exact);
          sumTau += exact;
        }
  // Trilinear vs Kuhn-linear and the midpoint rule: a few per cent of a smooth field's depth.
  EXPECT_LT(sumErr / sumTau, 0.02) << "worst " << worst;
  EXPECT_LT(worst, 0.1);
}

TEST(Lighting, ZeroDensityIsUnattenuatedSunAndHalfSky) {
  LatticeMesh m = makeBox({4, 4, 4}, [](glm::ivec3) { return 0.0f; }, glm::dmat4(1.0));
  LightingParams p;  // full model
  p.sunDirection = glm::vec3(0.3f, 0.8f, -0.2f);
  p.sunRadiance = glm::vec3(8.0f, 4.0f, 2.0f);
  p.ambient = glm::vec3(0.2f, 0.4f, 0.6f);
  for (const glm::vec3& g : computeVertexRadiance(m, p))
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(g[c], p.sunRadiance[c] / 4.0f + p.ambient[c] / 2.0f, 1e-6f);
}

TEST(Lighting, NoSunOnlyAmbientAndLinearity) {
  const int n = 12;
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return 3.0f * blob(q, n); }, glm::dmat4(1.0));
  LightingParams both;
  both.sunDirection = glm::vec3(0.5f, 0.7f, 0.1f);
  both.sunRadiance = glm::vec3(3.0f);
  both.ambient = glm::vec3(0.1f, 0.2f, 0.3f);
  LightingParams sky = both, sun = both;
  sky.sunRadiance = glm::vec3(0.0f);
  sun.ambient = glm::vec3(0.0f);
  const auto gb = computeVertexRadiance(m, both), gs = computeVertexRadiance(m, sky), gu = computeVertexRadiance(m, sun);
  for (size_t v = 0; v < gb.size(); ++v) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(gb[v][c], gs[v][c] + gu[v][c], 1e-5f);
      // No sun: the sky alone, at most its unoccluded value (with octaves: x (1 + sum b^n)).
      EXPECT_GE(gs[v][c], 0.0f);
      EXPECT_LE(gs[v][c], sky.ambient[c] / 2.0f / (1.0f - float(sky.octaveContribution)) + 1e-6f);
    }
    // Colour follows the ambient colour exactly (white albedo).
    EXPECT_NEAR(gs[v].y, 2.0f * gs[v].x, 1e-6f);
  }
}

TEST(Lighting, EnergyDecreasesWithDepth) {
  // Full model (octaves, sky) in a thick uniform slab lit from above: g falls monotonically with depth.
  const glm::ivec3 dims(9, 30, 9);
  LatticeMesh m = makeBox(dims, [](glm::ivec3) { return 1.0f; }, glm::scale(glm::dmat4(1.0), glm::dvec3(5.0)));
  LightingParams p;
  p.sunRadiance = glm::vec3(3.0f);
  p.ambient = glm::vec3(0.3f);
  p.extinctionPerDensity = 0.1;  // mean free path 10 m, 2 voxels
  const auto g = computeVertexRadiance(m, p);
  for (int y = 1; y < dims.y - 1; ++y) EXPECT_LT(g[vid(m, {4, y, 4})].x, g[vid(m, {4, y + 1, 4})].x) << y;
  // Multiple scattering keeps the deep interior far brighter than single scattering (exp(-14) at y = 1).
  EXPECT_GT(g[vid(m, {4, 1, 4})].x, 1e-3f * g[vid(m, {4, dims.y - 1, 4})].x);
}

TEST(Lighting, DeterministicAndGridVariantAgrees) {
  const int n = 16;
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return blob(q, n); }, glm::scale(glm::dmat4(1.0), glm::dvec3(10.0)));
  LightingParams p;
  p.sunDirection = glm::vec3(0.4f, 0.8f, 0.3f);
  p.sunRadiance = glm::vec3(3.0f);
  p.ambient = glm::vec3(0.2f);
  const auto a = computeVertexRadiance(m, p), b = computeVertexRadiance(m, p);
  const auto c = computeGridRadiance(denseGridOf(m), p);
  ASSERT_EQ(a.size(), c.size());
  for (size_t v = 0; v < a.size(); ++v) {
    EXPECT_EQ(a[v], b[v]);
    EXPECT_EQ(a[v], c[v]);  // makeBox's vertex order is the grid's x-fastest order
  }
}

TEST(Lighting, SixtyFourCubedIsFiniteAndWithinTheBound) {
  // A 64^3 cloud: every g finite, non-negative and under radianceUpperBound. The time is printed, not
  // asserted (speed belongs in benchmarks; measured on 2 shared cores: 0.18 s before the escape rays,
  // 0.29 s with them, docs/lighting.md).
  const int n = 64;
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return blob(q, n); }, glm::scale(glm::dmat4(1.0), glm::dvec3(10.0)));
  LightingParams p;
  p.sunDirection = glm::vec3(0.4f, 0.8f, 0.3f);
  p.sunRadiance = glm::vec3(3.0f);
  p.ambient = glm::vec3(0.2f);
  p.extinctionPerDensity = 0.1;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<glm::vec3> g = computeVertexRadiance(m, p);
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("64^3 (%zu vertices): %.1f ms\n", g.size(), 1e3 * s);
  const double bound = radianceUpperBound(p);
  for (const glm::vec3& v : g)
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(v[c]));
      ASSERT_GE(v[c], 0.0f);
      ASSERT_LE(v[c], bound);
    }
}

TEST(Lighting, PackedUniforms) {
  LatticeMesh m = makeBox({3, 4, 5}, [](glm::ivec3) { return 1.0f; }, glm::scale(glm::dmat4(1.0), glm::dvec3(2.0, 4.0, 8.0)));
  LightingParams p;
  p.sunRadiance = glm::vec3(4.0f);
  p.ambient = glm::vec3(1.0f);
  const GpuLightingUniforms u = packLightingUniforms(m, p);
  EXPECT_FLOAT_EQ(u.latticeFromRel[0][0], 0.5f);
  EXPECT_FLOAT_EQ(u.latticeFromRel[2][2], 0.125f);
  EXPECT_FLOAT_EQ(u.sunRadiance.x, 1.0f);
  EXPECT_FLOAT_EQ(u.ambient.x, 0.5f);
  EXPECT_EQ(u.vertexDims, glm::ivec4(3, 4, 5, 60));
  EXPECT_EQ(u.counts, glm::ivec4(p.octaves, p.skyDirections, p.marchSteps, p.escapeRing));
  EXPECT_FLOAT_EQ(u.coarse.y, float(kEscapeMaxDepth));
  EXPECT_FLOAT_EQ(u.coarse.z, float(p.stepVoxels * p.escapeStepFactor));
  // The escape ring's axes: orthonormal with the sun, and the ring of escapeDirections.
  const glm::dvec3 s = glm::normalize(glm::dvec3(p.sunDirection)), eu(u.escapeU), ev(u.escapeV);
  EXPECT_NEAR(glm::length(eu), 1.0, 1e-6);
  EXPECT_NEAR(glm::length(ev), 1.0, 1e-6);
  EXPECT_NEAR(glm::dot(eu, ev), 0.0, 1e-6);
  EXPECT_NEAR(glm::dot(eu, s), 0.0, 1e-6);
  EXPECT_NEAR(glm::dot(ev, s), 0.0, 1e-6);
  const std::vector<glm::dvec3> dirs = escapeDirections(s, p.escapeRing);
  ASSERT_EQ(dirs.size(), size_t(p.escapeRing + 2));
  EXPECT_NEAR(glm::length(dirs[0] - s), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(dirs[1] + s), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(dirs[2] - eu), 0.0, 1e-6);
}

TEST(Lighting, EscapeProbabilityOfAUniformCube) {
  // A uniform cube, sun along +y: from the centre every escape ray crosses the same constant density to
  // the bbox, so tau_j = rho x (distance to the bbox along w_j) and W = 1 - mean exp(-tau_j) exactly.
  const int n = 9;
  const double voxel = 2.0, k = 0.05, f = 0.8;
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3) { return float(f); }, glm::scale(glm::dmat4(1.0), glm::dvec3(voxel)));
  const DensityGrid grid = denseGridOf(m);
  LightingParams p;
  p.extinctionPerDensity = k;
  p.sunDirection = glm::vec3(0.0f, 1.0f, 0.0f);
  const glm::dvec3 c(0.5 * (n - 1));
  double expected = 0.0;
  const std::vector<glm::dvec3> dirs = escapeDirections({0.0, 1.0, 0.0}, p.escapeRing);
  for (const glm::dvec3& w : dirs) {
    const double half = 0.5 * (n - 1) * voxel, chord = half / std::max({std::abs(w.x), std::abs(w.y), std::abs(w.z)});
    expected += -std::expm1(-std::min(k * f * chord, 1e9));
  }
  expected /= double(dirs.size());
  EXPECT_NEAR(scatterAgainProbability(grid, c, p), expected, 1e-6);
  // Thick: W -> 1 (each ray stops at depth 7: W >= 1 - exp(-7)); empty: W = 0.
  p.extinctionPerDensity = 50.0;
  EXPECT_GE(scatterAgainProbability(grid, c, p), 1.0 - std::exp(-7.0) - 1e-9);
  LatticeMesh empty = makeBox({n, n, n}, [](glm::ivec3) { return 0.0f; }, glm::dmat4(1.0));
  EXPECT_EQ(scatterAgainProbability(denseGridOf(empty), c, p), 0.0);
}

TEST(Lighting, ThinMediumIsSingleScatteringToFirstOrder) {
  // Octave n is weighted by W^n and W <= max_j tau_j <= tau_max (every optical depth in the box), so
  // |M(tau_s) - exp(-tau_s)| <= sum_n (b albedo tau_max)^n: single scattering is exact to first order in
  // a thin medium, and the multiple-scattering excess is positive and O(tau).
  const int n = 16;
  const double voxel = 10.0, k = 1e-5;
  LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return blob(q, n); }, glm::scale(glm::dmat4(1.0), glm::dvec3(voxel)));
  LightingParams full;
  full.sunDirection = glm::vec3(0.3f, 0.8f, -0.4f);
  full.sunRadiance = glm::vec3(4.0f);
  full.extinctionPerDensity = k;
  LightingParams single = full;
  single.octaves = 1;
  const double tauMax = k * 1.0 * std::sqrt(3.0) * (n - 1) * voxel;  // blob <= 1
  const double x = full.octaveContribution * tauMax;
  const double bound = x / (1.0 - x);
  const auto gf = computeVertexRadiance(m, full), gs = computeVertexRadiance(m, single);
  double centreExcess = 0.0;
  for (size_t v = 0; v < gf.size(); ++v) {
    const double excess = (double(gf[v].x) - double(gs[v].x)) / (double(full.sunRadiance.x) / 4.0);
    EXPECT_GE(excess, -1e-7) << v;
    EXPECT_LE(excess, bound + 1e-7) << v;
  }
  const uint32_t centre = vid(m, {n / 2, n / 2, n / 2});
  centreExcess = (double(gf[centre].x) - double(gs[centre].x)) / (double(full.sunRadiance.x) / 4.0);
  EXPECT_GT(centreExcess, 0.05 * bound);  // the second-order term is there, O(tau)
}

TEST(Lighting, RadianceNeverExceedsItsUpperBound) {
  // radianceUpperBound sizes the pre-integration table's g axis: every channel of g must stay below it,
  // whatever the medium. Random clouds (sparse noise, dense noise, a thick slab), optical thicknesses,
  // suns, skies, albedos and octave constants.
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> U(0.0f, 1.0f);
  double worstRatio = 0.0;
  for (int trial = 0; trial < 12; ++trial) {
    const int n = 6 + trial % 5;
    const int kind = trial % 3;
    std::vector<float> vals(size_t(n) * n * n);
    for (float& v : vals) {
      const float r = U(rng);
      v = kind == 0 ? (r < 0.3f ? 3.0f * U(rng) : 0.0f) : kind == 1 ? 2.0f * r : 1.0f;
    }
    LatticeMesh m = makeBox({n, n, n}, [&](glm::ivec3 q) { return vals[size_t(q.x) + size_t(n) * (q.y + size_t(n) * q.z)]; },
                            glm::scale(glm::dmat4(1.0), glm::dvec3(1.0 + 9.0 * U(rng))));
    LightingParams p;
    p.sunDirection = glm::vec3(2.0f * U(rng) - 1.0f, U(rng), 2.0f * U(rng) - 1.0f);
    p.sunRadiance = glm::vec3(5.0f * U(rng), 5.0f * U(rng), 5.0f * U(rng));
    p.ambient = trial % 4 == 3 ? glm::vec3(0.0f) : glm::vec3(U(rng), U(rng), U(rng));
    p.albedo = glm::vec3(0.5f + 0.5f * U(rng), 0.9f + 0.1f * U(rng), 1.0f);
    p.extinctionPerDensity = std::pow(10.0, -3.0 + 4.0 * U(rng));  // 1e-3 .. 10 per metre
    if (trial % 4 == 1) {
      p.octaves = 16;
      p.octaveContribution = 0.99;
      p.octaveExtinction = 0.95;
    }
    const double bound = radianceUpperBound(p);
    for (const glm::vec3& g : computeVertexRadiance(m, p))
      for (int c = 0; c < 3; ++c) {
        ASSERT_TRUE(std::isfinite(g[c]));
        ASSERT_GE(g[c], 0.0f);
        ASSERT_LE(double(g[c]), bound * (1.0 + 1e-6)) << "trial " << trial;
        worstRatio = std::max(worstRatio, double(g[c]) / bound);
      }
  }
  std::printf("max g / bound over the random clouds: %.3f\n", worstRatio);
}

// Driven by tools/mitsuba_compare.py: NEBEL_LIGHTING_INPUT=dir with dir/params.txt ("key value..." lines)
// and dir/density.f32 (x fastest, float32); writes dir/g.f32 (rgb float32 per lattice point) and
// dir/timing.txt. Skipped without the variable.
TEST(Lighting, ExternalCloud) {
  const char* dirEnv = std::getenv("NEBEL_LIGHTING_INPUT");
  if (!dirEnv) GTEST_SKIP() << "NEBEL_LIGHTING_INPUT not set";
  const std::string dir = dirEnv;
  std::ifstream pf(dir + "/params.txt");
  ASSERT_TRUE(pf) << dir;
  std::map<std::string, std::vector<double>> kv;
  for (std::string line; std::getline(pf, line);) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    for (double x; ls >> x;) kv[key].push_back(x);
  }
  auto vec = [&](const char* k) { return glm::vec3(float(kv[k][0]), float(kv[k][1]), float(kv[k][2])); };
  const glm::ivec3 dims{int(kv.at("dims")[0]), int(kv.at("dims")[1]), int(kv.at("dims")[2])};
  const double voxel = kv["voxel"][0];
  std::vector<float> f(size_t(dims.x) * dims.y * dims.z);
  std::ifstream df(dir + "/density.f32", std::ios::binary);
  df.read(reinterpret_cast<char*>(f.data()), std::streamsize(f.size() * 4));
  ASSERT_TRUE(df);
  LatticeMesh m = makeBox(dims, [&](glm::ivec3 q) { return f[size_t(q.x) + size_t(dims.x) * (q.y + size_t(dims.y) * q.z)]; },
                          glm::scale(glm::dmat4(1.0), glm::dvec3(voxel)));
  LightingParams p;
  p.sunDirection = vec("sun_direction");
  p.sunRadiance = vec("sun_radiance");
  p.ambient = vec("ambient");
  p.albedo = vec("albedo");
  p.extinctionPerDensity = kv["extinction"][0];
  if (kv.count("octaves")) p.octaves = int(kv["octaves"][0]);
  if (kv.count("a")) p.octaveExtinction = kv["a"][0];
  if (kv.count("b")) p.octaveContribution = kv["b"][0];
  if (kv.count("step")) p.stepVoxels = kv["step"][0];
  if (kv.count("sky")) p.skyDirections = int(kv["sky"][0]);
  if (kv.count("escape")) p.escapeRing = int(kv["escape"][0]);
  if (kv.count("escape_step")) p.escapeStepFactor = kv["escape_step"][0];
  if (kv.count("phase_g")) p.phase = {PhaseType::HenyeyGreenstein, kv["phase_g"][0], 0.0, 1.0};  // its mean cosine
  if (kv.count("walks")) p.walkPaths = int(kv["walks"][0]);
  if (kv.count("walk_sun_lobe")) p.walkSunLobe = kv["walk_sun_lobe"][0] != 0.0;
  if (kv.count("walk_seed")) p.walkSeed = uint32_t(kv["walk_seed"][0]);
  if (kv.count("walk_max_collisions")) p.walkMaxCollisions = int(kv["walk_max_collisions"][0]);
  if (kv.count("walk_eye")) p.walkTowardsEye = true, p.walkEye = glm::dvec3(kv["walk_eye"][0], kv["walk_eye"][1], kv["walk_eye"][2]);
  computeVertexRadiance(m, p);  // warm-up (TBB threads)
  const int reps = 3;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<glm::vec3> g;
  for (int r = 0; r < reps; ++r) g = computeVertexRadiance(m, p);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
  std::ofstream gf(dir + "/g.f32", std::ios::binary);
  gf.write(reinterpret_cast<const char*>(g.data()), std::streamsize(g.size() * sizeof(glm::vec3)));
  std::ofstream(dir + "/timing.txt") << s << "\n";
  std::printf("computeVertexRadiance: %zu vertices, %.2f ms\n", g.size(), 1e3 * s);
}
