// The nebel command line as a user runs it: exit codes, messages that name the file and the problem,
// no output left behind on failure, EXR/PNG output, --stats, --frames/--orbit, info and reference.
#include "core/image_io.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>

namespace fs = std::filesystem;

namespace {

struct Result {
  int exitCode = -1;
  std::string output;  // stdout and stderr
};

Result run(const std::string& args) {
  std::string cmd = std::string("XDG_RUNTIME_DIR=/tmp NEBEL_VALIDATION=1 ") + NEBEL_BINARY + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  int status = pclose(p);
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() / ("nebel-cli-" + std::to_string(::getpid()) + "-" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir);
  }
  void TearDown() override { fs::remove_all(dir); }
  fs::path write(const std::string& name, const std::string& text) {
    fs::path p = dir / name;
    std::ofstream(p) << text;
    return p;
  }
  bool folderHoldsOnly(std::initializer_list<std::string> names) {
    size_t n = 0;
    for (auto& e : fs::directory_iterator(dir)) {
      ++n;
      bool known = false;
      for (auto& k : names) known = known || e.path().filename() == k;
      if (!known) return false;
    }
    return n == names.size();
  }
  fs::path dir;
};

const char* kScene = R"({"image": {"width": 32, "height": 24, "background": [0.25, 0.5, 0.75]},
  "camera": {"position": [0, 2, 8], "look_at": [0, 0, 0]},
  "ground": {"albedo": [0.5, 0.5, 0.5]}, "sky": {}})";

}  // namespace

TEST_F(Cli, RendersExrWithStats) {
  fs::path scene = write("s.json", kScene);
  Result r = run("render " + scene.string() + " -o " + (dir / "out.exr").string() + " --stats " + (dir / "st.json").string() +
              " --frames 3 --orbit 10 --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nebel::ImageRGBA img = nebel::readExr(dir / "out.exr");
  EXPECT_EQ(img.width, 32);
  EXPECT_EQ(img.height, 24);
  nlohmann::json st = nlohmann::json::parse(std::ifstream(dir / "st.json"));
  for (const char* key : {"device", "frames", "frame_ms", "setup_ms", "passes", "tets", "prisms", "triangles"})
    EXPECT_TRUE(st.contains(key)) << key;
  EXPECT_EQ(st["frames"], 3);
  EXPECT_TRUE(st["passes"].contains("opaque"));
  EXPECT_FALSE(st["passes"].contains("sort"));  // no volumes: no sort pass
  EXPECT_EQ(st["tets"], 0);
}

TEST_F(Cli, RendersPngAndOverridesKeys) {
  fs::path scene = write("s.json", kScene);
  Result r = run("render " + scene.string() + " -o " + (dir / "out.png").string() + " --width 16 --height 8 --set image.exposure_ev=1");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  int w, h, c;
  nebel::readPng(dir / "out.png", w, h, c);
  EXPECT_EQ(w, 16);
  EXPECT_EQ(h, 8);
}

TEST_F(Cli, ErrorsNameTheProblemExitOneAndLeaveNoFile) {
  fs::path good = write("s.json", kScene);
  fs::path bad = write("bad.json", "{\"image\": {\"widht\": 3}}");
  fs::path syntax = write("syntax.json", "{\n  \"image\": [1,,2]\n}");
  struct Case {
    std::string args, mustContain;
  } cases[] = {
      {"render " + bad.string() + " -o " + (dir / "o.exr").string(), "did you mean 'width'"},
      {"render " + syntax.string() + " -o " + (dir / "o.exr").string(), "syntax.json:2:"},
      {"render " + (dir / "missing.json").string() + " -o " + (dir / "o.exr").string(), "missing.json"},
      {"render " + good.string() + " -o " + (dir / "o.jpg").string(), "unknown image format"},
      {"render " + good.string() + " -o /nonexistent-folder/o.exr", "/nonexistent-folder/o.exr"},
      {"render " + good.string() + " -o " + (dir / "o.exr").string() + " --set camera.fov_y_deg=0", "camera.fov_y_deg"},
      {"render " + good.string() + " -o " + (dir / "o.exr").string() + " --set camera.up=[0,-2,-8]", "camera.up"},
      {"render " + good.string() + " -o " + (dir / "o.exr").string() + " --device no-such-gpu", "no-such-gpu"},
      {"info " + (dir / "nothing.vdb").string(), "nothing.vdb"},
  };
  for (const Case& c : cases) {
    Result r = run(c.args);
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.find("validation"), std::string::npos) << r.output;
  }
  EXPECT_TRUE(folderHoldsOnly({"s.json", "bad.json", "syntax.json"}));
}

TEST_F(Cli, InfoListsTheGridsOfTheBlenderFile) {
  fs::path file = fs::path(NEBEL_SHARED_DATA) / "vdb" / "fluid_data_0190.vdb";
  if (!fs::exists(file)) GTEST_SKIP() << file << " is absent";
  Result r = run("info " + file.string());
  ASSERT_EQ(r.exitCode, 0) << r.output;
  for (const char* grid : {"density", "flame", "shadow", "temperature", "velocity"})
    EXPECT_NE(r.output.find(std::string("  ") + grid + ":"), std::string::npos) << r.output;
}

TEST_F(Cli, RendersTheBlenderSmokeByGridNameAndMatchesTheReference) {
  fs::path file = fs::path(NEBEL_SHARED_DATA) / "vdb" / "fluid_data_0190.vdb";
  if (!fs::exists(file)) GTEST_SKIP() << file << " is absent";
  std::string scene = R"({"image": {"width": 32, "height": 32},
    "camera": {"position": [0, 1, 4], "look_at": [0, 0.9, 0]},
    "volumes": [{"file": ")" + file.string() + R"(", "grid": "density", "method": "exact",
                 "emission": [[0, [0, 0, 0]], [1, [2, 2, 2]]], "absorption": [[0, 0], [1, 6]],
                 "transform": {"rotate_axis": [1, 0, 0], "rotate_deg": -90}}]})";
  fs::path s = write("smoke.json", scene);
  Result g = run("render " + s.string() + " -o " + (dir / "gpu.exr").string() + " --stats " + (dir / "st.json").string());
  ASSERT_EQ(g.exitCode, 0) << g.output;
  Result c = run("reference " + s.string() + " -o " + (dir / "ref.exr").string());
  ASSERT_EQ(c.exitCode, 0) << c.output;
  nebel::ImageRGBA a = nebel::readExr(dir / "gpu.exr"), b = nebel::readExr(dir / "ref.exr");
  double maxErr = 0.0, sum = 0.0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    maxErr = std::max(maxErr, double(std::abs(a.pixels[i] - b.pixels[i])));
    sum += b.pixels[i];
  }
  EXPECT_GT(sum, 0.1);          // the smoke is in view
  EXPECT_LE(maxErr, 1e-3);      // method exact: the pixel-test budget
  nlohmann::json st = nlohmann::json::parse(std::ifstream(dir / "st.json"));
  EXPECT_GT(st["tets"].get<int>(), 0);
  EXPECT_TRUE(st["passes"].contains("sort"));
  Result missing = run("render " + s.string() + " -o " + (dir / "x.exr").string() + " --set volumes.0.grid=densty");
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.output.find("velocity"), std::string::npos) << missing.output;  // lists the grids there are
}

TEST_F(Cli, RendersTheYukonDemoWithFog) {
  fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "yukon.json";
  fs::path map = fs::path(NEBEL_SHARED_DATA) / "yukon" / "Yukon.map.pgm";
  if (!fs::exists(map)) GTEST_SKIP() << map << " is absent";
  Result r = run("render " + scene.string() + " -o " + (dir / "y.png").string() + " --width 64 --height 64 --stats " +
                 (dir / "st.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json st = nlohmann::json::parse(std::ifstream(dir / "st.json"));
  // The same without the sky layer (the scene's fog.layers), to count the ground fog's prisms alone.
  Result g = run("render " + scene.string() + " -o " + (dir / "g.png").string() +
                 " --width 64 --height 64 --set fog.layers=[] --stats " + (dir / "sg.json").string());
  ASSERT_EQ(g.exitCode, 0) << g.output;
  nlohmann::json sg = nlohmann::json::parse(std::ifstream(dir / "sg.json"));
  // libMini draws 6,638 triangles, 3,482 ground-fog prisms and 988 sky prisms at this camera
  // (anchors.md); the LOD is the same algorithm, so the counts must be of the same order (the image size
  // does not change the LOD). "prisms" counts both layers; the sky layer's are the difference (measured:
  // 3,436 + 700; its 64 x 64 maps give a 65 x 65 LOD grid, see docs/yukon.md).
  EXPECT_GT(st["triangles"].get<int>(), 4000);
  EXPECT_LT(st["triangles"].get<int>(), 10000);
  // The sky layer's base is not drawn: the same terrain triangles with and without it.
  EXPECT_EQ(st["triangles"].get<int>(), sg["triangles"].get<int>());
  int ground = sg["prisms"].get<int>(), sky = st["prisms"].get<int>() - ground;
  EXPECT_GT(ground, 2000);
  EXPECT_LT(ground, 5000);
  EXPECT_GT(sky, 400);
  EXPECT_LT(sky, 2000);
  EXPECT_TRUE(st["passes"].contains("fog"));
  EXPECT_FALSE(st["passes"].contains("sort"));  // no volumes
  // The LOD's screen error against the full-resolution map at res 1e4 (measured: mean 0.53 px at 512x512).
  ASSERT_TRUE(st.contains("terrain_error_px"));
  EXPECT_LT(st["terrain_error_px"]["mean"].get<double>(), 2.0);
}

TEST_F(Cli, TerrainAndFogErrorsNameTheFile) {
  write("bad.pgm", "P5\n3000000000 3000000000\n255\nxx");
  write("short.pgm", "P5\n4 4\n255\nab");
  struct Case {
    std::string scene, mustContain;
  } cases[] = {
      {R"({"terrain": {"height_map": "missing.pgm"}})", "missing.pgm"},
      {R"({"terrain": {"height_map": "bad.pgm"}})", "bad.pgm"},
      {R"({"terrain": {"height_map": "short.pgm"}})", "short.pgm"},
      {R"({"terrain": {"procedural": {}}, "fog": {"thickness_map": "missing-fog.pgm"}})", "missing-fog.pgm"},
      {R"({"terrain": {"procedural": {}}, "fog": {"layers": [{"thickness_map": "missing-layer.pgm"}]}})", "missing-layer.pgm"},
      {R"({"terrain": {"procedural": {}}, "fog": {"layers": [{"procedural": {}, "base": {"height_map": "missing-base.pgm"}}]}})",
       "missing-base.pgm"},
      {R"({"fog": {"procedural": {}}})", "terrain"},
      {R"({"terrain": {"procedural": {}}, "fog": {"procedural": {}, "method": "mipp"}})", "fog.method"},
      {R"({"terrain": {"procedural": {}, "size": [0, 10]}})", "terrain.size"},
  };
  for (const Case& c : cases) {
    fs::path s = write("s.json", c.scene);
    Result r = run("render " + s.string() + " -o " + (dir / "o.exr").string() + " --width 8 --height 8");
    EXPECT_EQ(r.exitCode, 1) << c.scene << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << c.scene << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir / "o.exr"));
  }
}

TEST_F(Cli, ImportsTheStormAndMakesClouds) {
  fs::path storm = fs::path(NEBEL_SHARED_DATA) / "storm" / "Storm.pvm-t13";
  if (fs::exists(storm)) {
    Result r = run("import " + storm.string() + " -o " + (dir / "storm.vdb").string());
    ASSERT_EQ(r.exitCode, 0) << r.output;
    Result info = run("info " + (dir / "storm.vdb").string());
    EXPECT_NE(info.output.find("density: float"), std::string::npos) << info.output;
  }
  Result m = run("mkcloud --type cumulus --seed 2 --size 16 -o " + (dir / "c.vdb").string());
  ASSERT_EQ(m.exitCode, 0) << m.output;
  Result bad = run("import " + (dir / "c.vdb").string() + " -o " + (dir / "x.vdb").string());
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.output.find("c.vdb"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "x.vdb"));
}

TEST_F(Cli, RendersTheStormSeriesOneImagePerStep) {
  fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "storm.json";
  if (!fs::exists(fs::path(NEBEL_SHARED_DATA) / "storm" / "Storm.pvm-t21")) GTEST_SKIP() << "storm data absent";
  // Without a {frame} field in the output the series is refused before anything is written.
  Result bad = run("render " + scene.string() + " -o " + (dir / "s.png").string());
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_NE(bad.output.find("{frame"), std::string::npos) << bad.output;
  EXPECT_TRUE(folderHoldsOnly({}));
  // Steps 1..3 (t01 is all zero: an empty cloud renders the background) at a small size.
  Result r = run("render " + scene.string() + " -o " + (dir / "s_{frame:02}.exr").string() + " --stats " +
                 (dir / "s_{frame:02}.json").string() + " --width 48 --height 36 --set volumes.0.series.last=3");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_TRUE(folderHoldsOnly({"s_01.exr", "s_02.exr", "s_03.exr", "s_01.json", "s_02.json", "s_03.json"}));
  auto alphaSum = [&](const char* name) {
    nebel::ImageRGBA img = nebel::readExr(dir / name);
    double a = 0.0;
    for (size_t i = 3; i < img.pixels.size(); i += 4) a += img.pixels[i];
    return a;
  };
  EXPECT_EQ(alphaSum("s_01.exr"), 0.0);  // t01 holds no storm
  EXPECT_GT(alphaSum("s_03.exr"), 1.0);  // later steps do
  nlohmann::json st = nlohmann::json::parse(std::ifstream(dir / "s_03.json"));
  EXPECT_TRUE(st["passes"].contains("radiance"));  // a lit cloud: the lighting pass ran
  EXPECT_TRUE(st["passes"].contains("sort"));
  // A bad pattern names the key.
  Result pat = run("render " + scene.string() + " -o " + (dir / "x_{frame}.png").string() +
                   " --set volumes.0.file=Storm-{frame:q}");
  EXPECT_EQ(pat.exitCode, 1);
  EXPECT_NE(pat.output.find("volumes.0.file"), std::string::npos) << pat.output;
}

TEST_F(Cli, ShippedCloudScenesRender) {
  // Every shipped scene renders (small), clouds are lit, and only what a scene holds runs.
  for (const char* name : {"default.json", "cirrus.json", "cumulus_field.json", "smoke.json"}) {
    fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / name;
    if (std::string(name) == "smoke.json" && !fs::exists(fs::path(NEBEL_SHARED_DATA) / "vdb" / "fluid_data_0190.vdb"))
      continue;
    fs::path out = dir / (std::string(name) + ".png"), stats = dir / (std::string(name) + ".st.json");
    Result r = run("render " + scene.string() + " -o " + out.string() + " --width 48 --height 36 --stats " + stats.string());
    ASSERT_EQ(r.exitCode, 0) << name << ": " << r.output;
    nlohmann::json st = nlohmann::json::parse(std::ifstream(stats));
    EXPECT_TRUE(st["passes"].contains("radiance")) << name;
    EXPECT_GT(st["tets"].get<int>(), 0) << name;
    EXPECT_EQ(st["passes"].contains("fog"), std::string(name) == "default.json") << name;
  }
}
