// The pre-integration table contract: axis maps, the CPU table, its float twin, and the table error of
// the trilinear lookup against the exact segment integral (the numbers the l-axis choice rests on).
#include "core/error.h"
#include "optics/preint.h"
#include "optics/segment.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

using namespace nebel;

namespace {

struct Tf {
  const char* name;
  TransferRGB e;
  TransferScalar rho;
};

// Transfer functions over s in [0, 1], lMax = 1 m: thin (tau <= ~1e-3 over lMax), medium (tau ~ 1 -
// 5), opaque (rho up to 1e4 / m: tau ~ 1e4), and a cloud-like one with sharp kinks.
std::vector<Tf> transferFunctions() {
  std::vector<Tf> v;
  v.push_back({"thin", {{0.0f, 1.0f}, {glm::vec3(0.0f), glm::vec3(1e-3f, 2e-3f, 3e-3f)}}, {{0.0f, 1.0f}, {0.0f, 1e-3f}}});
  v.push_back({"medium",
               {{0.0f, 0.3f, 0.55f, 1.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.2f), glm::vec3(0.2f, 2.0f, 0.4f), glm::vec3(3.0f, 1.0f, 0.0f)}},
               {{0.1f, 0.4f, 0.8f}, {0.0f, 3.0f, 0.5f}}});
  v.push_back({"opaque", {{0.0f, 1.0f}, {glm::vec3(0.0f), glm::vec3(1e4f, 5e3f, 2e3f)}}, {{0.0f, 1.0f}, {0.0f, 1e4f}}});
  v.push_back({"cloud",
               {{0.0f, 0.2f, 0.3f, 1.0f}, {glm::vec3(0.0f), glm::vec3(0.0f), glm::vec3(0.8f, 0.8f, 0.9f), glm::vec3(1.0f)}},
               {{0.0f, 0.2f, 0.3f, 1.0f}, {0.0f, 0.0f, 20.0f, 40.0f}}});
  // A step 0.01 wide in s (1.3 texels at nSf = 128): what the s axis cannot resolve (printed only).
  v.push_back({"sharp",
               {{0.0f, 0.2f, 0.21f, 1.0f}, {glm::vec3(0.0f), glm::vec3(0.0f), glm::vec3(0.8f, 0.8f, 0.9f), glm::vec3(1.0f)}},
               {{0.0f, 0.2f, 0.21f, 1.0f}, {0.0f, 0.0f, 20.0f, 40.0f}}});
  return v;
}

struct ErrorStats {
  double maxAbs = 0, rmsAbs = 0;  // radiance error relative to the largest radiance of the sample set
  double maxRelThick = 0;         // per-sample relative error where radiance > 1e-3 of the largest
  double maxAlpha = 0;            // |alpha(lookup tau) - alpha(exact tau)|
  double scale = 0;
};

// Samples: Sf, Sb uniform; l log-uniform over [1e-6, 1] lMax half the time, uniform otherwise.
ErrorStats measure(const std::vector<glm::vec4>& table, const PreintParams& p, const SegmentIntegrator& in,
                   int samples, bool sAtTexels) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<glm::dvec3> ref(samples), got(samples);
  std::vector<double> refTau(samples), gotTau(samples);
  ErrorStats st;
  for (int n = 0; n < samples; ++n) {
    double sf = p.sMin + u01(rng) * (p.sMax - p.sMin), sb = p.sMin + u01(rng) * (p.sMax - p.sMin);
    if (sAtTexels) {  // isolate the l axis: s on texel centres
      sf = p.sFromU(std::round(u01(rng) * (p.resolution.x - 1)) / (p.resolution.x - 1));
      sb = p.sFromU(std::round(u01(rng) * (p.resolution.y - 1)) / (p.resolution.y - 1));
    }
    double l = (n % 2) ? p.lMax * std::pow(10.0, -6.0 * u01(rng)) : p.lMax * u01(rng);
    SegmentResult r = in.integrate(sf, sb, l);
    glm::dvec4 t = lookupPreintCpu(table, p, sf, sb, l);
    ref[n] = r.radiance;
    got[n] = glm::dvec3(t);
    refTau[n] = r.opticalDepth;
    gotTau[n] = t.w;
    st.scale = std::max({st.scale, r.radiance.x, r.radiance.y, r.radiance.z});
  }
  for (int n = 0; n < samples; ++n) {
    glm::dvec3 d = glm::abs(got[n] - ref[n]);
    double e = std::max({d.x, d.y, d.z}) / st.scale;
    st.maxAbs = std::max(st.maxAbs, e);
    st.rmsAbs += e * e;
    double m = std::max({ref[n].x, ref[n].y, ref[n].z});
    if (m > 1e-3 * st.scale) st.maxRelThick = std::max(st.maxRelThick, std::max({d.x, d.y, d.z}) / m);
    st.maxAlpha = std::max(st.maxAlpha, std::abs(alphaFromTau(gotTau[n]) - alphaFromTau(refTau[n])));
  }
  st.rmsAbs = std::sqrt(st.rmsAbs / samples);
  return st;
}

}  // namespace

TEST(Preint, AxisMapsRoundTripAndTexelCentres) {
  for (PreintAxis axis : {PreintAxis::Linear, PreintAxis::Quadratic, PreintAxis::Log1p}) {
    PreintParams p = makePreintParams({}, TransferScalar{{0.0f}, {50.0f}}, -1.0, 3.0, 2.5, {16, 8, 64}, axis);
    EXPECT_NEAR(p.lScale, 0.5 / 50.0, 1e-12);  // kPreintScaleDepth / rhoMax, inside [1e-6 lMax, lMax]
    PreintPushConstants pc = p.pushConstants();
    for (double u = 0.0; u <= 1.0; u += 1.0 / 64) {
      double l = p.lFromU(u);
      EXPECT_NEAR(p.uFromL(l), u, 1e-12);
      // float twins (optics.glsl) agree to float precision
      EXPECT_NEAR(preintLFromUF(float(u), pc), l, 2e-6 * l + 1e-12);
      EXPECT_NEAR(preintUFromLF(float(l), pc), u, 2e-6 * u + 1e-7);
    }
    EXPECT_EQ(p.lFromU(0.0), 0.0);
    EXPECT_NEAR(p.lFromU(1.0), 2.5, 1e-12);
    // texel centres: u = 0 -> (0.5 / n), u = 1 -> (n - 0.5) / n
    glm::dvec3 lo = p.texCoord(-1.0, -1.0, 0.0), hi = p.texCoord(3.0, 3.0, 2.5);
    EXPECT_NEAR(lo.x, 0.5 / 16, 1e-15);
    EXPECT_NEAR(lo.z, 0.5 / 64, 1e-15);
    EXPECT_NEAR(hi.y, 7.5 / 8, 1e-15);
    EXPECT_NEAR(hi.z, 63.5 / 64, 1e-12);
  }
  EXPECT_THROW(makePreintParams({}, {}, 0.0, 1.0, 1.0, {1, 8, 8}), UserError);
  EXPECT_THROW(makePreintParams({}, {}, 0.0, 1.0, 0.0), UserError);
  EXPECT_THROW(makePreintParams({}, {}, 1.0, 0.0, 1.0), UserError);
}

// At texel centres the lookup returns the texel: the table is the oracle rounded to float (1e-6).
TEST(Preint, TableHoldsTheOracleAtTexels) {
  Tf tf = transferFunctions()[1];
  PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0, {9, 7, 5});
  std::vector<glm::vec4> table = buildPreintTableCpu(tf.e, tf.rho, p);
  ASSERT_EQ(table.size(), 9u * 7u * 5u);
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 7; ++j)
      for (int i = 0; i < 9; ++i) {
        double sf, sb, l;
        p.texelSegment(i, j, k, sf, sb, l);
        SegmentResult r = integrateSegment(tf.e, tf.rho, sf, sb, l);
        glm::dvec4 t = lookupPreintCpu(table, p, sf, sb, l);
        EXPECT_NEAR(t.x, r.radiance.x, 1e-6 * r.radiance.x + 1e-30);
        EXPECT_NEAR(t.w, r.opticalDepth, 1e-6 * r.opticalDepth + 1e-30);
        if (k == 0) {
          EXPECT_EQ(t, glm::dvec4(0.0));  // l = 0 is an exact entry
        }
      }
}

// The float twin (what preint_table.comp computes) against the double table: 1e-4 relative per texel
// (radiance max channel, and tau), the tolerance the lead's GPU test can use.
TEST(Preint, FloatEmulationMatchesCpuTable) {
  for (const Tf& tf : transferFunctions()) {
    PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0, {32, 32, 16});
    std::vector<glm::vec4> a = buildPreintTableCpu(tf.e, tf.rho, p), b = buildPreintTableFloatEmulation(tf.e, tf.rho, p);
    double worst = 0, worstTau = 0;
    for (size_t n = 0; n < a.size(); ++n) {
      float m = std::max({a[n].x, a[n].y, a[n].z});
      if (m > 1e-30f) worst = std::max(worst, double(glm::length(glm::vec3(a[n]) - glm::vec3(b[n])) / m));
      if (a[n].w > 0) worstTau = std::max(worstTau, double(std::abs(a[n].w - b[n].w) / a[n].w));
    }
    std::printf("%-7s float twin vs CPU table: max rel radiance %.2g, tau %.2g\n", tf.name, worst, worstTau);
    EXPECT_LT(worst, 1e-4) << tf.name;
    EXPECT_LT(worstTau, 1e-5) << tf.name;
  }
}

// The l-axis choice, measured: s on texel centres (only the l axis interpolates), nL = 64.
TEST(Preint, LAxisChoiceMeasured) {
  struct Axis { const char* name; PreintAxis axis; double scaleFactor; };  // lScale = factor x default
  const Axis axes[] = {{"linear", PreintAxis::Linear, 1}, {"quadratic", PreintAxis::Quadratic, 1},
                       {"log1p x0.25", PreintAxis::Log1p, 0.25}, {"log1p", PreintAxis::Log1p, 1},
                       {"log1p x4", PreintAxis::Log1p, 4}};
  std::printf("l axis (nL = 64, s at texels): max | rms error / max radiance; max rel where > 1e-3; max alpha err\n");
  for (const Tf& tf : transferFunctions()) {
    SegmentIntegrator in(tf.e, tf.rho);
    for (const Axis& ax : axes) {
      PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0, {17, 17, 64}, ax.axis);
      p.lScale = std::clamp(p.lScale * ax.scaleFactor, p.lMax * 1e-6, p.lMax);
      ErrorStats st = measure(buildPreintTableCpu(tf.e, tf.rho, p), p, in, 20000, true);
      std::printf("  %-7s %-12s %d lScale %-9.3g %9.2e %9.2e %9.2e %9.2e\n", tf.name, ax.name, int(p.axis), p.lScale, st.maxAbs,
                  st.rmsAbs, st.maxRelThick, st.maxAlpha);
      if (ax.axis == PreintAxis::Log1p && ax.scaleFactor == 1) {
        EXPECT_LT(st.maxAbs, 1e-2) << tf.name;  // measured: see the report printed above
        EXPECT_LT(st.maxAlpha, 1e-2) << tf.name;
      }
    }
  }
}

// The whole table at the default resolution [128, 128, 64]: lookup error against integrateSegment.
TEST(Preint, DefaultTableError) {
  std::printf("default table 128x128x64, Log1p: max | rms error / max radiance; max rel where > 1e-3; alpha\n");
  for (const Tf& tf : transferFunctions()) {
    PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0);
    auto t0 = std::chrono::steady_clock::now();
    std::vector<glm::vec4> table = buildPreintTableCpu(tf.e, tf.rho, p);
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ErrorStats st = measure(table, p, SegmentIntegrator(tf.e, tf.rho), 50000, false);
    std::printf("  %-7s lScale %-9.3g %9.2e %9.2e %9.2e %9.2e  (build %.2f s)\n", tf.name, p.lScale, st.maxAbs,
                st.rmsAbs, st.maxRelThick, st.maxAlpha, secs);
    // Measured (see the printout): thin 5e-8 max; medium 1.2e-3 max, 2e-5 rms; opaque 0.73 max, 5e-3
    // rms; cloud 0.09 max, 7e-4 rms; sharp 0.31 max, 3e-3 rms. The large maxima are s-axis error, not
    // l-axis (see LAxisChoiceMeasured): where tau changes by orders of magnitude between neighbouring
    // s texels (rho = 1e4 s near s = 0; a 0.01-wide step), trilinear filtering between a transparent and
    // an opaque texel is wrong by up to the full radiance; only a finer s axis helps. Bounds: 2x the
    // measured values.
    const std::string n = tf.name;
    if (n == "thin") { EXPECT_LT(st.maxAbs, 1e-6); }
    if (n == "medium") { EXPECT_LT(st.maxAbs, 3e-3); EXPECT_LT(st.rmsAbs, 5e-5); }
    if (n == "opaque") { EXPECT_LT(st.rmsAbs, 1.1e-2); }
    if (n == "cloud") { EXPECT_LT(st.rmsAbs, 1.5e-3); }
    if (n == "sharp") { EXPECT_LT(st.rmsAbs, 7e-3); }
  }
}

// Thin and opaque single segments through the table: tau ~ 1e-6 keeps its relative precision (alpha
// from tau, no 1 - exp cancellation), tau ~ 1e4 gives alpha = 1 and the saturated radiance e / rho.
TEST(Preint, ThinAndOpaqueSegments) {
  std::vector<Tf> tfs = transferFunctions();
  {
    const Tf& tf = tfs[0];  // thin: rho <= 1e-3 / m
    PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0);
    std::vector<glm::vec4> table = buildPreintTableCpu(tf.e, tf.rho, p);
    SegmentResult r = integrateSegment(tf.e, tf.rho, 0.5, 0.5, 2e-3);  // tau = 1e-6
    glm::dvec4 t = lookupPreintCpu(table, p, 0.5, 0.5, 2e-3);
    EXPECT_NEAR(r.opticalDepth, 1e-6, 1e-12);
    EXPECT_NEAR(t.w, r.opticalDepth, 1e-3 * r.opticalDepth);  // l axis nearly linear there
    EXPECT_NEAR(alphaFromTau(t.w), alphaFromTau(r.opticalDepth), 1e-3 * r.opticalDepth);
    EXPECT_NEAR(t.x, r.radiance.x, 1e-3 * r.radiance.x);
  }
  {
    const Tf& tf = tfs[2];  // opaque: rho = 1e4 s
    PreintParams p = makePreintParams(tf.e, tf.rho, 0.0, 1.0, 1.0);
    std::vector<glm::vec4> table = buildPreintTableCpu(tf.e, tf.rho, p);
    SegmentResult r = integrateSegment(tf.e, tf.rho, 1.0, 1.0, 1.0);
    glm::dvec4 t = lookupPreintCpu(table, p, 1.0, 1.0, 1.0);
    EXPECT_NEAR(r.opticalDepth, 1e4, 1e-6);
    EXPECT_EQ(alphaFromTau(t.w), 1.0);
    EXPECT_NEAR(t.x, 1.0, 1e-6);  // e / rho
    EXPECT_NEAR(r.radiance.x, 1.0, 1e-12);
  }
}
