// Phase functions (docs/lighting.md "Phase functions", optics/lighting.h phase4pi): each one is a
// probability density over the sphere, its peak is where phase4piMax says, the isotropic phase is 1,
// and the sun transmittance the lighting returns per vertex is the closed form's.
#include "box_mesh.h"

#include "optics/lighting.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace nebel;

namespace {

PhaseDesc hg(double g) { return {PhaseType::HenyeyGreenstein, g, 0.0, 1.0}; }
PhaseDesc twoLobe(double gf, double gb, double w) { return {PhaseType::TwoLobe, gf, gb, w}; }

}  // namespace

// (1 / 4 pi) integral of 4 pi p over the sphere = (1/2) integral_{-1}^{1} 4 pi p(mu) dmu = 1 (Simpson,
// 200000 intervals: the g = 0.95 peak is 0.0025 wide in mu, resolved to 1e-6).
TEST(Phase, EveryPhaseIsADensityOverTheSphere) {
  for (const PhaseDesc& p : {PhaseDesc{}, hg(0.0), hg(0.6), hg(0.85), hg(0.95), hg(-0.4), twoLobe(0.8, -0.3, 0.7),
                             twoLobe(0.9, -0.5, 0.2)}) {
    const int n = 200000;
    double sum = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double mu = -1.0 + 2.0 * i / n, w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      sum += w * phase4pi(p, mu);
    }
    EXPECT_NEAR(0.5 * sum * (2.0 / n) / 3.0, 1.0, 1e-6) << int(p.type) << " " << p.gForward;
    // The peak: at mu = 1 for g > 0 (looking into the sun), -1 for g < 0; nothing above phase4piMax.
    double most = 0.0;
    for (int i = 0; i <= 2000; ++i) most = std::max(most, phase4pi(p, -1.0 + i / 1000.0));
    EXPECT_LE(most, phase4piMax(p) * (1.0 + 1e-12));
    if (p.type == PhaseType::HenyeyGreenstein) EXPECT_NEAR(most, phase4piMax(p), 1e-9 * most);
  }
  EXPECT_EQ(phase4pi(PhaseDesc{}, 0.3), 1.0);
  EXPECT_NEAR(phase4pi(hg(0.85), 1.0), 1.85 / (0.15 * 0.15), 1e-9) << "HG's forward peak (1 + g) / (1 - g)^2";
  EXPECT_NEAR(phase4pi(hg(0.85), -1.0), 0.15 / (1.85 * 1.85), 1e-12) << "and its backward value (1 - g) / (1 + g)^2";
}

// The table's g axis holds the phase's single-scattering peak: g + (4 pi p - 1) E/(4 pi) T <= bound.
TEST(Phase, TheUpperBoundHoldsThePhasesPeak) {
  LightingParams iso;
  iso.sunRadiance = glm::vec3(2.0f);
  LightingParams forward = iso;
  forward.phase = hg(0.85);
  EXPECT_NEAR(radianceUpperBound(forward) - radianceUpperBound(iso), 0.25 * 2.0 * (phase4piMax(forward.phase) - 1.0), 1e-9);
}

// The per-vertex sun transmittance (the phase's input): exp(-k f depth) below the top of a uniform slab.
TEST(Phase, SunTransmittancePerVertexIsBeerLambert) {
  const LatticeMesh m = test::makeBox({4, 6, 4}, [](glm::ivec3) { return 1.0f; }, glm::dmat4(1.0));
  LightingParams p;
  p.sunRadiance = glm::vec3(1.0f);
  p.extinctionPerDensity = 0.3;
  std::vector<float> T;
  const std::vector<glm::vec3> g = computeVertexRadiance(m, p, T);
  ASSERT_EQ(T.size(), m.values.size());
  const std::vector<glm::vec3> g2 = computeVertexRadiance(m, p);
  for (size_t v = 0; v < T.size(); ++v) {
    EXPECT_NEAR(T[v], std::exp(-0.3 * (5 - m.vertexLattice[v].y)), 1e-6) << v;
    EXPECT_EQ(g[v], g2[v]) << "the same g with or without T";
  }
}

// The octaves of a forward phase see the transport extinction (similarity, lighting.h octaveDepthScale):
// a Henyey-Greenstein cloud's multiple scattering (g less its single scattering E/(4 pi) T) is the
// isotropic cloud's at extinction (1 - g) k; its single scattering keeps k. An overhead sun on an
// unrotated slab: the marches are exact, so the two agree to float rounding.
TEST(Phase, ForwardOctavesSeeTheTransportExtinction) {
  const LatticeMesh m = test::makeBox({6, 9, 6}, [](glm::ivec3 q) { return 0.5f + 0.1f * float(q.x); }, glm::dmat4(1.0));
  LightingParams hgParams;
  hgParams.sunRadiance = glm::vec3(2.0f);
  hgParams.extinctionPerDensity = 0.8;
  hgParams.phase = hg(0.6);
  EXPECT_NEAR(octaveDepthScale(hgParams.phase), 0.4, 1e-12);
  EXPECT_EQ(octaveDepthScale(PhaseDesc{}), 1.0);
  EXPECT_NEAR(octaveDepthScale(twoLobe(0.8, -0.3, 0.7)), 1.0 - (0.7 * 0.8 - 0.3 * 0.3), 1e-12);
  LightingParams iso = hgParams;
  iso.phase = PhaseDesc{};
  iso.extinctionPerDensity = 0.8 * 0.4;
  std::vector<float> tHg, tIso;
  const std::vector<glm::vec3> gHg = computeVertexRadiance(m, hgParams, tHg), gIso = computeVertexRadiance(m, iso, tIso);
  for (size_t v = 0; v < gHg.size(); ++v) {
    const double msHg = gHg[v].x - 0.5 * tHg[v], msIso = gIso[v].x - 0.5 * tIso[v];
    EXPECT_NEAR(msHg, msIso, 2e-5 * (1.0 + msIso)) << v;
    // T keeps the full extinction: T_iso = T_hg^0.4.
    EXPECT_NEAR(tIso[v], std::pow(double(tHg[v]), 0.4), 2e-6) << v;
  }
}
