// `nebel view` as a test can run it: in a window (under Xvfb where there is no display) on lavapipe with
// the validation layer, driven by synthetic input (--events), for --frames N frames. The screenshot of
// the last frame must be exactly `nebel render` of the camera the viewer reports (--camera-out), the
// swapchain image the present pass made within one 8-bit step of it, and no validation message may appear.
#include "core/image_io.h"
#include "run_nebel.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

using nebel::test::Result;

// The window needs an X server: a private Xvfb from xvfb-run (so no window opens on a desktop), else
// the current DISPLAY; neither: skip. Parallel tests start their search for a free server number at
// different places (-n), so two xvfb-run -a rarely race for the same one.
bool haveDisplay() { return std::getenv("DISPLAY") && *std::getenv("DISPLAY"); }
bool haveXvfbRun() {
  static const bool have = std::system("command -v xvfb-run >/dev/null 2>&1") == 0;
  return have;
}

Result run(const fs::path& cwd, const std::string& args, bool window) {
  std::string prefix = "cd '" + cwd.string() + "' && " + nebel::test::nebelEnvironment();
  if (window && haveXvfbRun())
    prefix += "xvfb-run -a -n " + std::to_string(100 + ::getpid() % 800) + " -s '-screen 0 640x480x24' ";
  return nebel::test::runShell(prefix + NEBEL_BINARY + " " + args);
}

struct Png {
  int width = 0, height = 0, channels = 0;
  std::vector<int> bytes;
};

Png readPng8(const fs::path& path) {
  Png p;
  std::vector<float> v = nebel::readPng(path, p.width, p.height, p.channels);
  for (float f : v) p.bytes.push_back(int(std::lround(f * 255.0f)));
  return p;
}

// The largest difference of two 8-bit images (RGB), and how many values differ at all.
int maxDifference(const Png& a, const Png& b, size_t* differing = nullptr) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_EQ(a.channels, b.channels);
  if (a.bytes.size() != b.bytes.size()) return 256;
  int m = 0;
  size_t n = 0;
  for (size_t i = 0; i < a.bytes.size(); ++i) {
    int d = std::abs(a.bytes[i] - b.bytes[i]);
    m = std::max(m, d);
    n += d != 0;
  }
  if (differing) *differing = n;
  return m;
}

// The `nebel render` arguments that reproduce the viewer's final view.
std::string renderArgs(const fs::path& cameraJson) {
  nlohmann::json j = nlohmann::json::parse(std::ifstream(cameraJson));
  EXPECT_TRUE(j["reproducible"].get<bool>());
  std::string args = " --width " + std::to_string(j["width"].get<int>()) + " --height " + std::to_string(j["height"].get<int>());
  for (const auto& s : j["set"]) args += " --set '" + s.get<std::string>() + "'";
  return args;
}

class Viewer : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!haveDisplay() && !haveXvfbRun()) GTEST_SKIP() << "no DISPLAY and no xvfb-run (package xvfb)";
    dir = fs::temp_directory_path() / ("nebel-view-" + std::to_string(::getpid()) + "-" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
  }
  void TearDown() override {
    if (!dir.empty()) fs::remove_all(dir);
  }
  fs::path write(const std::string& name, const std::string& text) {
    fs::path p = dir / name;
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir;
};

// Every pass the renderer has: sky, terrain with its LOD, PCP valley fog, a cloud (cells, preintegrated).
const char* kScene = R"({
  "image": {"width": 64, "height": 48, "background": [0.02, 0.02, 0.03], "exposure_ev": -1.0, "tonemap": "aces"},
  "camera": {"position": [330, 120, 310], "look_at": [-20, 70, -20], "fov_y_deg": 45, "near": 1, "far": 4000},
  "sky": {"zenith": [0.18, 0.35, 0.75], "horizon": [0.7, 0.78, 0.9]},
  "sun": {"direction": [0.4, 0.7, 0.3], "intensity": 2.5},
  "ambient": [0.18, 0.22, 0.3],
  "terrain": {"procedural": {"seed": 7, "resolution": 65}, "size": [600, 600], "height_scale": 70,
              "albedo": [0.32, 0.36, 0.22], "lod": {"res": 2000}},
  "fog": {"procedural": {"seed": 7}, "thickness_scale": 12, "emission": [0.012, 0.013, 0.016], "method": "pcp"},
  "quality": {"primitive": "cells"},
  "volumes": [{"procedural": {"type": "cumulus", "seed": 3, "size": 12},
               "transform": {"translate": [-40, 120, -30], "scale": 6},
               "emission": [[0, [0, 0, 0]], [0.1, [0.025, 0.025, 0.028]], [1, [0.06, 0.06, 0.065]]],
               "absorption": [[0, 0], [1, 0.05]]}]
})";

}  // namespace

// Orbit, wheel zoom, middle and shift pans, a held fly key, a method change (a rebuilt Renderer), a
// window resize (a new swapchain and Renderer), a minimise (zero-size framebuffer) and restore, the help
// overlay and the P screenshot: the last frame equals `nebel render` of the reported camera.
TEST_F(Viewer, ScreenshotEqualsRenderAfterInputResizeAndMinimise) {
  fs::path scene = write("s.json", kScene);
  std::string events =
      "1:drag left 32 24 44 20; 2:wheel 1; 3:drag middle 30 20 34 22; 4:drag shift-left 30 20 28 22; 5:hold W 2;"
      "7:key M; 8:resize 80 60; 9:minimise 3; 10:key H; 11:key P";
  Result v = run(dir, "view s.json --width 64 --height 48 --frames 12 --screenshot shot.png --camera-out cam.json"
                      " --present-out present.png --events '" + events + "'", true);
  ASSERT_EQ(v.exitCode, 0) << v.output;
  EXPECT_EQ(v.output.find("validation"), std::string::npos) << v.output;
  ASSERT_TRUE(fs::exists(dir / "cam.json")) << v.output;
  nlohmann::json cam = nlohmann::json::parse(std::ifstream(dir / "cam.json"));
  EXPECT_EQ(cam["width"], 80);
  EXPECT_EQ(cam["height"], 60);
  EXPECT_EQ(cam["settings"]["method"], "exact");  // preintegrated (the scene's) -> exact
  EXPECT_NE(cam["camera"]["position"], nlohmann::json({330, 120, 310}));  // the input moved it

  std::string args = renderArgs(dir / "cam.json");
  Result r = run(dir, "render s.json -o ref.png --quiet" + args, false);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  Result re = run(dir, "render s.json -o ref.exr --quiet" + args, false);
  ASSERT_EQ(re.exitCode, 0) << re.output;

  // --screenshot and P: the same readback and writer as render, so identical.
  Png ref = readPng8(dir / "ref.png");
  EXPECT_EQ(ref.width, 80);
  EXPECT_EQ(maxDifference(readPng8(dir / "shot.png"), ref), 0);
  EXPECT_EQ(maxDifference(readPng8(dir / "nebel-view-001.png"), ref), 0);
  nebel::ImageRGBA a = nebel::readExr(dir / "nebel-view-001.exr"), b = nebel::readExr(dir / "ref.exr");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_TRUE(a.pixels == b.pixels) << "the viewer's EXR differs from nebel render's";
  // The window's pixels: the present pass's tone map on the GPU, sRGB-encoded by the swapchain format.
  size_t differing = 0;
  int presentMax = maxDifference(readPng8(dir / "present.png"), ref, &differing);
  std::printf("present pass against nebel render: max %d, %zu of %zu values differ\n", presentMax, differing, ref.bytes.size());
  EXPECT_LE(presentMax, 1);
  EXPECT_LE(differing, ref.bytes.size() / 100) << "more than 1% of the window's values differ by one step";
}

// The scene file is reloaded when it changes; an error names the file and keeps the last good scene.
TEST_F(Viewer, ReloadsTheSceneAndKeepsTheLastGoodOneOnError) {
  const char* a = R"({"image": {"width": 40, "height": 30, "background": [0.25, 0.5, 0.75]},
    "camera": {"position": [0, 2, 8], "look_at": [0, 0, 0]}, "ground": {"albedo": [0.5, 0.5, 0.5]}, "sky": {}})";
  const char* b = R"({"image": {"width": 40, "height": 30, "background": [0.25, 0.5, 0.75]},
    "camera": {"position": [3, 3, 6], "look_at": [0, 0.5, 0]}, "ground": {"albedo": [0.8, 0.3, 0.2], "checker": 1}})";
  write("s.json", a);
  write("bad.json", "{\n  \"image\": {\"width\": [1,,2]}\n}\n");
  write("b.json", b);
  Result v = run(dir, "view s.json --frames 4 --screenshot shot.png --camera-out cam.json"
                      " --events '1:copy bad.json s.json; 2:wheel 1; 3:copy b.json s.json'", true);
  ASSERT_EQ(v.exitCode, 0) << v.output;
  EXPECT_NE(v.output.find("s.json:2:"), std::string::npos) << v.output;  // file:line of the syntax error
  EXPECT_NE(v.output.find("showing the last good scene"), std::string::npos) << v.output;
  EXPECT_NE(v.output.find("reloaded"), std::string::npos) << v.output;
  EXPECT_EQ(v.output.find("validation"), std::string::npos) << v.output;
  nlohmann::json cam = nlohmann::json::parse(std::ifstream(dir / "cam.json"));
  EXPECT_EQ(cam["camera"]["position"], nlohmann::json({3, 3, 6}));  // the edited file's new camera
  Result r = run(dir, "render b.json -o ref.png --quiet" + renderArgs(dir / "cam.json"), false);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(maxDifference(readPng8(dir / "shot.png"), readPng8(dir / "ref.png")), 0);
}

// Closing while minimised ends cleanly; a bad scene is an error before any window opens.
TEST_F(Viewer, ClosesWhileMinimisedAndReportsBadScenes) {
  write("s.json", R"({"image": {"width": 32, "height": 24}, "sky": {}})");
  Result v = run(dir, "view s.json --frames 20 --events '2:minimise 3 close'", true);
  EXPECT_EQ(v.exitCode, 0) << v.output;
  EXPECT_EQ(v.output.find("validation"), std::string::npos) << v.output;

  Result missing = run(dir, "view missing.json --frames 1", true);
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.output.find("missing.json"), std::string::npos) << missing.output;
  Result script = run(dir, "view s.json --frames 1 --events '0:jump 3'", true);
  EXPECT_EQ(script.exitCode, 1);
  EXPECT_NE(script.output.find("unknown action 'jump'"), std::string::npos) << script.output;
}

// K adds the camera to the camera path and writes the scene with it (<stem>.path.json); J plays it.
// Played in an automated run at nebel render's frame times (1/24 s a frame), the window's last frame
// is `nebel render` of the written scene at that frame, and the keys are the cameras K saw.
TEST_F(Viewer, KeysRecordACameraPathThatRenderPlays) {
  write("s.json", kScene);
  Result v = run(dir, "view s.json --width 64 --height 48 --frames 8 --screenshot shot.png --camera-out cam.json"
                      " --events '1:key K; 2:drag left 32 24 44 20; 3:key K; 5:key J'", true);
  ASSERT_EQ(v.exitCode, 0) << v.output;
  EXPECT_EQ(v.output.find("validation"), std::string::npos) << v.output;
  ASSERT_TRUE(fs::exists(dir / "s.path.json")) << v.output;
  nlohmann::json scene = nlohmann::json::parse(std::ifstream(dir / "s.path.json"));
  const nlohmann::json& keys = scene["camera"]["path"]["keys"];
  ASSERT_EQ(keys.size(), 2u) << scene.dump();
  EXPECT_EQ(keys[0]["time"], 0.0);
  EXPECT_EQ(keys[1]["time"], 2.0);
  EXPECT_EQ(keys[0]["position"], nlohmann::json({330, 120, 310}));  // the scene's camera, before the drag
  EXPECT_NE(keys[1]["position"], keys[0]["position"]);
  EXPECT_EQ(scene["terrain"], nlohmann::json::parse(kScene)["terrain"]);  // the rest of the scene as it was
  // J at frame 5: frames 5, 6, 7 at t = 0, 1/24, 2/24; the last is frame 2 of the path at 24 fps.
  Result r = run(dir, "render s.path.json -o ref.png --frame-range 2:2 --width 64 --height 48 --quiet", false);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(maxDifference(readPng8(dir / "shot.png"), readPng8(dir / "ref.png")), 0);
  Result end = run(dir, "render s.path.json -o end.png --frame-range 48:48 --width 64 --height 48 --quiet", false);
  ASSERT_EQ(end.exitCode, 0) << end.output;
  EXPECT_GT(maxDifference(readPng8(dir / "shot.png"), readPng8(dir / "end.png")), 0);  // the path moves
}
