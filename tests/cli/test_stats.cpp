// A scene models only what it names (docs/scene-format.md): `nebel render --stats` shows no pass,
// table or buffer that the scene does not need, and device memory grows with what the scene holds.
#include "run_nebel.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

class Stats : public nebel::test::TempFolderTest {
 protected:
  Stats() : TempFolderTest("nebel-stats") {}

  // Renders one 32x24 frame of the scene whose top-level keys are `keys` (JSON members, without
  // braces) and returns its --stats.
  nlohmann::json statsOf(const std::string& name, const std::string& keys) {
    fs::path scene = dir / (name + ".json"), stats = dir / (name + ".stats.json");
    std::ofstream(scene) << R"({"image": {"width": 32, "height": 24}, "camera": {"position": [0, 40, 120], "look_at": [0, 10, 0]}, )"
                         << keys << "}";
    nebel::test::Result r = nebel::test::runShell(nebel::test::nebelEnvironment() + NEBEL_BINARY + " render " + scene.string() +
                                                  " -o " + (dir / (name + ".exr")).string() + " --stats " + stats.string() + " --quiet");
    EXPECT_EQ(r.exitCode, 0) << name << ": " << r.output;
    if (r.exitCode != 0) return nlohmann::json::object();
    return nlohmann::json::parse(std::ifstream(stats));
  }
};

const char* kGround = R"("ground": {}, "sky": {})";
// A small emissive cloud (procedural, 16 voxels), no sun.
const std::string kVolume = R"("volumes": [{"procedural": {"type": "cumulus", "size": 16}, "transform": {"scale": 4},
  "emission": [[0, [0, 0, 0]], [1, [0.5, 0.5, 0.5]]], "absorption": [[0, 0], [1, 0.5]], "method": "METHOD"}])";
const char* kTerrain = R"("terrain": {"procedural": {"resolution": 33}, "size": [200, 200], "height_scale": 20})";
const char* kFog = R"("fog": {"procedural": {}, "thickness_scale": 10})";

std::string volume(const std::string& method) {
  std::string v = kVolume;
  return v.replace(v.find("METHOD"), 6, method);
}

bool hasPass(const nlohmann::json& st, const char* pass) { return st["passes"].contains(pass); }
bool holds(const nlohmann::json& st, const char* allocation) { return st["device_bytes_by_name"].contains(allocation); }

}  // namespace

// No volumes: no table, no cull/sort/classify/raster pass and none of their buffers; no fog: no fog
// pass, no prisms; no terrain: no terrain buffers.
TEST_F(Stats, AGroundAloneMakesNoVolumeFogOrTerrainWork) {
  nlohmann::json st = statsOf("ground", kGround);
  ASSERT_TRUE(st.contains("device_bytes"));
  EXPECT_TRUE(hasPass(st, "opaque"));
  for (const char* pass : {"fog", "cull", "sort", "classify", "raster", "radiance", "args"}) EXPECT_FALSE(hasPass(st, pass)) << pass;
  EXPECT_EQ(st["tables"], 0);
  EXPECT_EQ(st["prisms"], 0);
  EXPECT_EQ(st["tets"], 0);
  for (const char* allocation : {"preint table", "keys", "ids", "fans", "vertices", "cells", "radix keys scratch"})
    EXPECT_FALSE(holds(st, allocation)) << allocation;
  EXPECT_GT(st["device_bytes"].get<double>(), 0.0);  // the colour and depth targets at least
}

// A preintegrated volume makes one table and sorts; pcp (emission adds in any order) neither; no sun
// and an emissive volume: no radiance pass.
TEST_F(Stats, AVolumeMakesItsTableAndSortOnlyWhereItsMethodNeedsThem) {
  const std::string tets = R"(, "quality": {"primitive": "tets"})";  // the lattice source: cull and sort
  nlohmann::json pre = statsOf("pre", std::string(kGround) + ", " + volume("preintegrated") + tets);
  nlohmann::json pcp = statsOf("pcp", std::string(kGround) + ", " + volume("pcp") + tets);
  nlohmann::json exact = statsOf("exact", std::string(kGround) + ", " + volume("exact") + tets);
  EXPECT_EQ(pre["tables"], 1);
  EXPECT_TRUE(holds(pre, "preint table"));
  for (const char* pass : {"cull", "sort", "classify", "raster"}) EXPECT_TRUE(hasPass(pre, pass)) << pass;
  for (const nlohmann::json* st : {&pcp, &exact}) {
    EXPECT_EQ((*st)["tables"], 0);
    EXPECT_FALSE(holds(*st, "preint table"));
    EXPECT_FALSE(hasPass(*st, "radiance"));
  }
  EXPECT_FALSE(hasPass(pcp, "sort"));
  EXPECT_FALSE(holds(pcp, "radix keys scratch"));
  // pcp's cull writes ids only: its keys buffer is a 16-byte placeholder, the sorted methods' 4 B a tet.
  EXPECT_LE(pcp["device_bytes_by_name"]["keys"].get<double>(), 64.0);
  EXPECT_GE(pre["device_bytes_by_name"]["keys"].get<double>(), 4.0 * pre["tets"].get<double>());
  EXPECT_TRUE(hasPass(exact, "sort"));
  EXPECT_FALSE(hasPass(pre, "radiance"));
  EXPECT_GT(pre["tets"].get<double>(), 0.0);
  // Bricks (the default): ordered on the CPU, so no cull, sort or their buffers; the value grid instead
  // of the mesh. Its tets are those of the bricks in view (culled by brick, not by tet).
  nlohmann::json bricks = statsOf("bricks", std::string(kGround) + ", " + volume("preintegrated"));
  for (const char* pass : {"cull", "sort"}) EXPECT_FALSE(hasPass(bricks, pass)) << pass;
  for (const char* pass : {"classify", "raster"}) EXPECT_TRUE(hasPass(bricks, pass)) << pass;
  for (const char* allocation : {"keys", "ids", "vertices", "cells", "radix keys scratch"})
    EXPECT_FALSE(holds(bricks, allocation)) << allocation;
  EXPECT_TRUE(holds(bricks, "brick grid"));
  EXPECT_GE(bricks["tets"].get<double>(), pre["tets"].get<double>());
  EXPECT_LE(bricks["tets"].get<double>(), bricks["mesh_tets"].get<double>());
}

// A cloud is lit (the radiance pass, its density image and uniforms) only when a sun or the sky lights
// it; unlit, g = 0 and the cloud only absorbs.
TEST_F(Stats, ACloudGetsTheLightingPassOnlyUnderASunOrSky) {
  const std::string cloud = R"("volumes": [{"procedural": {"type": "cumulus", "size": 16}, "transform": {"scale": 4},
    "optics": "cloud", "method": "exact"}])";
  nlohmann::json dark = statsOf("dark", R"("ambient": [0, 0, 0], )" + cloud);
  nlohmann::json sunlit = statsOf("sunlit", R"("sun": {}, )" + cloud);
  EXPECT_FALSE(hasPass(dark, "radiance"));
  EXPECT_TRUE(hasPass(sunlit, "radiance"));
  for (const char* allocation : {"density", "lighting"}) {  // the lighting pass's inputs
    EXPECT_FALSE(holds(dark, allocation)) << allocation;
    EXPECT_TRUE(holds(sunlit, allocation)) << allocation;
  }
}

// Terrain without fog: no fog pass and no prisms; with fog: both. Device memory grows with what the
// scene holds: ground < + volume < + terrain < + fog.
TEST_F(Stats, FogWorkOnlyWithFogAndMemoryGrowsWithTheScene) {
  nlohmann::json ground = statsOf("ground", kGround);
  nlohmann::json withVolume = statsOf("volume", std::string(kGround) + ", " + volume("preintegrated"));
  nlohmann::json withTerrain = statsOf("terrain", std::string(kGround) + ", " + volume("preintegrated") + ", " + kTerrain);
  nlohmann::json withFog =
      statsOf("fog", std::string(kGround) + ", " + volume("preintegrated") + ", " + kTerrain + ", " + kFog);
  EXPECT_FALSE(hasPass(withTerrain, "fog"));
  EXPECT_EQ(withTerrain["prisms"], 0);
  EXPECT_TRUE(hasPass(withFog, "fog"));
  EXPECT_GT(withFog["prisms"].get<double>(), 0.0);
  // The fog in front of the volume (step 11) only where fog and a volume meet: its slices and their images.
  EXPECT_TRUE(hasPass(withFog, "fog slices"));
  for (const char* image : {"fog front", "fog mid 0", "fog mid 3", "fog mid moments"}) EXPECT_TRUE(holds(withFog, image)) << image;
  for (const nlohmann::json* st : {&withVolume, &withTerrain}) EXPECT_FALSE(hasPass(*st, "fog slices"));
  EXPECT_LE(withVolume["device_bytes_by_name"]["fog front"].get<double>(), 1024.0);  // a 1 x 1 stand-in (aligned)
  double bytes[] = {ground["device_bytes"].get<double>(), withVolume["device_bytes"].get<double>(),
                    withTerrain["device_bytes"].get<double>(), withFog["device_bytes"].get<double>()};
  for (int i = 1; i < 4; ++i) EXPECT_GT(bytes[i], bytes[i - 1]) << i;
  std::printf("device bytes: ground %.0f, + volume %.0f, + terrain %.0f, + fog %.0f\n", bytes[0], bytes[1], bytes[2], bytes[3]);
}

// Volumes are drawn interleaved only where they overlap on screen and in depth (step 11): two clouds
// (30 m wide) side by side draw once each; two in the same place draw once per depth slice of their overlap
// (quality.overlap_slices, the whole of both here: no slice of one alone).
TEST_F(Stats, OnlyOverlappingVolumesAreDrawnInSlices) {
  auto cloudAt = [](int x) {
    return R"({"procedural": {"type": "cumulus", "size": 16}, "transform": {"scale": 0.02, "translate": [)" + std::to_string(x) +
           R"(, 0, 0]}, "emission": [[0, [0, 0, 0]], [1, [0.5, 0.5, 0.5]]], "absorption": [[0, 0], [1, 0.5]]})";
  };
  nlohmann::json apart = statsOf("apart", std::string(kGround) + R"(, "volumes": [)" + cloudAt(-50) + ", " + cloudAt(50) + "]");
  nlohmann::json same = statsOf("same", std::string(kGround) + R"(, "volumes": [)" + cloudAt(0) + ", " + cloudAt(0) + "]");
  nlohmann::json four = statsOf("four", std::string(kGround) + R"(, "quality": {"overlap_slices": 4}, "volumes": [)" +
                                             cloudAt(0) + ", " + cloudAt(0) + "]");
  EXPECT_EQ(apart["interleaved_volumes"], 0);
  EXPECT_EQ(apart["interleaved_slices"], 0);
  EXPECT_EQ(same["interleaved_volumes"], 2);
  EXPECT_EQ(same["interleaved_slices"], 32);
  EXPECT_EQ(four["interleaved_slices"], 4);
}

// scenes/valley.json (the README's image of one atmosphere): fog, haze and clouds of which two overlap.
TEST_F(Stats, TheValleySceneHasEveryMediumAndOverlappingClouds) {
  fs::path stats = dir / "valley.stats.json";
  nebel::test::Result r = nebel::test::runShell(
      nebel::test::nebelEnvironment() + NEBEL_BINARY + " render " + (fs::path(NEBEL_SOURCE_DIR) / "scenes" / "valley.json").string() +
      " --width 64 --height 48 -o " + (dir / "valley.exr").string() + " --stats " + stats.string() + " --quiet");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json st = nlohmann::json::parse(std::ifstream(stats));
  EXPECT_GT(st["prisms"].get<double>(), 0.0);
  EXPECT_TRUE(hasPass(st, "fog slices"));
  EXPECT_EQ(st["interleaved_volumes"], 2);
}

// volumes[].refine: the lattice twice as fine holds 8 times the tets. With the accurate lighting a
// cloud whose densest voxels are more than 3 free paths across gets a notice that names the refine that
// brings them within 3 (the lighting is linear between lattice points); refined, or with the octaves
// (whose own error is larger), none.
TEST_F(Stats, AThickCloudIsToldToRefineAndARefinedOneHasFinerCells) {
  auto scene = [](const std::string& extra) {
    return R"("sun": {"direction": [0.4, 0.7, 0.3]}, "quality": {"walks": WALKS, "walk_device": "cpu"},
      "volumes": [{"procedural": {"type": "cumulus", "seed": 5, "size": 16}, "transform": {"scale": 0.04},
      "optics": "cloud", "extinction": 1.25)" + extra + "}]";
  };
  auto walks = [](std::string s, const char* n) { return s.replace(s.find("WALKS"), 5, n); };
  const nlohmann::json thick = statsOf("thick", walks(scene(""), "1"));
  ASSERT_EQ(thick["notices"].size(), 1u) << thick.dump();
  const std::string notice = thick["notices"][0];
  // density 0.853 x 1.25 per metre x 3.75 m voxels = 4.0 free paths
  EXPECT_NE(notice.find("volumes.0: its densest voxels are 4 free paths across"), std::string::npos) << notice;
  EXPECT_NE(notice.find("\"refine\": 2 brings them to 2"), std::string::npos) << notice;
  const nlohmann::json refined = statsOf("refined", walks(scene(R"(, "refine": 2)"), "1"));
  EXPECT_TRUE(refined["notices"].empty()) << refined.dump();
  // Exactly 8: each of the 8 halves of a cell with a non-zero corner has the cell's centre for a corner,
  // where the trilinear interpolant is above 0, and a cell with no non-zero corner is 0 throughout.
  EXPECT_EQ(refined["mesh_tets"].get<int64_t>(), 8 * thick["mesh_tets"].get<int64_t>());
  EXPECT_TRUE(statsOf("octaves", walks(scene(""), "0"))["notices"].empty());
}
