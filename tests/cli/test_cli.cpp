// The nebel command line as a user runs it: exit codes, messages that name the file and the problem,
// no output left behind on failure, EXR/PNG output, --stats, --frames/--orbit, info and reference.
#include "core/image_io.h"
#include "run_nebel.h"
#include "tests/common/png_bytes.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

namespace fs = std::filesystem;

namespace {

using nebel::test::Result;

Result run(const std::string& args, const std::string& env = "") { return nebel::test::runNebel(args, env); }
using nebel::test::readBytes;

class Cli : public nebel::test::TempFolderTest {
 protected:
  Cli() : TempFolderTest("nebel-cli") {}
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
  EXPECT_TRUE(st["passes"].contains("raster"));  // bricks, the default: no GPU sort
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

// Both Yukon layers as preintegrated fog (prisms as tets through the volume engine), with absorption:
// no validation message, the same prisms as pcp, and the fog's passes under their own names.
TEST_F(Cli, RendersTheYukonDemoWithPreintegratedFog) {
  fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "yukon.json";
  if (!fs::exists(fs::path(NEBEL_SHARED_DATA) / "yukon" / "Yukon.map.pgm")) GTEST_SKIP() << "no Yukon data";
  const std::string common = "render " + scene.string() + " --width 64 --height 64 --set fog.absorption=0.01";
  Result r = run(common + " -o " + (dir / "y.png").string() +
                 " --set fog.method='\"preintegrated\"' --set fog.layers.0.method='\"preintegrated\"' --stats " +
                 (dir / "st.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_EQ(r.output.find("validation"), std::string::npos) << r.output;
  Result p = run(common + " -o " + (dir / "p.png").string() + " --stats " + (dir / "sp.json").string());
  ASSERT_EQ(p.exitCode, 0) << p.output;
  nlohmann::json st = nlohmann::json::parse(std::ifstream(dir / "st.json"));
  nlohmann::json sp = nlohmann::json::parse(std::ifstream(dir / "sp.json"));
  EXPECT_EQ(st["prisms"].get<int>(), sp["prisms"].get<int>());  // the same LOD, one prism per fogged triangle
  EXPECT_GT(st["prisms"].get<int>(), 2000);
  EXPECT_TRUE(st["passes"].contains("fog raster"));
  EXPECT_FALSE(st["passes"].contains("fog"));  // no pcp layer left
  EXPECT_GT(st["tets"].get<int>(), st["prisms"].get<int>());  // 3 a prism, 2 where its fog is 0 at one corner, 1 at two
  EXPECT_LE(st["tets"].get<int>(), 3 * st["prisms"].get<int>());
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
  EXPECT_TRUE(st["passes"].contains("raster"));
  // A bad pattern names the key.
  Result pat = run("render " + scene.string() + " -o " + (dir / "x_{frame}.png").string() +
                   " --set volumes.0.file=Storm-{frame:q}");
  EXPECT_EQ(pat.exitCode, 1);
  EXPECT_NE(pat.output.find("volumes.0.file"), std::string::npos) << pat.output;
}

TEST_F(Cli, ShippedCloudScenesRender) {
  // Every shipped scene renders (small), clouds are lit, and only what a scene holds runs.
  for (const char* name : {"default.json", "cirrus.json", "cumulus_field.json", "smoke.json", "island.json"}) {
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
    // Over a terrain every cloud shadows it (and the other clouds): a sun-space map each.
    const std::map<std::string, int> maps{{"default.json", 1}, {"cumulus_field.json", 4}, {"island.json", 5}};
    if (maps.count(name)) EXPECT_EQ(st["volume_shadow_maps"].get<int>(), maps.at(name)) << name;
    // And dims the sky light of the terrain and the other clouds: 6 sky maps each and the surfaces' grid.
    if (maps.count(name)) {
      EXPECT_EQ(st["sky_shadow_maps"].get<int>(), 6 * maps.at(name)) << name;
      EXPECT_EQ(st["sky_visibility_grid"]["size"].get<int>(), 512) << name;
      EXPECT_EQ(st["device_bytes_by_name"]["sky visibility"].get<int>(), 512 * 512 * 4) << name;
    }
  }
  // quality.sky_map 0: none of it (a 1-texel stand-in).
  fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json", stats = dir / "nosky.st.json";
  Result r = run("render " + scene.string() + " -o " + (dir / "nosky.png").string() +
                 " --width 48 --height 36 --set quality.sky_map=0 --stats " + stats.string());
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json st = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(st["sky_shadow_maps"].get<int>(), 0);
  EXPECT_FALSE(st.contains("sky_visibility_grid"));
  EXPECT_LE(st["device_bytes_by_name"]["sky visibility"].get<int>(), 256);  // the stand-in's one allocation
}

namespace {

// The default scene (procedural terrain, valley fog, a lit cumulus) made small: 32x24, a 16-voxel cloud,
// a 33x33 terrain.
const char* kSmallDefault =
    " --width 32 --height 24 --set volumes.0.procedural.size=16 --set terrain.procedural.resolution=33";


// A copy of a PNG whose IHDR claims width x height (the chunk's CRC fixed, so libpng reads the header).
std::string pngClaiming(std::string png, uint32_t width, uint32_t height) {
  using nebel::test::bigEndian32;
  const size_t ihdr = png.find("IHDR");
  png.replace(ihdr + 4, 8, bigEndian32(width) + bigEndian32(height));
  png.replace(ihdr + 17, 4, bigEndian32(nebel::test::crc32(png.substr(ihdr, 17))));
  return png;
}

// A copy of an EXR whose dataWindow is (0, 0) - (xmax, ymax).
std::string exrClaiming(std::string exr, int32_t xmax, int32_t ymax) {
  const std::string key("dataWindow\0box2i\0", 17);
  const size_t at = exr.find(key);
  if (at == std::string::npos) return exr;
  const size_t box = at + key.size() + 4;  // after the attribute's size
  std::memcpy(exr.data() + box + 8, &xmax, 4);
  std::memcpy(exr.data() + box + 12, &ymax, 4);
  return exr;
}

}  // namespace

// The accurate lighting end to end: quality.walks on the small default scene renders, reports its walks
// in --stats (the cumulus's lattice points, the paths, the device, one run: its phase is isotropic) and
// their progress on stderr (NEBEL_PROGRESS_DELAY=0: paths on the GPU, lattice points on the CPU), which
// --quiet silences.
TEST_F(Cli, AccurateLightingWalksReportTheirWorkAndProgress) {
  fs::path stats = dir / "st.json";
  fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json";
  Result r = run("render " + scene.string() + " -o " + (dir / "w.png").string() + kSmallDefault +
                     " --set quality.walks=4 --stats " + stats.string(),
                 "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  EXPECT_NE(r.output.find("lighting walks: path"), std::string::npos) << r.output;
  nlohmann::json st = nlohmann::json::parse(std::ifstream(stats));
  ASSERT_TRUE(st.contains("lighting_walks"));
  EXPECT_EQ(st["lighting_walks"]["paths"].get<int>(), 4);
  EXPECT_EQ(st["lighting_walks"]["device"].get<std::string>(), "gpu");
  EXPECT_GT(st["lighting_walks"]["points"].get<int>(), 100);
  EXPECT_GT(st["lighting_walks"]["collisions"].get<int64_t>(), 0);
  EXPECT_EQ(st["lighting_walks"]["runs"].get<int>(), 1);
  EXPECT_EQ(st["lighting_walks"]["truncated"].get<int>(), 0);
  const int64_t gpuPoints = st["lighting_walks"]["points"].get<int64_t>();
  Result cpu = run("render " + scene.string() + " -o " + (dir / "c.png").string() + kSmallDefault +
                       " --set quality.walks=4 --set quality.walk_device=cpu --stats " + stats.string(),
                   "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(cpu.exitCode, 0) << cpu.output;
  EXPECT_NE(cpu.output.find("lighting walks: lattice point"), std::string::npos) << cpu.output;
  st = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_EQ(st["lighting_walks"]["device"].get<std::string>(), "cpu");
  EXPECT_EQ(st["lighting_walks"]["points"].get<int64_t>(), gpuPoints) << "the cloud's one volume: the same points";
  Result quiet = run("render " + scene.string() + " -o " + (dir / "q.png").string() + kSmallDefault +
                         " --set quality.walks=4 --quiet",
                     "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(quiet.exitCode, 0) << quiet.output;
  EXPECT_EQ(quiet.output.find("lighting walks"), std::string::npos) << quiet.output;
  // Without walks none of it.
  Result octaves = run("render " + scene.string() + " -o " + (dir / "o.png").string() + kSmallDefault + " --stats " +
                           stats.string(),
                       "NEBEL_PROGRESS_DELAY=0");
  ASSERT_EQ(octaves.exitCode, 0) << octaves.output;
  EXPECT_FALSE(nlohmann::json::parse(std::ifstream(stats)).contains("lighting_walks"));
  EXPECT_NE(run("render " + scene.string() + " -o " + (dir / "bad.png").string() + " --set quality.walks=-3").exitCode, 0);
  Result device = run("render " + scene.string() + " -o " + (dir / "bad.png").string() + " --set quality.walks=4 --set quality.walk_device=tpu");
  EXPECT_NE(device.exitCode, 0);
  EXPECT_NE(device.output.find("walk_device"), std::string::npos) << device.output;
  EXPECT_FALSE(fs::exists(dir / "bad.png"));
}


// Step 7: NEBEL_FAIL_ALLOCATION_AT=k fails the k-th device allocation. For every k until the render
// succeeds: exit 1, "out of device memory allocating <what> (<n> bytes)", no signal, no output file, and no
// validation message (the layer reports every Vulkan object still alive at vkDestroyDevice).
TEST_F(Cli, AllocationFailureAtEveryStepIsACleanError) {
  const fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json";
  const fs::path out = dir / "o.exr";
  int k = 1;
  for (; k < 400; ++k) {
    Result r = run("render " + scene.string() + " -o " + out.string() + kSmallDefault + " --quiet",
                   "NEBEL_FAIL_ALLOCATION_AT=" + std::to_string(k));
    if (r.exitCode == 0) break;
    EXPECT_EQ(r.exitCode, 1) << "k=" << k << "\n" << r.output;
    EXPECT_NE(r.output.find("out of device memory allocating "), std::string::npos) << "k=" << k << "\n" << r.output;
    EXPECT_NE(r.output.find(" bytes)"), std::string::npos) << "k=" << k << "\n" << r.output;
    EXPECT_EQ(r.output.find("validation"), std::string::npos) << "k=" << k << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out)) << "k=" << k;
    EXPECT_TRUE(folderHoldsOnly({})) << "k=" << k;
    if (HasFailure()) break;
  }
  EXPECT_GT(k, 5);     // the scene makes a few dozen allocations: all of them were tried
  EXPECT_LT(k, 400);   // and the render succeeded once the failure came after the last one
  EXPECT_TRUE(fs::exists(out));
  std::fprintf(stderr, "allocation failure injected at k = 1..%d\n", k - 1);
}

// Step 7: the same scene (cloud, terrain, fog) rendered in two processes gives byte-identical EXR files.
TEST_F(Cli, RenderingTwiceGivesByteIdenticalExr) {
  const fs::path scene = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json";
  const std::string args = std::string(kSmallDefault) + " --quiet";
  Result a = run("render " + scene.string() + " -o " + (dir / "a.exr").string() + args);
  ASSERT_EQ(a.exitCode, 0) << a.output;
  Result b = run("render " + scene.string() + " -o " + (dir / "b.exr").string() + args);
  ASSERT_EQ(b.exitCode, 0) << b.output;
  const std::string fa = readBytes(dir / "a.exr"), fb = readBytes(dir / "b.exr");
  EXPECT_GT(fa.size(), 1000u);
  EXPECT_TRUE(fa == fb) << "the two EXR files differ";
  // The image holds all three: not just a background.
  nebel::ImageRGBA img = nebel::readExr(dir / "a.exr");
  double alpha = 0.0;
  for (size_t i = 3; i < img.pixels.size(); i += 4) alpha += img.pixels[i];
  EXPECT_GT(alpha, 1.0);
}

// Step 7: bad input, end to end. Each case: exit 1, a message naming the file or key, no signal, no
// output file and nothing else left in the folder.
// Step 9's rows (outputs onto inputs, series, ill-conditioned transforms, float ranges, messages that
// blamed the wrong thing) are in tests/cli/test_outputs.cpp.
TEST_F(Cli, BadInputChecklist) {
  // Inputs made here: a VDB from mkcloud, an EXR and a PNG from nebel's writers.
  ASSERT_EQ(run("mkcloud --type cumulus --seed 1 --size 8 --quiet -o " + (dir / "cloud.vdb").string()).exitCode, 0);
  nebel::ImageRGBA small;
  small.width = 4;
  small.height = 3;
  small.pixels.assign(4 * 3 * 4, 0.5f);
  nebel::writeExr(dir / "small.exr", small);
  nebel::writePng8(dir / "small.png", 4, 3, std::vector<uint8_t>(4 * 3, 100), 1);
  small.pixels.assign(4 * 3 * 4, 3e38f);
  nebel::writeExr(dir / "huge.exr", small);
  nebel::writePng8(dir / "wide.png", 16385, 1, std::vector<uint8_t>(16385, 100), 1);
  const std::string vdb = readBytes(dir / "cloud.vdb"), exr = readBytes(dir / "small.exr"), png = readBytes(dir / "small.png");
  const std::string hugeExr = readBytes(dir / "huge.exr"), widePng = readBytes(dir / "wide.png");
  for (const char* made : {"cloud.vdb", "small.exr", "small.png", "huge.exr", "wide.png"}) fs::remove(dir / made);
  const fs::path vec3 = fs::path(NEBEL_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_vdb/valid-double-and-vec3.vdb";
  auto hostile = [](const char* name) { return (fs::path(NEBEL_SOURCE_DIR) / "tests/fuzz/corpus/fuzz_vdb" / name).string(); };

  struct Input {
    std::string name, bytes;
  } inputs[] = {
      {"empty.vdb", ""},
      {"garbage.vdb", std::string(3000, 'x')},
      {"cut.vdb", vdb.substr(0, vdb.size() / 2)},
      {"cloud.vdb", vdb},
      {"zero.pgm", "P5\n0 0\n255\n"},
      {"billions.pgm", "P5\n100000 100000\n255\nxx"},
      {"body.pgm", "P5\n4 4\n255\nabc"},
      {"max0.pgm", "P5\n1 1\n0\n\x01"},
      {"max70k.pgm", "P5\n1 1\n70000\n\x01\x02"},
      {"zero.png", pngClaiming(png, 0, 0)},
      {"billions.png", pngClaiming(png, 100000, 100000)},
      {"body.png", png.substr(0, png.size() / 2)},
      {"billions.exr", exrClaiming(exr, 99999, 99999)},
      {"zero.exr", exrClaiming(exr, -1, -1)},
      {"body.exr", exr.substr(0, exr.size() * 2 / 3)},
      {"dims.pvm", "PVM\n3 0 2\n1\n"},
      {"header.pvm", "PVM\n3 x 2\n1\n"},
      {"absurd.pvm", "PVM\n100000 100000 100000\n1\n"},
      {"short.pvm", "PVM\n3 2 2\n1\n\x01\x02\x03"},
      {"huge.exr", hugeExr},
      {"one.pgm", "P5\n1 1\n255\n\x01"},
      {"wide.png", widePng},
  };
  std::vector<std::string> keep;
  for (const Input& in : inputs) {
    std::ofstream(dir / in.name, std::ios::binary).write(in.bytes.data(), std::streamsize(in.bytes.size()));
    keep.push_back(in.name);
  }
  const std::string volume = R"({"image": {"width": 8, "height": 8}, "camera": {"position": [0, 0, 30], "look_at": [0, 0, 0]},
                                 "volumes": [{"file": "FILE", "grid": "GRID"}]})";
  auto volumeScene = [&](const std::string& file, const std::string& grid = "density") {
    std::string s = volume;
    s.replace(s.find("FILE"), 4, file);
    s.replace(s.find("GRID"), 4, grid);
    return s;
  };
  auto terrainScene = [](const std::string& map) {
    return R"({"image": {"width": 8, "height": 8}, "terrain": {"height_map": ")" + map + R"("}})";
  };
  auto fogScene = [](const std::string& map) {
    return R"({"image": {"width": 8, "height": 8}, "terrain": {"procedural": {"resolution": 17}},
               "fog": {"thickness_map": ")" + map + R"("}})";
  };
  struct Case {
    std::string scene, extraArgs, mustContain;
  } cases[] = {
      // OpenVDB files
      {volumeScene("empty.vdb"), "", "empty.vdb"},
      {volumeScene("garbage.vdb"), "", "garbage.vdb: not an OpenVDB file"},
      {volumeScene("cut.vdb"), "", "cut.vdb: truncated"},
      {volumeScene("missing.vdb"), "", "missing.vdb: no such file"},
      {volumeScene("cloud.vdb", "densty"), "", "no grid named 'densty'; grids are: density"},
      {volumeScene(vec3.string(), "vel"), "", "only scalar float or double grids"},
      // height and fog maps
      {terrainScene("zero.pgm"), "", "zero.pgm"},
      {terrainScene("billions.pgm"), "", "billions.pgm"},
      {terrainScene("body.pgm"), "", "body.pgm"},
      {terrainScene("max0.pgm"), "", "max0.pgm"},
      {terrainScene("max70k.pgm"), "", "max70k.pgm"},
      {terrainScene("zero.png"), "", "zero.png"},
      {terrainScene("billions.png"), "", "billions.png"},
      {terrainScene("body.png"), "", "body.png"},
      {terrainScene("billions.exr"), "", "billions.exr"},
      {terrainScene("zero.exr"), "", "zero.exr"},
      {terrainScene("body.exr"), "", "body.exr"},
      {fogScene("billions.png"), "", "billions.png"},
      {fogScene("body.pgm"), "", "body.pgm"},
      // PVM volumes
      {volumeScene("dims.pvm"), "", "dims.pvm"},
      {volumeScene("header.pvm"), "", "header.pvm"},
      {volumeScene("absurd.pvm"), "", "absurd.pvm"},
      {volumeScene("short.pvm"), "", "short.pvm"},
      // step 9 (issue 14), memory from tiny inputs and device limits (more cases: tests/cli/test_hostile.cpp)
      {volumeScene(hostile("hostile-tile-4096.vdb")), "", "grid budget"},
      {volumeScene(hostile("hostile-two-voxels-1000-apart.vdb")), "", "grid budget"},
      {R"({"volumes": [{"file": "x{frame:>1000000000}.pvm", "series": {"first": 1}}]})", "", "volumes.0.file"},
      {R"({"volumes": [{"procedural": {"size": 8}}], "quality": {"preint_table": [1024, 1024, 1024]}})", "",
       "quality.preint_table"},
      {"{}", "-o " + (dir / "o.exr").string() + " --width 16384 --height 16384", "--width/--height"},  // 4 GiB
      {R"({"terrain": {"procedural": {"resolution": 17}, "texture": "wide.png"}})", "", "terrain.texture"},
      // issue 14, the float range (more cases: tests/cli/test_hostile.cpp)
      {terrainScene("huge.exr"), "", "terrain.height_map"},
      {fogScene("huge.exr"), "", "fog.thickness_map"},
      {R"({"terrain": {"height_map": "one.pgm"}, "fog": {"procedural": {}}})", "", "terrain.height_map"},
      {volumeScene(hostile("hostile-half-float-inf.vdb")), "", "saved as half float"},
      {volumeScene(hostile("hostile-values-3e38.vdb")), "", "must be at most 1e+38"},
      {R"({"volumes": [{"procedural": {"size": 8}, "emission": [[0, [0, 0, 0]], [1e39, [1, 1, 1]]]}]})", "",
       "volumes.0.emission: knot positions"},
      {R"({"sun": {}, "volumes": [{"procedural": {"size": 8}, "optics": "cloud", "density_scale": 1e12}]})", "",
       "volumes.0 (procedural cumulus): optics cloud: its largest extinction"},
      // scene JSON
      {"{\"comment\": " + std::string(100000, '['), "", "nesting deeper"},
      {R"({"image": {"width": 8, "width": 9}})", "", "duplicate key 'width'"},
      {R"({"image": {"width": 1e400}})", "", "s.json:1:25: [json.exception.out_of_range.406] number overflow"},
      {R"({"image": {"width": 99999999999}})", "", "image.width"},
      {R"({"camera": {"fov_y_deg": 1e308}})", "", "camera.fov_y_deg"},
      {R"({"image": {"height": -8}})", "", "image.height"},
      {R"({"terrain": {"procedural": {}, "size": [-10, 10]}})", "", "terrain.size"},
      {R"({"camera": {"fov_y_deg": 0}})", "", "camera.fov_y_deg"},
      {R"({"camera": {"position": [0, 10, 0], "look_at": [0, 0, 0], "up": [0, 1, 0]}})", "", "camera.up"},
      {R"({"volumes": [{"procedural": {"size": -4}}]})", "", "volumes.0.procedural.size"},
      // the output
      {"{}", "-o /proc/nebel-unwritable.exr", "/proc/nebel-unwritable.exr"},
      {"{}", "-o " + (dir / "nofolder" / "o.exr").string(), "nofolder"},
  };
  keep.push_back("s.json");
  for (const Case& c : cases) {
    const fs::path s = dir / "s.json";
    std::ofstream(s) << c.scene;
    const std::string output = c.extraArgs.empty() ? "-o " + (dir / "o.exr").string() : c.extraArgs;
    Result r = run("render " + s.string() + " " + output + " --quiet");
    const std::string label = c.scene.substr(0, 160) + " " + output;
    EXPECT_EQ(r.exitCode, 1) << label << "\n" << r.output;
    EXPECT_NE(r.output.find(c.mustContain), std::string::npos) << label << "\n" << r.output;
    EXPECT_LT(r.output.size(), 2000u) << label << "\n" << r.output.substr(0, 2000);
    EXPECT_EQ(r.output.find("validation"), std::string::npos) << label << "\n" << r.output;
    bool onlyInputs = true;
    for (auto& e : fs::directory_iterator(dir))
      onlyInputs = onlyInputs && std::find(keep.begin(), keep.end(), e.path().filename().string()) != keep.end();
    EXPECT_TRUE(onlyInputs) << label << ": a file was left behind";
    EXPECT_FALSE(fs::exists("/proc/nebel-unwritable.exr"));
  }
}

namespace {

// A CSV of `nebel bench` (no quoted field holds a newline): the header's columns and each row's fields.
struct Csv {
  std::vector<std::string> columns;
  std::vector<std::map<std::string, std::string>> rows;
};

std::vector<std::string> csvFields(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    char c = line[i];
    if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') out.back() += line[++i];
    else if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) out.emplace_back();
    else out.back() += c;
  }
  return out;
}

Csv readCsv(const fs::path& p) {
  Csv csv;
  std::ifstream in(p);
  std::string line;
  if (std::getline(in, line)) csv.columns = csvFields(line);
  while (std::getline(in, line)) {
    std::vector<std::string> f = csvFields(line);
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < f.size() && i < csv.columns.size(); ++i) row[csv.columns[i]] = f[i];
    row["#fields"] = std::to_string(f.size());
    csv.rows.push_back(row);
  }
  return csv;
}

}  // namespace

// `nebel bench` on a small emissive cloud with absorption (a 16-voxel cumulus scaled to 3 m, optical
// depth up to ~3 through it) at 64x48, one frame a setting: the columns, one row and one progress line
// per setting of the sweep, finite numbers, and errors that behave: the 16^2 x 8 table is worse than
// the 256^2 x 128 one (its trilinear error on the scalar axes is ~16^2 times larger), and exact beats
// pcp, which drops the absorption (an error of the order of the radiance itself here, against
// exact's float rounding).
TEST_F(Cli, BenchSweepsTheKnobsAndErrorsBehave) {
  fs::path scene = write("b.json", R"({"image": {"width": 64, "height": 48},
    "camera": {"position": [0, 1, 6], "look_at": [0, 0.8, 0], "fov_y_deg": 45},
    "volumes": [{"procedural": {"type": "cumulus", "seed": 3, "size": 16},
                 "transform": {"scale": 0.002},
                 "emission": [[0, [0, 0, 0]], [1, [0.8, 0.6, 0.4]]], "absorption": [[0, 0], [1, 3]]}]})");
  fs::path csvPath = dir / "b.csv";
  Result r = run("bench " + scene.string() + " --csv " + csvPath.string() + " --frames 1");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  Csv csv = readCsv(csvPath);
  for (const char* c : {"setting", "frame_ms", "tets", "prisms", "max_err", "rmse", "p99_err"})
    EXPECT_NE(std::find(csv.columns.begin(), csv.columns.end(), c), csv.columns.end()) << c;
  std::map<std::string, std::map<std::string, std::string>> bySetting;
  for (const auto& row : csv.rows) {
    EXPECT_EQ(row.at("#fields"), std::to_string(csv.columns.size())) << row.at("setting");
    EXPECT_TRUE(bySetting.emplace(row.at("setting"), row).second) << "two rows for " << row.at("setting");
    for (const char* c : {"frame_ms", "max_err", "rmse", "p99_err"}) {
      double v = std::stod(row.at(c));
      EXPECT_TRUE(std::isfinite(v) && v >= 0.0) << row.at("setting") << " " << c << " = " << row.at(c);
    }
    EXPECT_GT(std::stod(row.at("frame_ms")), 0.0) << row.at("setting");
    EXPECT_GT(std::stoll(row.at("tets")), 0) << row.at("setting");
    EXPECT_EQ(std::stoll(row.at("prisms")), 0) << row.at("setting");
    EXPECT_LE(std::stod(row.at("p99_err")), std::stod(row.at("max_err"))) << row.at("setting");
  }
  // The sweep of this scene (pre-integrated, default table, bricks, no terrain): every knob it uses, once.
  const std::vector<std::string> expected = {
      "default",         "method=pcp",        "method=exact",    "table=16x16x8",    "table=32x32x16",
      "table=64x64x32",  "table=256x256x128", "precision=half",  "l_axis=linear",    "lod_error=0.5",
      "lod_error=1",     "lod_error=2",       "lod_error=4",     "lod_error=8",      "sort_key=centroid+tets",
      "primitive=tets",  "primitive=cells",   "brick_size=4",    "brick_size=8",     "brick_size=16",
      "brick_size=64",   "brick_lod=0.1",     "brick_lod=0.5",   "brick_lod=2",      "brick_step=0.25",
      "brick_step=0.5",  "brick_step=1",      "brick_step=2"};
  EXPECT_EQ(csv.rows.size(), expected.size());
  for (const std::string& name : expected) EXPECT_TRUE(bySetting.count(name)) << "no row for " << name;
  size_t progressLines = 0;
  for (size_t at = r.output.find("nebel bench: ["); at != std::string::npos; at = r.output.find("nebel bench: [", at + 1))
    ++progressLines;
  EXPECT_EQ(progressLines, csv.rows.size());
  // Each with the settings done and the time left: the last one at the total, 0 s left.
  const std::string n = std::to_string(csv.rows.size());
  EXPECT_NE(r.output.find("nebel bench: [1/" + n + ", "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("nebel bench: [" + n + "/" + n + ", 0 s left] "), std::string::npos) << r.output;
  auto err = [&](const std::string& setting, const char* column) {
    return bySetting.count(setting) ? std::stod(bySetting[setting].at(column)) : -1.0;
  };
  EXPECT_GT(err("table=16x16x8", "rmse"), err("table=256x256x128", "rmse"));
  EXPECT_GT(err("brick_step=2", "rmse"), err("brick_step=0.25", "rmse"));  // the march's trade
  EXPECT_GT(err("table=16x16x8", "max_err"), err("table=256x256x128", "max_err"));
  EXPECT_LT(err("method=exact", "max_err"), err("method=pcp", "max_err"));
  EXPECT_LT(err("method=exact", "rmse"), err("method=pcp", "rmse"));
  EXPECT_TRUE(folderHoldsOnly({"b.json", "b.csv"}));
}

// `nebel reference --terrain-lod full|frame`: the full-resolution terrain (the default) or the frame's LOD
// mesh; both draw terrain and fog, differ only by the LOD's error, and `frame` is what `render` draws
// (the same mesh, shaded alike: within float rounding away from silhouettes). A bad value and a `mip`
// fog layer are errors naming the option or the key, with no output.
TEST_F(Cli, ReferenceDrawsTheTerrainAtFullResolutionOrTheFramesLod) {
  fs::path scene = write("t.json", R"({"image": {"width": 48, "height": 36},
    "camera": {"position": [520, 260, 480], "look_at": [0, 20, 0], "fov_y_deg": 50, "near": 1, "far": 5000},
    "sky": {}, "sun": {"direction": [0.5, 0.6, -0.3]},
    "terrain": {"procedural": {"seed": 5, "resolution": 129}, "size": [1000, 1000], "height_scale": 200},
    "fog": {"procedural": {"seed": 5}, "thickness_scale": 40, "emission": [0.002, 0.002, 0.003]}})");
  Result help = run("reference --help");
  EXPECT_NE(help.output.find("--terrain-lod"), std::string::npos) << help.output;
  Result full = run("reference " + scene.string() + " -o " + (dir / "full.exr").string() + " -q");
  ASSERT_EQ(full.exitCode, 0) << full.output;
  Result frame = run("reference " + scene.string() + " -o " + (dir / "frame.exr").string() + " --terrain-lod frame -q");
  ASSERT_EQ(frame.exitCode, 0) << frame.output;
  Result fullAgain = run("reference " + scene.string() + " -o " + (dir / "again.exr").string() + " --terrain-lod full -q");
  ASSERT_EQ(fullAgain.exitCode, 0) << fullAgain.output;
  EXPECT_EQ(readBytes(dir / "full.exr"), readBytes(dir / "again.exr"));
  nebel::ImageRGBA a = nebel::readExr(dir / "full.exr"), b = nebel::readExr(dir / "frame.exr");
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  double diff2 = 0.0, sum = 0.0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    ASSERT_TRUE(std::isfinite(a.pixels[i]) && std::isfinite(b.pixels[i]));
    diff2 += double(a.pixels[i] - b.pixels[i]) * double(a.pixels[i] - b.pixels[i]);
    sum += a.pixels[i];
  }
  const double mean = sum / double(a.pixels.size()), rms = std::sqrt(diff2 / double(a.pixels.size()));
  EXPECT_GT(rms, 0.0);
  EXPECT_LT(rms, 0.06 * mean);

  // The GPU's terrain in haze (no fog) against the frame's reference: the same mesh, shading and haze
  // (terrain.frag's L T + S (1 - T), alpha 1 - mean T). Pixels next to the sky (alpha 0: silhouettes,
  // where a float ray and a double ray may pick different sides) are left out.
  fs::path bare = write("bare.json", R"({"image": {"width": 48, "height": 36},
    "camera": {"position": [520, 260, 480], "look_at": [0, 20, 0], "fov_y_deg": 50, "near": 1, "far": 5000},
    "sky": {}, "sun": {"direction": [0.5, 0.6, -0.3]},
    "terrain": {"procedural": {"seed": 5, "resolution": 129}, "size": [1000, 1000], "height_scale": 200},
    "haze": {"density": 40, "scale_height": 300}})");
  ASSERT_EQ(run("render " + bare.string() + " -o " + (dir / "gpu.exr").string() + " -q").exitCode, 0);
  ASSERT_EQ(run("reference " + bare.string() + " -o " + (dir / "cpu.exr").string() + " --terrain-lod frame -q").exitCode, 0);
  nebel::ImageRGBA g = nebel::readExr(dir / "gpu.exr"), c = nebel::readExr(dir / "cpu.exr");
  size_t compared = 0, over = 0;
  double worst = 0.0;
  for (int j = 1; j + 1 < c.height; ++j)
    for (int i = 1; i + 1 < c.width; ++i) {
      bool edge = false;
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di)
          edge = edge || c.at(i + di, j + dj)[3] == 0.0f || g.at(i + di, j + dj)[3] == 0.0f;
      if (edge) continue;
      ++compared;
      for (int k = 0; k < 4; ++k) {
        const double d = std::abs(double(g.at(i, j)[k]) - double(c.at(i, j)[k]));
        worst = std::max(worst, d);
        over += d > 1e-3;
      }
    }
  EXPECT_GT(compared, 700u);
  EXPECT_EQ(over, 0u) << "largest difference " << worst;
  std::printf("render vs reference --terrain-lod frame, away from edges: %zu pixels, max %.3g\n", compared, worst);

  Result bad = run("reference " + scene.string() + " -o " + (dir / "bad.exr").string() + " --terrain-lod coarse");
  EXPECT_NE(bad.exitCode, 0);
  EXPECT_NE(bad.output.find("--terrain-lod"), std::string::npos) << bad.output;
  Result mip = run("reference " + scene.string() + " -o " + (dir / "mip.exr").string() + " --set fog.method=mip");
  EXPECT_EQ(mip.exitCode, 1);
  EXPECT_NE(mip.output.find("fog.method: mip (maximum intensity) has no reference"), std::string::npos) << mip.output;
  EXPECT_FALSE(fs::exists(dir / "bad.exr"));
  EXPECT_FALSE(fs::exists(dir / "mip.exr"));
}
