// The double segment oracle against closed forms and brute force, and its float GPU twin against it.
#include "optics/segment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace nebel;

namespace {

TransferRGB constE(glm::vec3 e) { return TransferRGB{{0.0f}, {e}}; }
TransferScalar constRho(float r) { return TransferScalar{{0.0f}, {r}}; }

double relErr(const glm::dvec3& a, const glm::dvec3& b) {
  double m = std::max({std::abs(b.x), std::abs(b.y), std::abs(b.z), 1e-300});
  glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z}) / m;
}

// Test-local double evaluation of a piecewise-linear function (independent of segment.cpp).
template <typename T, typename D>
D evalD(const PiecewiseLinear<T>& f, double s) {
  if (f.knots.empty()) return D(0.0);
  if (s <= f.knots.front()) return D(f.values.front());
  if (s >= f.knots.back()) return D(f.values.back());
  size_t i = 1;
  while (double(f.knots[i]) < s) ++i;
  double t = (s - f.knots[i - 1]) / (double(f.knots[i]) - f.knots[i - 1]);
  return D(f.values[i - 1]) + t * (D(f.values[i]) - D(f.values[i - 1]));
}

// Brute force: trapezoid for tau(t) and for the radiance on N uniform steps. Trapezoid is O(h^2) even
// across the transfer functions' kinks, so N = 1e6 gives ~1e-11 relative for tau ~ 5.
SegmentResult bruteForce(const TransferRGB& e, const TransferScalar& rho, double sf, double sb, double l, int N) {
  long double tau = 0, h = l / N;
  glm::dvec3 rad(0.0);
  double rPrev = evalD<float, double>(rho, sf);
  glm::dvec3 fPrev = evalD<glm::vec3, glm::dvec3>(e, sf);
  for (int i = 1; i <= N; ++i) {
    double s = sf + (sb - sf) * double(i) / N;
    double r = evalD<float, double>(rho, s);
    tau += 0.5L * h * (rPrev + r);
    glm::dvec3 f = evalD<glm::vec3, glm::dvec3>(e, s) * double(std::exp(-tau));
    rad += 0.5 * double(h) * (fPrev + f);
    fPrev = f;
    rPrev = r;
  }
  return {rad, double(tau)};
}

TransferRGB rampE() {
  return TransferRGB{{0.0f, 0.3f, 0.55f, 1.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.2f), glm::vec3(0.2f, 2.0f, 0.4f), glm::vec3(3.0f, 1.0f, 0.0f)}};
}
TransferScalar rampRho() { return TransferScalar{{0.1f, 0.4f, 0.8f}, {0.0f, 3.0f, 0.5f}}; }

}  // namespace

// Constant e, rho: radiance = e (1 - exp(-rho l)) / rho = e l (-expm1(-x) / x), x = rho l. The
// quadrature must hold 1e-12 relative from x = 0 to 1e4 (thin: no cancellation anywhere; opaque:
// saturation at e / rho).
TEST(Segment, ConstantClosedFormAllDepths) {
  glm::vec3 e(0.25f, 1.0f, 3.0f);
  for (double x : {0.0, 1e-12, 1e-7, 1e-5, 1e-3, 0.1, 1.0, 3.0, 10.0, 100.0, 1e3, 1e4, 1e6}) {
    for (double l : {1e-6, 1.0, 250.0}) {
      double rho = x / l;
      if (float(rho) != rho) rho = float(rho);  // the transfer function stores float
      double xx = rho * l;
      SegmentResult r = integrateSegment(constE(e), constRho(float(rho)), 0.5, 0.5, l);
      double factor = xx == 0.0 ? l : l * (-std::expm1(-xx) / xx);
      glm::dvec3 expect = glm::dvec3(e) * factor;
      EXPECT_LT(relErr(r.radiance, expect), 1e-12) << "x=" << xx << " l=" << l;
      EXPECT_NEAR(r.opticalDepth, xx, 1e-14 * xx) << "x=" << xx;
      // Same with sf != sb (the functions are constant, so the split must not matter).
      SegmentResult r2 = integrateSegment(constE(e), constRho(float(rho)), -3.0, 7.0, l);
      EXPECT_LT(relErr(r2.radiance, expect), 1e-12) << "x=" << xx;
    }
  }
}

TEST(Segment, ZeroLengthAndTinyLength) {
  SegmentResult r = integrateSegment(rampE(), rampRho(), 0.2, 0.9, 0.0);
  EXPECT_EQ(r.radiance, glm::dvec3(0.0));
  EXPECT_EQ(r.opticalDepth, 0.0);
  // l -> 0: radiance / l -> the mean emission along s (here over [0.2, 0.9]) with no absorption.
  for (double l : {1e-300, 1e-200, 1e-30, 1e-12}) {
    SegmentResult t = integrateSegment(rampE(), rampRho(), 0.2, 0.9, l);
    SegmentResult pcp = integrateSegment(rampE(), rampRho(), 0.2, 0.9, l, true);
    EXPECT_TRUE(std::isfinite(t.radiance.x) && std::isfinite(t.opticalDepth));
    EXPECT_LT(relErr(t.radiance, pcp.radiance), 1e-10) << l;  // absorption is O(l) relative
  }
}

TEST(Segment, EmptyTransferFunctionsGiveNothing) {
  SegmentResult r = integrateSegment(TransferRGB{}, TransferScalar{}, 0.0, 1.0, 5.0);
  EXPECT_EQ(r.radiance, glm::dvec3(0.0));
  EXPECT_EQ(r.opticalDepth, 0.0);
  // Emission only, no absorption function: e integral.
  SegmentResult e = integrateSegment(constE(glm::vec3(2.0f)), TransferScalar{}, 0.0, 1.0, 5.0);
  EXPECT_NEAR(e.radiance.x, 10.0, 1e-12);
}

// Several knots, rising and falling rho, both directions: against the brute-force trapezoid
// (tolerance 1e-9: the brute force's own O(h^2) error is ~1e-11..1e-10 here).
TEST(Segment, PiecewiseAgainstBruteForce) {
  struct Case { double sf, sb, l; };
  for (Case c : {Case{0.0, 1.0, 1.0}, Case{1.0, 0.0, 1.0}, Case{0.35, 0.36, 2.0}, Case{0.9, 0.05, 3.0},
                 Case{-0.5, 1.5, 0.7}, Case{0.5, 0.5, 1.5}}) {
    SegmentResult r = integrateSegment(rampE(), rampRho(), c.sf, c.sb, c.l);
    SegmentResult b = bruteForce(rampE(), rampRho(), c.sf, c.sb, c.l, 1000000);
    EXPECT_LT(relErr(r.radiance, b.radiance), 1e-9) << c.sf << " " << c.sb << " " << c.l;
    EXPECT_NEAR(r.opticalDepth, b.opticalDepth, 1e-9 * b.opticalDepth);
  }
}

// Self-convergence: 20x finer sub-intervals and no early stop change nothing beyond 1e-13 relative,
// from thin to opaque, for linear rho (tau quadratic in t, where the closed form needs erf/Dawson).
TEST(Segment, QuadratureConverged) {
  SegmentIntegrator fast(rampE(), rampRho());
  SegmentIntegrator fine(rampE(), rampRho());
  fine.setQuadrature(0.05, false);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> us(-0.2, 1.2), ul(-9.0, 4.0);
  for (int n = 0; n < 300; ++n) {
    double sf = us(rng), sb = us(rng), l = std::pow(10.0, ul(rng));
    SegmentResult a = fast.integrate(sf, sb, l), b = fine.integrate(sf, sb, l);
    EXPECT_LT(relErr(a.radiance, b.radiance), 1e-13) << sf << " " << sb << " " << l;
    EXPECT_EQ(a.opticalDepth, b.opticalDepth);
  }
}

// Emissive only (PCP): length x mean emission for linear e; with a knot in between, the exact
// piecewise trapezoid. Optical depth 0.
TEST(Segment, EmissiveOnly) {
  TransferRGB e{{0.0f, 1.0f}, {glm::vec3(0.0f), glm::vec3(2.0f, 4.0f, 6.0f)}};
  SegmentResult r = integrateSegment(e, constRho(100.0f), 0.25, 0.75, 3.0, true);
  EXPECT_LT(relErr(r.radiance, 3.0 * glm::dvec3(1.0, 2.0, 3.0)), 1e-14);
  EXPECT_EQ(r.opticalDepth, 0.0);
  // Through the clamp at s = 1: s 0.5 -> 1.5 over 2 m: first metre mean (1.5, 3, 4.5), then (2, 4, 6).
  SegmentResult k = integrateSegment(e, constRho(1.0f), 0.5, 1.5, 2.0, true);
  EXPECT_LT(relErr(k.radiance, glm::dvec3(1.5, 3.0, 4.5) + glm::dvec3(2.0, 4.0, 6.0)), 1e-14);
}

// Splitting a segment and compositing front to back reproduces it (1e-12 relative).
TEST(Segment, CompositionMatchesWhole) {
  SegmentIntegrator in(rampE(), rampRho());
  for (double l : {1e-5, 0.3, 4.0, 40.0}) {
    double sf = 0.05, sb = 0.95, f = 0.37, sm = sf + f * (sb - sf);
    SegmentResult whole = in.integrate(sf, sb, l);
    SegmentResult parts = composite(in.integrate(sf, sm, f * l), in.integrate(sm, sb, (1 - f) * l));
    EXPECT_LT(relErr(parts.radiance, whole.radiance), 1e-12) << l;
    EXPECT_NEAR(parts.opticalDepth, whole.opticalDepth, 1e-13 * whole.opticalDepth);
    std::vector<SegmentResult> v{in.integrate(sf, sm, f * l), in.integrate(sm, sb, (1 - f) * l)};
    EXPECT_EQ(compositeAll(v).radiance, parts.radiance);
  }
  EXPECT_NEAR(alphaFromTau(1e-12), 1e-12, 1e-24);
}

// ---- float twin (glsl/optics.glsl port)

TEST(SegmentFloat, Helpers) {
  // alphaFromTau: relative 1e-6 vs expm1 (the series below 1/32; above it 1 - exp(-tau) loses at most
  // ~eps / tau = 2e-6 at the switch: tolerance 3e-6 there).
  for (double t = 1e-10; t < 200.0; t *= 1.07) {
    double ref = -std::expm1(-double(float(t)));
    EXPECT_NEAR(alphaFromTauF(float(t)), ref, 3e-6 * ref) << t;
  }
  for (double x = 1e-10; x < 1e4; x *= 1.09) {
    double xf = double(float(x));
    EXPECT_NEAR(log1pF(float(x)), std::log1p(xf), 1e-6 * std::log1p(xf)) << x;
    if (x < 80) {
      EXPECT_NEAR(expm1F(float(x)), std::expm1(xf), 2e-6 * std::expm1(xf)) << x;
    }
  }
}

// The float segment integral against the double oracle: < 1e-4 relative in the radiance (max channel)
// and optical depth, over thin (tau ~ 1e-9) to opaque (tau ~ 1e5) random segments; the contract for
// the `exact` method and the GPU table.
TEST(SegmentFloat, MatchesOracle) {
  TransferRGB e = rampE();
  TransferScalar rho = rampRho();
  GpuTransfer g = packTransferGpu(e, rho);
  ASSERT_EQ(g.knots.size(), 7u);  // union of {0, .3, .55, 1} and {.1, .4, .8}
  SegmentIntegrator oracle(e, rho);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> us(-0.2, 1.2), ul(-8.0, 5.0);
  double worst = 0.0, worstTau = 0.0;
  for (int n = 0; n < 20000; ++n) {
    float sf = float(us(rng)), sb = float(n % 17 == 0 ? sf : float(us(rng))), l = float(std::pow(10.0, ul(rng)));
    SegmentResult d = oracle.integrate(sf, sb, l);
    SegmentResultF f = segmentIntegralExactF(g, sf, sb, l);
    double err = relErr(glm::dvec3(f.radiance), d.radiance);
    if (glm::length(d.radiance) > 1e-35) worst = std::max(worst, err);  // below that float underflows
    if (d.opticalDepth > 0) worstTau = std::max(worstTau, std::abs(f.opticalDepth - d.opticalDepth) / d.opticalDepth);
  }
  std::printf("float twin vs oracle: max relative radiance error %.3g, optical depth %.3g\n", worst, worstTau);
  EXPECT_LT(worst, 1e-4);
  EXPECT_LT(worstTau, 1e-5);
  // Constant functions, opaque: saturation e / rho.
  GpuTransfer c = packTransferGpu(constE(glm::vec3(1.0f)), constRho(10.0f));
  EXPECT_NEAR(segmentIntegralExactF(c, 0.5f, 0.5f, 1000.0f).radiance.x, 0.1f, 1e-6f);
  EXPECT_EQ(segmentIntegralExactF(c, 0.5f, 0.5f, 0.0f).radiance.x, 0.0f);
}

// Cloud segments (optics cloud): emission albedo x g x rho(f), rho = k f.
TEST(CloudSegment, ConstantRadianceGivesOneMinusTransmittanceForAnyDensityRamp) {
  // d/ds exp(-tau) = -rho exp(-tau): with g constant the integral is g (1 - exp(-tau)) exactly. Up to
  // 1e20 (1e9 per metre, the bound of a cloud's extinction, over ~1e11 m): beyond 2e6 the sub-intervals
  // were capped at 1e6, each then too deep for its quadrature (a dense cloud's reference image speckled).
  const glm::dvec3 albedo(0.9, 0.8, 0.7), g(1.5, 1.2, 0.9);
  for (double depth : {1e-7, 1e-3, 0.5, 3.0, 40.0, 1e4, 1e7, 1e10, 1e20}) {
    for (auto [ff, fb] : {std::pair{1.0, 1.0}, std::pair{0.0, 1.0}, std::pair{1.0, 0.05}}) {
      double l = 2.0, k = depth / (0.5 * l * (ff + fb));
      SegmentResult r = integrateCloudSegment(ff, fb, g, g, l, k, albedo);
      EXPECT_NEAR(r.opticalDepth, depth, 1e-12 * depth);
      for (int c = 0; c < 3; ++c) {
        double expect = albedo[c] * g[c] * -std::expm1(-depth);
        EXPECT_NEAR(r.radiance[c], expect, 1e-12 * std::max(expect, 1e-300)) << depth << " " << ff << " " << fb;
      }
    }
  }
}

TEST(CloudSegment, LinearRadianceInConstantDensityMatchesClosedForm) {
  // integral_0^L (g0 + (g1 - g0) s / L) rho e^(-rho s) ds = g0 (1 - e^-tau) + (g1 - g0) ((1 - e^-tau) / tau - e^-tau).
  for (double tau : {1e-4, 0.3, 2.0, 15.0}) {
    double l = 3.0, f = 0.7, k = tau / (f * l);
    glm::dvec3 g0(2.0, 1.0, 0.0), g1(0.5, 1.0, 3.0);
    SegmentResult r = integrateCloudSegment(f, f, g0, g1, l, k, glm::dvec3(1.0));
    for (int c = 0; c < 3; ++c) {
      double a = -std::expm1(-tau);
      double expect = g0[c] * a + (g1[c] - g0[c]) * (a / tau - std::exp(-tau));
      EXPECT_NEAR(r.radiance[c], expect, 1e-10 * std::max(1.0, std::abs(expect))) << tau << " " << c;
    }
  }
}

TEST(CloudSegment, EmissiveOnlyIsLengthTimesTheMeanOfTheProduct) {
  SegmentResult r = integrateCloudSegment(0.0, 1.0, glm::dvec3(0.0), glm::dvec3(6.0), 2.0, 0.5, glm::dvec3(1.0), true);
  // mean over x of (6x)(0.5x) = 3 x^2 -> 1; times l = 2.
  EXPECT_NEAR(r.radiance.x, 2.0, 1e-12);
  EXPECT_EQ(r.opticalDepth, 0.0);
}
