// The terrain's shadow (terrain/sun_horizon.h) against closed forms: a step of height H in a flat
// terrain casts a shadow H / tan(e) long for the sun at elevation e; the sun overhead casts none; the
// sun below the horizon lights nothing.
#include "terrain/sun_horizon.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace nebel;

namespace {

// A 65 x 65 map over 640 m x 640 m (10 m grid spacing): 0 for x < 0, `height` metres for x >= 0 (grid
// column 32 is x = 0; the grid's surface ramps up over the cell [-10, 0]).
TerrainLod stepTerrain(double height) {
  HeightField map;
  map.width = map.height = 65;
  map.values.resize(65 * 65);
  for (int j = 0; j < 65; ++j)
    for (int i = 0; i < 65; ++i) map.values[size_t(j) * 65 + size_t(i)] = i >= 32 ? 1.0f : 0.0f;
  TerrainDesc td;
  td.enabled = true;
  td.sizeMetres = {640.0, 640.0};
  td.heightScale = height;
  return TerrainLod(map, nullptr, td, nullptr);
}

glm::dvec3 sunAt(double elevationDeg, double azimuthDeg) {
  const double e = elevationDeg * M_PI / 180.0, a = azimuthDeg * M_PI / 180.0;
  return {std::cos(e) * std::cos(a), std::sin(e), std::cos(e) * std::sin(a)};
}

}  // namespace

TEST(SunHorizon, AStepCastsAShadowHOverTanELong) {
  const TerrainLod lod = stepTerrain(20.0);
  ASSERT_EQ(lod.gridSize(), 65);
  for (double e : {15.0, 30.0, 50.0}) {
    // The sun in +x, beyond the step: its shadow on the low ground ends at x = -20 / tan(e), measured
    // from the step's top edge at x = 0 (the grid's surface is linear between grid points, and so is
    // the horizon: their crossing is the shadow's end, exact here since the sweep runs along the grid).
    const SunHorizon h = sunHorizon(lod, sunAt(e, 0.0));
    const double length = 20.0 / std::tan(e * M_PI / 180.0);
    for (double z : {-200.0, 0.0, 155.0}) {
      EXPECT_FALSE(h.surfaceLit(-length + 0.5, z)) << e;
      EXPECT_TRUE(h.surfaceLit(-length - 0.5, z)) << e;
      EXPECT_TRUE(h.surfaceLit(100.0, z)) << e;    // the plateau
      EXPECT_TRUE(h.surfaceLit(-300.0, z)) << e;   // far from the step
      // A point above the shadow at the step's foot: lit above the ray grazing the edge.
      EXPECT_FALSE(h.lit({-10.0, 20.0 - 10.0 * std::tan(e * M_PI / 180.0) - 0.1, z})) << e;
      EXPECT_TRUE(h.lit({-10.0, 20.0 - 10.0 * std::tan(e * M_PI / 180.0) + 0.1, z})) << e;
    }
    // The sun on the step's other side (-x): the low ground is lit, the plateau's foot too.
    const SunHorizon back = sunHorizon(lod, sunAt(e, 180.0));
    EXPECT_TRUE(back.surfaceLit(-length + 0.5, 0.0));
    EXPECT_TRUE(back.surfaceLit(5.0, 0.0));
  }
  // A diagonal sun: the sweep interpolates between grid points across its path; the shadow's end, on
  // the line through the origin along the sun's azimuth, within a grid spacing of the closed form.
  const double e = 30.0, az = 30.0;
  const SunHorizon h = sunHorizon(lod, sunAt(e, az));
  // Along x: the horizontal distance to the edge along the sun's azimuth is |x| / cos(az).
  const double length = 20.0 / std::tan(e * M_PI / 180.0) * std::cos(az * M_PI / 180.0);
  for (double z : {-100.0, 0.0, 100.0}) {
    EXPECT_FALSE(h.surfaceLit(-length + 10.0, z)) << z;
    EXPECT_TRUE(h.surfaceLit(-length - 10.0, z)) << z;
  }
}

TEST(SunHorizon, OverheadCastsNoneAndBelowTheHorizonLightsNothing) {
  const TerrainLod lod = stepTerrain(20.0);
  const SunHorizon overhead = sunHorizon(lod, {0.0, 1.0, 0.0});
  EXPECT_TRUE(overhead.empty());
  EXPECT_TRUE(overhead.surfaceLit(-5.0, 0.0));
  const SunHorizon set = sunHorizon(lod, glm::normalize(glm::dvec3(1.0, -0.01, 0.0)));
  EXPECT_FALSE(set.surfaceLit(-100.0, 0.0));
  EXPECT_FALSE(set.surfaceLit(100.0, 0.0));
  EXPECT_FALSE(set.lit({0.0, 1000.0, 0.0}));
  // Outside the grid's extent nothing shadows.
  EXPECT_TRUE(set.lit({400.0, 0.0, 0.0}));
}
