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
