// Extremes of the segment integrators and the pre-integration table (CPU twins of the GLSL): optical
// depth per segment from 1e-7 to 1e4, extinction from 0 to 1e6 per metre, segments down to 1e-6 of the
// cell, Sf = Sb, and the table's convergence with its resolution.
#include "optics/preint.h"
#include "optics/segment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

using namespace nebel;

namespace {

TransferRGB rampE(float atOne) { return TransferRGB{{0.0f, 1.0f}, {glm::vec3(0.0f), glm::vec3(atOne, 0.5f * atOne, 0.25f * atOne)}}; }
TransferScalar rampRho(float atOne) { return TransferScalar{{0.0f, 1.0f}, {0.0f, atOne}}; }

double relErr(const glm::dvec3& a, const glm::dvec3& b) {
  double m = std::max({std::abs(b.x), std::abs(b.y), std::abs(b.z), 1e-300});
  glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z}) / m;
}

}  // namespace

// Sf = Sb (constant e, rho along the segment): the double oracle equals the closed form
// e / rho (1 - exp(-tau)) to 1e-12 and the float twin (optics.glsl) to 1e-5, for every optical depth
// from 1e-7 to 1e4 reached with rho from 1e-6 to 1e6 per metre (l = tau / rho, 1e-11 .. 1e10 m), and
// rho = 0 (radiance e l, alpha 0). Float: 1e-5 is ~100 float roundings; measured below 2e-6.
TEST(SegmentExtremes, EqualEndsFromThinToOpaqueAtAnyExtinction) {
  const float eAtOne = 2.0f;
  double worstFloat = 0.0;
  for (float rhoAtOne : {0.0f, 1e-6f, 1e-3f, 1.0f, 1e3f, 1e6f}) {
    TransferRGB e = rampE(eAtOne);
    TransferScalar rho = rampRho(rhoAtOne);
    SegmentIntegrator oracle(e, rho);
    GpuTransfer g = packTransferGpu(e, rho);
    for (double tau : {1e-7, 1e-5, 1e-3, 0.1, 1.0, 10.0, 1e2, 1e4}) {
      const double s = 0.625;  // Sf = Sb, between the knots
      double rhoS = double(rhoAtOne) * s;
      double l = rhoS > 0.0 ? tau / rhoS : tau;  // rho = 0: lengths 1e-7 .. 1e4 m
      if (!std::isfinite(float(l)) || float(l) == 0.0f) continue;
      SegmentResult d = oracle.integrate(s, s, l);
      double depth = rhoS * l;
      glm::dvec3 eS = glm::dvec3(eAtOne, 0.5 * eAtOne, 0.25 * eAtOne) * s;
      glm::dvec3 expect = depth > 0.0 ? eS / rhoS * -std::expm1(-depth) : eS * l;
      EXPECT_LT(relErr(d.radiance, expect), 1e-12) << rhoAtOne << " " << tau;
      EXPECT_NEAR(d.opticalDepth, depth, 1e-12 * depth) << rhoAtOne << " " << tau;
      SegmentResultF f = segmentIntegralExactF(g, float(s), float(s), float(l));
      ASSERT_TRUE(std::isfinite(f.radiance.x) && std::isfinite(f.opticalDepth)) << rhoAtOne << " " << tau;
      double err = relErr(glm::dvec3(f.radiance), d.radiance);
      worstFloat = std::max(worstFloat, err);
      EXPECT_LT(err, 1e-5) << rhoAtOne << " " << tau;
      EXPECT_NEAR(f.opticalDepth, depth, 1e-5 * depth) << rhoAtOne << " " << tau;
      double alpha = alphaFromTauF(f.opticalDepth);
      EXPECT_NEAR(alpha, alphaFromTau(depth), 3e-6 * alphaFromTau(depth)) << rhoAtOne << " " << tau;
    }
  }
  std::printf("Sf = Sb, tau 1e-7..1e4, rho 0..1e6: float twin max relative error %.2e\n", worstFloat);
}

// Sf != Sb across the whole range: random ends over [0, 1], lengths from 1e-6 of a 1 m cell to the
// cell, rho from 0 to 1e6 per metre at s = 1 (optical depths from 0 to 1e6). The float twin stays
// finite, within 1e-4 of the oracle (the contract of SegmentFloat.MatchesOracle, here up to
// rho = 1e6 rather than 3) where the radiance is above float underflow, and its alpha within 3e-6.
TEST(SegmentExtremes, FloatTwinOverExtinctionsAndLengths) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double worst = 0.0;
  for (float rhoAtOne : {0.0f, 1e-6f, 1.0f, 1e3f, 1e6f}) {
    TransferRGB e = rampE(3.0f);
    TransferScalar rho = rampRho(rhoAtOne);
    SegmentIntegrator oracle(e, rho);
    GpuTransfer g = packTransferGpu(e, rho);
    for (int n = 0; n < 2000; ++n) {
      float sf = float(u01(rng)), sb = n % 5 == 0 ? sf : float(u01(rng));
      float l = float(std::pow(10.0, -6.0 * u01(rng)));  // 1e-6 .. 1 cell
      SegmentResult d = oracle.integrate(sf, sb, l);
      SegmentResultF f = segmentIntegralExactF(g, sf, sb, l);
      ASSERT_TRUE(std::isfinite(f.radiance.x) && std::isfinite(f.radiance.y) && std::isfinite(f.opticalDepth));
      if (glm::length(d.radiance) > 1e-30) {
        double err = relErr(glm::dvec3(f.radiance), d.radiance);
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-4) << rhoAtOne << " " << sf << " " << sb << " " << l;
      }
      EXPECT_NEAR(alphaFromTauF(f.opticalDepth), alphaFromTau(d.opticalDepth), 3e-6 * alphaFromTau(d.opticalDepth) + 1e-12);
    }
  }
  std::printf("Sf != Sb, l 1e-6..1, rho 0..1e6: float twin max relative error %.2e\n", worst);
}

// Table lookups at the extremes: Sf = Sb between texels, l = 1e-6 of the longest edge (silhouette
// fragments), rho from 0 to 1e6 per metre. Everything finite; optical depth >= 0; alpha in [0, 1];
// opaque segments alpha = 1. Thin segments (tau < 1e-3): with exact filter weights the lookup's tau
// is within h / 2 relative of the oracle's, h = log1p(lMax / lScale) / (nL - 1) the log axis's step
// (src/optics/preint.h: below the first l texel the l axis is linear only up to ~h / 2; 12% at
// rho = 1e3 here, 3% at rho = 1; asserted 0.6 h); with the hardware's
// 8-bit weights (lavapipe: subTexelPrecisionBits 8) a segment below the first l texel gets its weight
// rounded to 1/256 of a texel, so its tau is off by up to tau(first texel) / 512: large relative to a
// tiny tau, but absolute alpha errors stay below 2^-9 of the first texel's alpha (asserted 2^-8, plus
// 1e-3 relative for the rounded weights between s texels).
TEST(TableExtremes, ShortSegmentsAndEqualEndsAtAnyExtinction) {
  for (float rhoAtOne : {0.0f, 1e-6f, 1.0f, 1e3f, 1e6f}) {
    TransferRGB e = rampE(1.0f);
    TransferScalar rho = rampRho(rhoAtOne);
    PreintParams p = makePreintParams(e, rho, 0.0, 1.0, 1.0, {32, 32, 32});
    std::vector<glm::vec4> table = buildPreintTableCpu(e, rho, p);
    SegmentIntegrator oracle(e, rho);
    double firstTexelL = p.lFromU(1.0 / (p.resolution.z - 1));
    double h = p.axis == PreintAxis::Log1p ? std::log1p(p.lMax / p.lScale) / (p.resolution.z - 1) : 0.0;
    for (double l : {0.0, 1e-6, 1e-4, 1e-2, 1.0})
      for (double s : {0.0, 0.3137, 1.0}) {
        SegmentResult d = oracle.integrate(s, s, l);
        double firstTexelTau = oracle.integrate(s, s, firstTexelL).opticalDepth;
        for (int bits : {0, 8}) {
          glm::dvec4 t = lookupPreintCpu(table, p, s, s, l, bits);
          ASSERT_TRUE(std::isfinite(t.x) && std::isfinite(t.w)) << rhoAtOne << " " << l << " " << s;
          EXPECT_GE(t.w, 0.0);
          double alpha = alphaFromTau(t.w);
          EXPECT_TRUE(alpha >= 0.0 && alpha <= 1.0);
          if (d.opticalDepth > 50.0) EXPECT_EQ(alpha, 1.0) << rhoAtOne << " " << l;
          if (l == 0.0) EXPECT_EQ(t, glm::dvec4(0.0));
          if (d.opticalDepth > 0.0 && d.opticalDepth < 1e-3) {
            if (bits == 0) EXPECT_NEAR(t.w, d.opticalDepth, (0.6 * h + 1e-6) * d.opticalDepth) << rhoAtOne << " " << l << " " << s;
            else  // plus 1e-3 relative: the s weights' rounding (measured 2e-4)
              EXPECT_NEAR(alpha, alphaFromTau(d.opticalDepth), alphaFromTau(firstTexelTau) / 256.0 + 1e-3 * alpha) << rhoAtOne << " " << l;
          }
        }
      }
  }
}

// Convergence of the table with its resolution (CPU twin of the GPU lookup, 8-bit weights as the
// hardware): tables [n, n, n / 2], n = 16 ... 128, over smooth multi-knot transfer functions
// (tau up to ~3 over lMax), RMS of the lookup error over random segments relative to the largest
// radiance. Measured: second order, rates 1.9-2.1 (docs/accuracy.md "Convergence"); asserted >= 1.7.
TEST(TableExtremes, ConvergesAtSecondOrderWithResolution) {
  TransferRGB e{{0.0f, 0.3f, 0.55f, 1.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.2f), glm::vec3(0.2f, 2.0f, 0.4f), glm::vec3(3.0f, 1.0f, 0.0f)}};
  TransferScalar rho{{0.1f, 0.4f, 0.8f}, {0.0f, 3.0f, 0.5f}};
  SegmentIntegrator oracle(e, rho);
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  struct Sample { double sf, sb, l; glm::dvec3 radiance; };
  std::vector<Sample> samples(4000);
  double scale = 0.0;
  for (Sample& x : samples) {
    x = {u01(rng), u01(rng), u01(rng), glm::dvec3(0.0)};
    x.radiance = oracle.integrate(x.sf, x.sb, x.l).radiance;
    scale = std::max({scale, x.radiance.x, x.radiance.y, x.radiance.z});
  }
  std::vector<double> rms;
  for (int n : {16, 32, 64, 128}) {
    PreintParams p = makePreintParams(e, rho, 0.0, 1.0, 1.0, {n, n, n / 2});
    std::vector<glm::vec4> table = buildPreintTableCpu(e, rho, p);
    double sum = 0.0;
    for (const Sample& x : samples) {
      glm::dvec3 d = glm::abs(glm::dvec3(lookupPreintCpu(table, p, x.sf, x.sb, x.l)) - x.radiance) / scale;
      sum += glm::dot(d, d) / 3.0;
    }
    rms.push_back(std::sqrt(sum / double(samples.size())));
    std::printf("table %3d x %3d x %3d: rms %.3e", n, n, n / 2, rms.back());
    if (rms.size() > 1) std::printf("  rate %.2f", std::log2(rms[rms.size() - 2] / rms.back()));
    std::printf("\n");
  }
  for (size_t k = 1; k < rms.size(); ++k) EXPECT_GE(std::log2(rms[k - 1] / rms[k]), 1.7) << k;
}
