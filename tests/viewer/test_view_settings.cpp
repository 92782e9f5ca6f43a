// The viewer's settings: the key cycles, the scene they give, and the `--set` keys that reproduce them
// (which tests/cli/test_viewer.cpp feeds to `nebel render`).
#include "viewer/view_settings.h"

#include <gtest/gtest.h>

#include <algorithm>

using namespace nebel;

namespace {

SceneDesc scene() {
  SceneDesc s;
  s.terrain.enabled = true;
  s.terrain.lodRes = 2000.0;
  s.fog.enabled = true;
  s.volumes.resize(2);
  s.volumes[0].method = VolumeMethod::Preintegrated;
  s.volumes[1].method = VolumeMethod::Pcp;
  return s;
}

bool contains(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

}  // namespace

TEST(ViewSettings, KeysCycleThroughEveryMethodAndPreset) {
  EXPECT_EQ(nextMethod(VolumeMethod::Pcp), VolumeMethod::Preintegrated);
  EXPECT_EQ(nextMethod(VolumeMethod::Preintegrated), VolumeMethod::Exact);
  EXPECT_EQ(nextMethod(VolumeMethod::Exact), VolumeMethod::Pcp);
  EXPECT_EQ(nextQuality(Quality::Scene), Quality::Draft);
  EXPECT_EQ(nextQuality(Quality::Draft), Quality::Fine);
  EXPECT_EQ(nextQuality(Quality::Fine), Quality::Scene);
}

TEST(ViewSettings, DefaultsLeaveTheSceneAsTheFileSaysAtTheWindowSize) {
  bool complete = false;
  EXPECT_TRUE(settingAssignments(scene(), ViewSettings{}, complete).empty());
  EXPECT_TRUE(complete);
  SceneDesc e = effectiveScene(scene(), ViewSettings{}, 80, 60);
  EXPECT_EQ(e.image.width, 80);
  EXPECT_EQ(e.image.height, 60);
  EXPECT_TRUE(e.terrain.enabled && e.fog.enabled);
  ASSERT_EQ(e.volumes.size(), 2u);
  EXPECT_EQ(e.volumes[1].method, VolumeMethod::Pcp);
  EXPECT_EQ(e.terrain.lodRes, 2000.0);
}

TEST(ViewSettings, MethodAndQualityAreReproducibleKeys) {
  ViewSettings s;
  s.method = int(VolumeMethod::Exact);
  s.quality = Quality::Fine;
  SceneDesc e = effectiveScene(scene(), s, 64, 48);
  EXPECT_EQ(e.volumes[0].method, VolumeMethod::Exact);
  EXPECT_EQ(e.volumes[1].method, VolumeMethod::Exact);
  EXPECT_EQ(e.terrain.lodRes, 8000.0);  // fine: 4x the file's
  EXPECT_EQ(e.quality.preintTable, glm::ivec3(192, 192, 96));
  bool complete = false;
  std::vector<std::string> set = settingAssignments(scene(), s, complete);
  EXPECT_TRUE(complete);
  EXPECT_TRUE(contains(set, "volumes.0.method=exact"));
  EXPECT_TRUE(contains(set, "volumes.1.method=exact"));
  EXPECT_TRUE(contains(set, "terrain.lod.res=8000.0"));
  EXPECT_TRUE(contains(set, "quality.preint_table=[192,192,96]"));
  EXPECT_TRUE(contains(set, "quality.brick_step=0.0"));  // fine: the exact walk
  EXPECT_EQ(e.quality.brickStep, 0.0);
  s.quality = Quality::Draft;  // draft: a sample a cell
  EXPECT_EQ(effectiveScene(scene(), s, 64, 48).quality.brickStep, 1.0);
  EXPECT_TRUE(contains(settingAssignments(scene(), s, complete), "quality.brick_step=1.0"));
}

TEST(ViewSettings, TogglesRemoveWhatTheyName) {
  ViewSettings noClouds;
  noClouds.clouds = false;
  bool complete = false;
  EXPECT_TRUE(effectiveScene(scene(), noClouds, 8, 8).volumes.empty());
  EXPECT_EQ(settingAssignments(scene(), noClouds, complete), std::vector<std::string>{"volumes=[]"});
  EXPECT_TRUE(complete);
  // No terrain: no fog either (it lies on the terrain); no --set key removes them.
  ViewSettings noTerrain;
  noTerrain.terrain = false;
  SceneDesc e = effectiveScene(scene(), noTerrain, 8, 8);
  EXPECT_FALSE(e.terrain.enabled);
  EXPECT_FALSE(e.fog.enabled);
  settingAssignments(scene(), noTerrain, complete);
  EXPECT_FALSE(complete);
}

TEST(ViewSettings, CameraKeysRoundTripDoubles) {
  CameraDesc c;
  c.position = {0.1, 1e6 + 0.5, -3};
  std::vector<std::string> set = cameraAssignments(c);
  ASSERT_EQ(set.size(), 6u);
  EXPECT_EQ(set[0], "camera.position=[0.1,1000000.5,-3.0]");
  EXPECT_EQ(cameraJson(c)["position"][1].get<double>(), 1e6 + 0.5);
  CameraDesc d = c;
  EXPECT_TRUE(sameCamera(c, d));
  d.farMetres += 1.0;
  EXPECT_FALSE(sameCamera(c, d));
}
