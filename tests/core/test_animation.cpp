// Step 13, animations and the units users bring: frame patterns, frame ranges, camera paths through
// their keys, series steps by time, and the alternative keys (fov_x_deg, focal_length_mm,
// sun.irradiance, a volume's up_axis, units and extinction), each against its closed form.
#include "core/animation.h"
#include "core/camera.h"
#include "core/error.h"
#include "core/scene.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace nebel;

namespace {

SceneDesc parse(const std::string& text) { return parseScene(text, "s.json", "/base"); }

std::string errorOf(const std::string& text) {
  try {
    parse(text);
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

double distance(const glm::dvec3& a, const glm::dvec3& b) { return glm::length(a - b); }

// Three keys, uneven in time, turning and zooming.
const char* kPath = R"({"camera": {"position": [0, 2, 8], "look_at": [0, 0, 0], "fov_y_deg": 40,
  "path": {"interpolation": "%s", "keys": [
    {"time": 0, "position": [0, 2, 8], "look_at": [0, 0, 0]},
    {"time": 0.5, "position": [6, 2, 6], "look_at": [0, 1, 0], "fov_y_deg": 30},
    {"time": 2, "position": [8, 5, 0], "look_at": [1, 0, 0], "up": [0, 1, 0.2]}]}}})";

std::string pathScene(const char* interpolation) {
  std::string s = kPath;
  return s.replace(s.find("%s"), 2, interpolation);
}

}  // namespace

TEST(FramePattern, EveryStyleBecomesTheSameFmtField) {
  struct Case {
    const char* name;
    const char* formatted;  // frame 7
  } cases[] = {
      {"fly_{frame:04}.png", "fly_0007.png"}, {"fly_{frame}.exr", "fly_7.exr"},
      {"fly_####.png", "fly_0007.png"},        {"a#b_##.exr", "a#b_07.exr"},  // Blender: the last run of #
      {"fly_%04d.png", "fly_0007.png"},        {"fly_%d.png", "fly_7.png"},
      {"100%%_%03d.png", "100%_007.png"},      {"{x}_###.png", "{x}_007.png"},  // braces stay literal
  };
  for (const Case& c : cases) {
    std::optional<std::string> p = framePattern(c.name);
    ASSERT_TRUE(p) << c.name;
    EXPECT_EQ(formatFrame(*p, 7, "-o"), c.formatted) << c.name;
  }
  for (const char* none : {"fly.png", "100%.png", "{x}.png", "%s.png"}) EXPECT_FALSE(framePattern(none)) << none;
}

TEST(FrameRange, ParsesFirstLastStepAndRefusesTheRest) {
  FrameRange r = parseFrameRange("3:5", "--frame-range");
  EXPECT_EQ(r.first, 3);
  EXPECT_EQ(r.last, 5);
  EXPECT_EQ(r.step, 1);
  r = parseFrameRange("0:99:4", "--frame-range");
  EXPECT_EQ(r.step, 4);
  for (const char* bad : {"", "3", "5:3", "1:2:0", "a:3", "-1:3", "1:2:3:4", "1.5:3", "0:1234567890"}) {
    try {
      parseFrameRange(bad, "--frame-range");
      ADD_FAILURE() << "accepted " << bad;
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("--frame-range"), std::string::npos) << e.what();
    }
  }
}

// Both interpolations pass through every key at its time (position, look_at, up, fov; a key without
// fov_y_deg has the camera's), hold the first key before it and the last after it.
TEST(CameraPath, PassesThroughEveryKeyAtItsTime) {
  for (const char* mode : {"linear", "catmull_rom"}) {
    SceneDesc s = parse(pathScene(mode));
    ASSERT_EQ(s.cameraPath.keys.size(), 3u);
    const double fps = 4.0;  // the keys at frames 0, 2 and 8
    const int frames[] = {0, 2, 8};
    for (int k = 0; k < 3; ++k) {
      const CameraKeyDesc& key = s.cameraPath.keys[size_t(k)];
      CameraDesc c = cameraAtFrame(s, frames[k], fps, 0.0);
      EXPECT_LT(distance(c.position, key.position), 1e-12) << mode << " key " << k;
      EXPECT_LT(distance(c.lookAt, key.lookAt), 1e-12) << mode << " key " << k;
      EXPECT_LT(distance(c.up, key.up), 1e-12) << mode << " key " << k;
      EXPECT_DOUBLE_EQ(c.fovYDeg, k == 1 ? 30.0 : 40.0) << mode << " key " << k;
    }
    EXPECT_EQ(cameraAtFrame(s, 100, fps, 0.0).position, s.cameraPath.keys[2].position);
    EXPECT_EQ(s.camera.nearMetres, cameraAtFrame(s, 3, fps, 0.0).nearMetres);
  }
}

// Linear: the halfway point of a segment is the mean of its keys. Catmull-Rom: through keys evenly
// spaced on a line at even times it moves uniformly (the spline reproduces linear motion), and
// between uneven keys it differs from the linear path (it is not linear interpolation renamed).
TEST(CameraPath, InterpolatesLinearlyOrAlongTheSpline) {
  SceneDesc lin = parse(pathScene("linear"));
  CameraDesc mid = cameraAtFrame(lin, 1, 4.0, 0.0);  // t = 0.25, halfway between keys 0 and 1
  EXPECT_LT(distance(mid.position, glm::dvec3(3, 2, 7)), 1e-12);
  EXPECT_DOUBLE_EQ(mid.fovYDeg, 35.0);

  SceneDesc line = parse(R"({"camera": {"path": {"keys": [
      {"time": 0, "position": [0, 1, 10], "look_at": [0, 0, -100]},
      {"time": 1, "position": [2, 1, 10], "look_at": [0, 0, -100]},
      {"time": 2, "position": [4, 1, 10], "look_at": [0, 0, -100]},
      {"time": 3, "position": [6, 1, 10], "look_at": [0, 0, -100]}]}}})");
  EXPECT_EQ(line.cameraPath.interpolation, PathInterpolation::CatmullRom);  // the default
  for (int f = 0; f <= 30; ++f)
    EXPECT_NEAR(cameraAtFrame(line, f, 10.0, 0.0).position.x, 0.2 * f, 1e-12) << f;

  SceneDesc spline = parse(pathScene("catmull_rom"));
  EXPECT_GT(distance(cameraAtFrame(spline, 1, 4.0, 0.0).position, mid.position), 0.05);
}

// --orbit turns frame f by f x degrees about look_at: computed from the frame number alone, so a frame
// is the same whichever frames came before it.
TEST(CameraPath, OrbitIsAFunctionOfTheFrameNumber) {
  SceneDesc s = parse(R"({"camera": {"position": [0, 2, 8], "look_at": [0, 0, 0]}})");
  CameraDesc c = cameraAtFrame(s, 9, 24.0, 10.0);
  EXPECT_LT(distance(c.position, Camera::orbit(s.camera, 90.0).position), 1e-12);
  EXPECT_LT(distance(c.position, glm::dvec3(8, 2, 0)), 1e-9);
}

TEST(CameraPath, BadPathsNameTheKey) {
  struct Case {
    const char* path;
    const char* mustContain;
  } cases[] = {
      {R"({"keys": []})", "camera.path"},
      {R"({"keys": [{"time": 0, "position": [0, 0, 1]}]})", "look_at"},
      {R"({"keys": [{"time": 1, "position": [0, 0, 1], "look_at": [0, 0, 0]}, {"time": 1, "position": [0, 0, 2], "look_at": [0, 0, 0]}]})",
       "camera.path.keys.1.time"},
      {R"({"keys": [{"time": 0, "position": [0, 0, 1], "look_at": [0, 0, 1]}]})", "camera.path.keys.0.look_at"},
      {R"({"keys": [{"time": 0, "position": [0, 1, 0], "look_at": [0, 0, 0]}]})", "camera.path.keys.0.up"},
      {R"({"keys": [{"time": 0, "position": [0, 0, 1], "look_at": [0, 0, 0], "fov_y_deg": 180}]})", "fov_y_deg"},
      {R"({"interpolation": "cubic", "keys": [{"time": 0, "position": [0, 0, 1], "look_at": [0, 0, 0]}]})", "catmull_rom"},
      {R"({"keys": [{"time": 0, "position": [0, 0, 1], "look_at": [0, 0, 0], "zoom": 2}]})", "zoom"},
  };
  for (const Case& c : cases) {
    std::string e = errorOf(std::string(R"({"camera": {"path": )") + c.path + "}}");
    EXPECT_NE(e.find(c.mustContain), std::string::npos) << c.path << "\n" << e;
  }
}

// A series volume at frame f: step floor(f / fps x series.fps), held at its last; one step a frame
// without series.fps.
TEST(Series, AnAnimationFrameTakesTheStepOfItsTime) {
  SceneDesc s = parse(R"({"volumes": [{"file": "v{frame}.pvm", "series": {"first": 1, "last": 3, "fps": 2}},
                                      {"file": "w{frame}.pvm", "series": {"first": 10, "last": 12}}]})");
  const char* expect[][2] = {{"v1", "w10"}, {"v1", "w11"}, {"v2", "w12"}, {"v2", "w12"}, {"v3", "w12"}, {"v3", "w12"}, {"v3", "w12"}};
  for (int f = 0; f < 7; ++f) {
    SceneDesc at = sceneAtFrame(s, f, 4.0);
    EXPECT_EQ(at.volumes[0].file.stem().string(), expect[f][0]) << f;
    EXPECT_EQ(at.volumes[1].file.stem().string(), expect[f][1]) << f;
    EXPECT_FALSE(at.volumes[0].series);
  }
  // 25 frames at 25 fps with one step a second: frame 25 is step 1 exactly (no 0.999... rounding).
  SceneDesc t = parse(R"({"volumes": [{"file": "v{frame}.pvm", "series": {"first": 0, "last": 9, "fps": 1}}]})");
  EXPECT_EQ(sceneAtFrame(t, 24, 25.0).volumes[0].file.stem().string(), "v0");
  EXPECT_EQ(sceneAtFrame(t, 25, 25.0).volumes[0].file.stem().string(), "v1");
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "v{frame}.pvm", "series": {"first": 0, "fps": 0}}]})").find("series.fps"),
            std::string::npos);
}

// fov_x_deg and focal_length_mm (with Blender's sensor fit) against tan(fov_y / 2) = tan(fov_x / 2) /
// aspect and fov = 2 atan(sensor / 2f); --width/--height re-resolve them.
TEST(CameraUnits, FieldOfViewFromFovXOrAFocalLength) {
  SceneDesc s = parse(R"({"image": {"width": 200, "height": 100}, "camera": {"fov_x_deg": 90}})");
  EXPECT_NEAR(s.camera.fovYDeg, 2.0 * glm::degrees(std::atan(0.5)), 1e-12);
  Camera c = Camera::fromDesc(s.camera, 200, 100);
  EXPECT_NEAR(c.tanHalfFovY * c.aspect, 1.0, 1e-12);  // the horizontal half angle: 45 degrees
  resolveFov(s.camera, 100, 100);
  EXPECT_NEAR(s.camera.fovYDeg, 90.0, 1e-12);

  // Blender's default camera: 50 mm on a 36 mm sensor; landscape: the sensor spans the width.
  SceneDesc b = parse(R"({"image": {"width": 1920, "height": 1080}, "camera": {"focal_length_mm": 50}})");
  const double fovX = 2.0 * std::atan(36.0 / 100.0);
  EXPECT_NEAR(std::tan(glm::radians(b.camera.fovYDeg) / 2) * 1920.0 / 1080.0, std::tan(fovX / 2), 1e-12);
  // Portrait with sensor_fit auto: the sensor spans the height; vertical: always the height.
  SceneDesc p = parse(R"({"image": {"width": 100, "height": 200}, "camera": {"focal_length_mm": 50}})");
  EXPECT_NEAR(p.camera.fovYDeg, glm::degrees(fovX), 1e-12);
  SceneDesc v = parse(R"({"image": {"width": 200, "height": 100},
                          "camera": {"focal_length_mm": 18, "sensor_width_mm": 24, "sensor_fit": "vertical"}})");
  EXPECT_NEAR(v.camera.fovYDeg, glm::degrees(2.0 * std::atan(12.0 / 18.0)), 1e-12);

  EXPECT_NE(errorOf(R"({"camera": {"fov_x_deg": 60, "fov_y_deg": 40}})").find("one of"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"sensor_width_mm": 24}})").find("camera.sensor_width_mm"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"focal_length_mm": 0}})").find("camera.focal_length_mm"), std::string::npos);
  // A horizontal 179 degrees on a 1x100 strip: a vertical angle at 180 within rounding is an error.
  EXPECT_NE(errorOf(R"({"image": {"width": 1, "height": 16384}, "camera": {"focal_length_mm": 1e-5, "sensor_fit": "horizontal"}})")
                .find("camera.focal_length_mm"),
            std::string::npos);
}

TEST(SunUnits, IrradianceIsPiTimesIntensity) {
  SceneDesc s = parse(R"({"sun": {"irradiance": 3.14159265358979}})");
  EXPECT_NEAR(s.sun.intensity, 1.0f, 1e-6f);
  EXPECT_NE(errorOf(R"({"sun": {"irradiance": 3, "intensity": 1}})").find("sun.irradiance"), std::string::npos);
  EXPECT_NE(errorOf(R"({"sun": {"irradiance": -1}})").find("sun.irradiance"), std::string::npos);
}

// world = transform x up_axis x units x file: a Z-up file in centimetres, lifted 5 m.
TEST(VolumeUnits, UpAxisAndUnitsComposeUnderTheTransform) {
  SceneDesc s = parse(R"({"volumes": [{"file": "v.vdb", "up_axis": "z", "units": 0.01,
                                       "transform": {"translate": [0, 5, 0]}}]})");
  const glm::dmat4& m = s.volumes[0].worldFromFile;
  auto at = [&](glm::dvec3 p) { return glm::dvec3(m * glm::dvec4(p, 1.0)); };
  EXPECT_LT(distance(at({0, 0, 100}), {0, 6, 0}), 1e-12);   // file up (z) is world up (y)
  EXPECT_LT(distance(at({100, 0, 0}), {1, 5, 0}), 1e-12);   // x stays x
  EXPECT_LT(distance(at({0, 100, 0}), {0, 5, -1}), 1e-12);  // file y (Blender's forward) is world -z
  EXPECT_GT(glm::determinant(glm::dmat3(m)), 0.0);          // a rotation: handedness kept
  EXPECT_EQ(parse(R"({"volumes": [{"file": "v.vdb"}]})").volumes[0].worldFromFile, glm::dmat4(1.0));
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "v.vdb", "up_axis": "x"}]})").find("volumes.0.up_axis"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "v.vdb", "units": 0}]})").find("volumes.0.units"), std::string::npos);
}

// "extinction" names rho in both optics; "absorption" stays as its older name, never both.
TEST(VolumeUnits, ExtinctionNamesRho) {
  SceneDesc c = parse(R"({"volumes": [{"file": "v.vdb", "optics": "cloud", "extinction": 2.5, "albedo": [0.9, 0.9, 0.9]}]})");
  EXPECT_EQ(c.volumes[0].cloudExtinction, 2.5);
  SceneDesc e = parse(R"({"volumes": [{"file": "v.vdb", "emission": [[0, [1, 1, 1]]], "extinction": [[0, 0], [1, 4]]}]})");
  EXPECT_EQ(e.volumes[0].absorption.values.back(), 4.0f);
  SceneDesc old = parse(R"({"volumes": [{"file": "v.vdb", "optics": "cloud", "absorption": 2.5}]})");
  EXPECT_EQ(old.volumes[0].cloudExtinction, 2.5);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "v.vdb", "extinction": [[0, 1]], "absorption": [[0, 1]]}]})").find("not both"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "v.vdb", "optics": "cloud", "extinction": [[0, 1]]}]})").find("volumes.0.extinction"),
            std::string::npos);
}
