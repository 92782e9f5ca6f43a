// The volumes' sun-space maps of optical depth (optics/volume_shadow.h) against closed forms: a uniform
// deck under an overhead and a slanted sun (below it, inside it, beside it: the shadow's edge), a field
// growing with height (the depth inside it quadratic: the slices' linear interpolation bound), the
// scenes that build no map, and a cloud under another one lit through it (the CPU lighting).
#include "box_mesh.h"

#include "optics/lighting.h"
#include "optics/volume_shadow.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace nebel;

namespace {

// A deck of `cells` cells a side and `layers` cells high, voxel 1 m, its lattice box's corner at lo.
LatticeMesh deck(int cells, int layers, glm::dvec3 lo, const std::function<float(glm::ivec3)>& value) {
  return test::makeBox({cells + 1, layers + 1, cells + 1}, value,
                       glm::translate(glm::dmat4(1.0), lo));
}

std::function<double(float)> linearRho(double k) {
  return [k](float f) { return k * double(f); };
}

glm::dvec3 sunAt(double elevationDeg, double azimuthDeg = 0.0) {
  const double e = elevationDeg * M_PI / 180.0, a = azimuthDeg * M_PI / 180.0;
  return {std::cos(e) * std::cos(a), std::sin(e), std::cos(e) * std::sin(a)};
}

}  // namespace

// Below a uniform deck 2 m thick (k = 0.5): tau = k x 2 / sin(elevation) at every sun elevation;
// halfway up inside it half that; above it 0; the field is constant along every column, so the
// midpoint rule and the slices' interpolation are exact (float rounding: 1e-6).
TEST(VolumeShadow, UniformDeckIsKThicknessOverSinElevation) {
  const LatticeMesh m = deck(40, 2, {-20.0, 10.0, -20.0}, [](glm::ivec3) { return 1.0f; });
  const DensityGrid g = denseGridOf(m);
  for (double elev : {90.0, 60.0, 30.0}) {
    const glm::dvec3 sun = sunAt(elev, 20.0);
    const VolumeShadowMap map = buildVolumeShadowMap(g, linearRho(0.5), sun, 64, 16);
    const double full = 0.5 * 2.0 / std::sin(elev * M_PI / 180.0);
    // Points whose ray to the sun crosses the deck's middle (x = z = 0 at y = 11).
    for (double y : {0.0, 5.0, 9.99}) {
      const glm::dvec3 p = glm::dvec3(0.0, y, 0.0) - (11.0 - y) / sun.y * glm::dvec3(sun.x, 0.0, sun.z);
      EXPECT_NEAR(map.opticalDepth(p), full, 1e-5 * full) << elev << " deg, y " << y;
    }
    EXPECT_NEAR(map.opticalDepth({0.0, 11.0, 0.0}), 0.5 * full, 1e-5) << "halfway up, " << elev << " deg";
    EXPECT_EQ(map.opticalDepth(glm::dvec3(0.0, 11.0, 0.0) + 1.5 / sun.y * sun), 0.0) << "above the deck";
    EXPECT_NEAR(map.total(), full, 1e-5 * full);
  }
}

// The shadow's edge: a deck over x in [-20, 20] under a sun 30 degrees high towards +x shadows the
// ground (y = 0) over x in [-20 - 12 / tan 30, 20 - 10 / tan 30] fully and nowhere beyond
// beyond x in [-20 - 12 / tan 30, 20 - 10 / tan 30] (between, the rays cross the deck's sides); the
// map's 64 columns span the deck's projection across the sun (u), so the edge is sharp to one column:
// 0.35 m in u, 0.69 m along the ground here.
TEST(VolumeShadow, SlantedSunPutsTheShadowsEdgeWhereItsRaysLeaveTheDeck) {
  const LatticeMesh m = deck(40, 2, {-20.0, 10.0, -20.0}, [](glm::ivec3) { return 1.0f; });
  const glm::dvec3 sun = sunAt(30.0);
  const VolumeShadowMap map = buildVolumeShadowMap(denseGridOf(m), linearRho(0.5), sun, 64, 16);
  const double cot = 1.0 / std::tan(M_PI / 6.0), full = 0.5 * 2.0 / 0.5;
  const double column = 1.01 * (map.hi.x - map.lo.x) / 63.0 / 0.5;  // one column along the ground
  ASSERT_LT(column, 0.75);
  int inside = 0, outside = 0;
  for (double x = -60.0; x <= 20.0; x += 0.25) {
    const glm::dvec3 p(x, 0.0, 0.0);
    // The ray x + t (cos 30, sin 30) meets the deck's bottom at x + 10 cot and its top at x + 12 cot.
    const double bottom = x + 10.0 * cot, top = x + 12.0 * cot;
    const double tau = map.opticalDepth(p);
    if (bottom > -20.0 + column && top < 20.0 - column) {
      EXPECT_NEAR(tau, full, 1e-5) << x;
      ++inside;
    } else if (bottom > 20.0 + column || top < -20.0 - column) {
      EXPECT_EQ(tau, 0.0) << x;
      ++outside;
    }
  }
  EXPECT_GT(inside, 50);
  EXPECT_GT(outside, 50);
}

// A field growing with height, f = j (the layer), 4 layers: from height y in the deck the depth to its
// top is k (16 - y'^2) / 2 (y' = y - 10); the map holds it exactly at its slices' planes and
// interpolates linearly between (error <= k h^2 / 8 per slice of h metres).
TEST(VolumeShadow, InsideAVaryingDeckTheSlicesInterpolateTheQuadraticDepth) {
  const LatticeMesh m = deck(8, 4, {-4.0, 10.0, -4.0}, [](glm::ivec3 p) { return float(p.y); });
  const int slices = 9;  // planes every 0.5 m
  const VolumeShadowMap map = buildVolumeShadowMap(denseGridOf(m), linearRho(0.3), {0.0, 1.0, 0.0}, 16, slices);
  const double h = 4.0 / (slices - 1);
  for (double y = 10.0; y <= 14.0; y += 0.125) {
    const double yy = y - 10.0, want = 0.3 * (16.0 - yy * yy) / 2.0;
    const double onPlane = std::abs(yy / h - std::round(yy / h)) < 1e-9;
    EXPECT_NEAR(map.opticalDepth({0.3, y, -0.2}), want, onPlane ? 1e-5 : 0.3 * h * h / 8.0 + 1e-5) << y;
  }
}

TEST(VolumeShadow, NoMapsWithoutSunOrReceiverOrWithTheKnobOff) {
  SceneDesc s;
  s.sun.enabled = true;
  s.ground.enabled = true;
  VolumeDesc v;
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = 0.2;
  s.volumes = {v};
  const std::vector<LatticeMesh> meshes{deck(4, 2, glm::dvec3(0.0), [](glm::ivec3) { return 1.0f; })};
  EXPECT_EQ(buildVolumeShadows(s, meshes, kMaxVolumeShadowMaps).maps.size(), 1u);
  SceneDesc off = s;
  off.sun.enabled = false;
  EXPECT_TRUE(buildVolumeShadows(off, meshes, kMaxVolumeShadowMaps).empty()) << "no sun";
  off = s;
  off.quality.shadowMap = 0;
  EXPECT_TRUE(buildVolumeShadows(off, meshes, kMaxVolumeShadowMaps).empty()) << "shadow_map 0";
  off = s;
  off.ground.enabled = false;
  EXPECT_TRUE(buildVolumeShadows(off, meshes, kMaxVolumeShadowMaps).empty()) << "nothing to receive it";
  off = s;
  off.volumes[0].optics = VolumeOptics::Emissive;  // absorption 0 (empty transfer function)
  EXPECT_TRUE(buildVolumeShadows(off, meshes, kMaxVolumeShadowMaps).empty()) << "an emissive volume that absorbs nothing";
  off.volumes[0].absorption = test::constRho(0.25f);
  const VolumeShadows e = buildVolumeShadows(off, meshes, kMaxVolumeShadowMaps);
  ASSERT_EQ(e.maps.size(), 1u);
  EXPECT_NEAR(e.opticalDepth({2.0, -1.0, 2.0}), 0.25 * 2.0, 1e-6) << "an emissive volume's absorption(s)";
  std::vector<std::string> notices;
  EXPECT_EQ(buildVolumeShadows(s, meshes, 0, &notices).maps.size(), 0u);
  EXPECT_EQ(notices.size(), 1u) << "a volume beyond the maps is said";
}

// A cloud under a deck, single scattering, sun overhead, no sky: each of its vertices has
// g = E / (4 pi) exp(-(tau_own + tau_deck)), the deck's tau = k_deck x 2; its own map is not counted.
TEST(VolumeShadow, ACloudUnderADeckIsLitThroughIt) {
  const LatticeMesh top = deck(20, 2, {-10.0, 20.0, -10.0}, [](glm::ivec3) { return 1.0f; });
  const LatticeMesh below = deck(4, 4, {-2.0, 5.0, -2.0}, [](glm::ivec3) { return 1.0f; });
  SceneDesc s;
  s.sun.enabled = true;
  s.sun.intensity = 2.0f;
  s.ambient = glm::vec3(0.0f);
  VolumeDesc v;
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = 0.4;
  s.volumes = {v, v};
  s.volumes[1].cloudExtinction = 0.1;
  const std::vector<LatticeMesh> meshes{top, below};
  const VolumeShadows shadows = buildVolumeShadows(s, meshes, kMaxVolumeShadowMaps);
  ASSERT_EQ(shadows.maps.size(), 2u);
  LightingParams lit = cloudLighting(s, s.volumes[1]);
  lit.octaves = 1;
  lit.volumeShadows = &shadows;
  lit.shadowSelf = 1;
  const std::vector<glm::vec3> g = computeVertexRadiance(below, lit);
  for (size_t k = 0; k < g.size(); ++k) {
    const double own = 0.1 * (4 - below.vertexLattice[k].y);  // to the cloud's top (1 m voxels)
    const double want = 0.25 * 2.0 * std::exp(-(own + 0.4 * 2.0));
    ASSERT_NEAR(g[k].x, want, 2e-6 * want) << k;
  }
  // The deck is lit by the sun alone: the cloud below it casts nothing up.
  LightingParams deckLit = cloudLighting(s, s.volumes[0]);
  deckLit.octaves = 1;
  deckLit.volumeShadows = &shadows;
  deckLit.shadowSelf = 0;
  const glm::vec3 gTop = computeVertexRadiance(top, deckLit)[0];
  EXPECT_NEAR(gTop.x, 0.25 * 2.0 * std::exp(-0.4 * 2.0), 1e-6);
}

namespace {

// E_3(x) = integral_0^1 mu exp(-x / mu) dmu (Simpson, 20000 intervals): 2 E_3(tau) is the exact direct
// transmission of a uniform sky's irradiance through a slab of vertical optical depth tau.
double exponentialIntegral3(double x) {
  const int n = 20000;
  double sum = 0.0;
  for (int i = 0; i <= n; ++i) {
    const double mu = double(i) / n, f = mu > 0.0 ? mu * std::exp(-x / mu) : 0.0;
    sum += (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0)) * f;
  }
  return sum / (3.0 * n);
}

// A deck 400 m wide (10 m voxels across, 1 m up), 2 m thick at heights [10, 12], over the ground.
LatticeMesh wideDeck() {
  return test::makeBox({41, 3, 41}, [](glm::ivec3) { return 1.0f; },
                       glm::translate(glm::dmat4(1.0), glm::dvec3(-200.0, 10.0, -200.0)) *
                           glm::scale(glm::dmat4(1.0), glm::dvec3(10.0, 1.0, 10.0)));
}

SceneDesc skyScene(double k) {
  SceneDesc s;
  s.sun.enabled = false;
  s.ambient = glm::vec3(1.0f);
  s.ground.enabled = true;
  VolumeDesc v;
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = k;
  s.volumes = {v};
  return s;
}

}  // namespace

// The sky maps under a uniform deck (k = 0.625 per metre, 2 m: vertical tau 1.25): the ground under its
// middle sees the sky along each of the K = 6 directions w_k through tau / cos(w_k) (every direction's
// ray crosses the deck's top and bottom: the lowest, 85 degrees from the zenith, 143 m off at 12 m up),
// so V = 1 - sum_k c_k (1 - exp(-tau / cos w_k)) to float rounding; that quadrature against the exact
// direct transmission 2 E_3(tau) (the stated approximation) at tau 0.1, 1.25 and 5.
// Beside the deck (1 km off) and above it V = 1 exactly; the directions, weights and the scenes that
// build no sky map.
TEST(SkyShadows, ADeckOccludesTheSkyByTheQuadratureOfItsSlantDepths) {
  const std::vector<LatticeMesh> meshes{wideDeck()};
  for (double tau : {0.1, 1.25, 5.0}) {
    const SceneDesc s = skyScene(tau / 2.0);
    const SkyShadows sky = buildSkyShadows(s, meshes, 6, kMaxVolumeShadowMaps);
    ASSERT_EQ(sky.along.size(), 6u);
    ASSERT_EQ(sky.mapCount(), 6u);
    double want = 1.0, sumW = 0.0;
    for (size_t k = 0; k < 6; ++k) {
      EXPECT_EQ(sky.directions[k], skyDirections(6)[k]);
      EXPECT_GT(sky.directions[k].y, 0.0);
      sumW += sky.weights[k];
      want -= sky.weights[k] * -std::expm1(-tau / sky.directions[k].y);
      EXPECT_NEAR(sky.opticalDepth(k, {3.0, 0.0, -4.0}), tau / sky.directions[k].y, 1e-5 * tau / sky.directions[k].y);
    }
    EXPECT_NEAR(sumW, 1.0, 1e-12);
    for (const glm::dvec3 p : {glm::dvec3(0.0), glm::dvec3(50.0, 0.0, -30.0), glm::dvec3(0.0, 9.0, 0.0)}) {
      EXPECT_NEAR(sky.visibility(p), want, 1e-6) << tau << " at " << p.x << " " << p.y << " " << p.z;
      for (size_t k = 0; k < 6; ++k)
        EXPECT_NEAR(sky.opticalDepth(k, p), tau / sky.directions[k].y, 1e-5 * tau / sky.directions[k].y) << k << " at " << p.x << " " << p.y << " " << p.z;
    }
    const double exact = 2.0 * exponentialIntegral3(tau);
    // The quadrature's error grows with tau (its lowest directions carry the little light left): -0.3%,
    // -1.0%, -5.3% at tau 0.1, 1.25, 5 (2e-3, 1.5e-3, 1e-4 of the unoccluded sky).
    EXPECT_NEAR(want, exact, (tau < 2.0 ? 0.011 : 0.06) * exact) << "6 directions against 2 E_3(" << tau << ")";
    std::printf("tau %.2f: V = %.5f, 2 E_3 = %.5f (%+.2f%%)\n", tau, want, exact, 100.0 * (want - exact) / exact);
    EXPECT_EQ(sky.visibility({1000.0, 0.0, 1000.0}), 1.0) << "beside the deck";
    EXPECT_EQ(sky.visibility({0.0, 13.0, 0.0}), 1.0) << "above the deck";
  }
  SceneDesc off = skyScene(0.5);
  EXPECT_TRUE(buildSkyShadows(off, meshes, 0, kMaxVolumeShadowMaps).empty()) << "no sky direction";
  off.ambient = glm::vec3(0.0f);
  EXPECT_TRUE(buildSkyShadows(off, meshes, 6, kMaxVolumeShadowMaps).empty()) << "no ambient";
  off = skyScene(0.5);
  off.quality.skyMap = 0;
  EXPECT_TRUE(buildSkyShadows(off, meshes, 6, kMaxVolumeShadowMaps).empty()) << "sky_map 0";
  off = skyScene(0.5);
  off.ground.enabled = false;
  EXPECT_TRUE(buildSkyShadows(off, meshes, 6, kMaxVolumeShadowMaps).empty()) << "nothing to receive it";
  off = skyScene(0.5);
  std::vector<std::string> notices;
  EXPECT_TRUE(buildSkyShadows(off, meshes, 6, 0, &notices).empty());
  EXPECT_EQ(notices.size(), 1u) << "a volume beyond the maps is said once";
  EXPECT_EQ(SkyShadows{}.visibility(glm::dvec3(0.0)), 1.0);
}

// A faint cloud (k 1e-6: its own depth and escape weight ~1e-6) under the wide deck, sky only: each
// vertex's sky term sees the deck along every direction, g = ambient / 2 x mean_k exp(-tau / cos w_k)
// to ~1e-5; without the sky maps ambient / 2 (to the same); the deck itself sees none of its own map.
TEST(SkyShadows, ACloudUnderADeckSeesTheSkyThroughIt) {
  SceneDesc s = skyScene(0.625);
  VolumeDesc faint = s.volumes[0];
  faint.cloudExtinction = 1e-6;
  s.volumes.push_back(faint);
  const LatticeMesh below = deck(4, 2, {-2.0, 3.0, -2.0}, [](glm::ivec3) { return 1.0f; });
  const std::vector<LatticeMesh> meshes{wideDeck(), below};
  const SkyShadows sky = buildSkyShadows(s, meshes, 6, kMaxVolumeShadowMaps);
  ASSERT_EQ(sky.mapCount(), 12u);
  LightingParams lit = cloudLighting(s, s.volumes[1]);
  ASSERT_EQ(lit.skyDirections, 6);
  lit.skyShadows = &sky;
  lit.shadowSelf = 1;
  ASSERT_TRUE(hasSkyDepthOutside(lit));
  EXPECT_EQ(depthOutsideStride(lit), 7);
  double want = 0.0;
  for (const glm::dvec3& w : skyDirections(6)) want += std::exp(-1.25 / w.y) / 6.0;
  want *= 0.5;
  const std::vector<glm::vec3> g = computeVertexRadiance(below, lit);
  for (size_t k = 0; k < g.size(); ++k) ASSERT_NEAR(g[k].x, want, 1e-5) << k;
  lit.skyShadows = nullptr;
  for (const glm::vec3& x : computeVertexRadiance(below, lit)) ASSERT_NEAR(x.x, 0.5, 1e-5);
  // The deck sees the faint cloud's maps, not its own: its g as without them (to the faint cloud's 1e-6).
  LightingParams deckLit = cloudLighting(s, s.volumes[0]);
  const std::vector<glm::vec3> alone = computeVertexRadiance(meshes[0], deckLit);
  deckLit.skyShadows = &sky;
  deckLit.shadowSelf = 0;
  EXPECT_TRUE(hasSkyDepthOutside(deckLit));
  const std::vector<glm::vec3> withMaps = computeVertexRadiance(meshes[0], deckLit);
  for (size_t k = 0; k < alone.size(); ++k) ASSERT_NEAR(withMaps[k].x, alone[k].x, 1e-5) << k;
}

// The surfaces' visibility grid over the wide deck's footprint: every grid point the maps' V at the
// surface's height there (a height field given as a function), bilinear between them (a field linear in
// x is interpolated exactly), 1 outside the rectangle; the rectangle holds the deck's box and its
// projection along the lowest sky direction down to the lowest surface (y = 0): 143.5 m beyond the box
// in that direction's azimuth.
TEST(SkyShadows, TheSurfacesGridHoldsTheMapsVisibility) {
  const std::vector<LatticeMesh> meshes{wideDeck()};
  const SceneDesc s = skyScene(0.625);
  const SkyShadows sky = buildSkyShadows(s, meshes, 6, kMaxVolumeShadowMaps);
  EXPECT_EQ(skyVisibilityGridSize(s.quality), 512);
  auto height = [](double x, double) { return 2.0 + 0.01 * x; };  // a gentle slope, below the deck
  const SkyVisibilityGrid grid = skyVisibilityGrid(sky, meshes, 0.0, height, 64);
  ASSERT_EQ(grid.size, 64);
  // The rectangle: the bounds of the deck's corners and of their projections along each w_k to y = 0.
  glm::dvec2 lo(-200.0), hi(200.0);
  for (const glm::dvec3& w : sky.directions)
    for (double cx : {-200.0, 200.0})
      for (double cz : {-200.0, 200.0})
        for (double cy : {10.0, 12.0}) {
          const glm::dvec2 q(cx - cy / w.y * w.x, cz - cy / w.y * w.z);
          lo = glm::min(lo, q), hi = glm::max(hi, q);
        }
  EXPECT_LT(lo.x, -300.0) << "the lowest direction reaches 143.5 m beyond the deck";
  EXPECT_NEAR(grid.origin.x, lo.x, 1e-9);
  EXPECT_NEAR(grid.origin.y, lo.y, 1e-9);
  EXPECT_NEAR(grid.origin.x + 63 * grid.spacing.x, hi.x, 1e-9);
  EXPECT_NEAR(grid.origin.y + 63 * grid.spacing.y, hi.y, 1e-9);
  for (int j : {0, 17, 40, 63})
    for (int i : {0, 20, 31, 63}) {
      const double x = grid.origin.x + i * grid.spacing.x, z = grid.origin.y + j * grid.spacing.y;
      EXPECT_NEAR(grid.at(x, z), sky.visibility({x, height(x, z), z}), 1e-6) << i << " " << j;
    }
  // Between grid points: bilinear.
  const double x = grid.origin.x + 31.25 * grid.spacing.x, z = grid.origin.y + 31.5 * grid.spacing.y;
  const double v00 = grid.at(grid.origin.x + 31 * grid.spacing.x, grid.origin.y + 31 * grid.spacing.y);
  const double v10 = grid.at(grid.origin.x + 32 * grid.spacing.x, grid.origin.y + 31 * grid.spacing.y);
  const double v01 = grid.at(grid.origin.x + 31 * grid.spacing.x, grid.origin.y + 32 * grid.spacing.y);
  const double v11 = grid.at(grid.origin.x + 32 * grid.spacing.x, grid.origin.y + 32 * grid.spacing.y);
  EXPECT_NEAR(grid.at(x, z), 0.5 * (0.75 * v00 + 0.25 * v10) + 0.5 * (0.75 * v01 + 0.25 * v11), 1e-6);
  EXPECT_EQ(grid.at(grid.origin.x - 1.0, 0.0), 1.0) << "outside";
  EXPECT_EQ(grid.at(0.0, grid.origin.y + 64 * grid.spacing.y), 1.0) << "outside";
  EXPECT_TRUE(skyVisibilityGrid(SkyShadows{}, meshes, 0.0, height, 64).empty());
}
