// loadTerrain (src/terrain/terrain_data.h): the fog layers the scene asks for, in its order, with their
// LODs and thickness maxima; the texture as RGBA; bad files named; and the same meshes as a TerrainLod
// built from the maps directly (the renderer's results do not depend on where the terrain was loaded).
#include "core/error.h"
#include "core/image_io.h"
#include "terrain/terrain_data.h"
#include "tests/common/user_error.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

fs::path writeFile(const std::string& name, const std::string& bytes) {
  fs::path d = fs::temp_directory_path() / ("nebel_terrain_data_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  fs::path p = d / name;
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  return p;
}

SceneDesc proceduralScene() {
  SceneDesc s;
  s.terrain.enabled = true;
  s.terrain.procedural = true;
  s.terrain.seed = 3;
  s.terrain.proceduralResolution = 65;
  s.fog.enabled = true;
  s.fog.procedural = true;
  s.fog.seed = 3;
  s.fog.thicknessScale = 30.0;
  return s;
}

}  // namespace

TEST(TerrainData, GroundFogThenTheLayersInSceneOrder) {
  SceneDesc s = proceduralScene();
  // A 2 x 2 thickness map: values 0, 51, 102, 255 of 255; x scale 10 m: at most 10 m.
  const std::string pixels = {char(0), char(51), char(102), char(255)};
  FogLayerDesc sky;
  sky.name = "sky";
  sky.thicknessMap = writeFile("sky.pgm", "P5 2 2 255\n" + pixels);
  sky.thicknessScale = 10.0;
  sky.displaceMetres = 200.0;
  FogLayerDesc own = sky;
  own.name = "own base";
  own.baseIsTerrain = false;
  own.baseHeightMap = sky.thicknessMap;
  s.fog.layers = {sky, own};
  TerrainData d = loadTerrain(s);
  ASSERT_EQ(d.fogLayers.size(), 3u);
  EXPECT_EQ(d.fogLayers[0].name, "ground");
  EXPECT_EQ(d.fogLayers[0].lod, nullptr) << "the ground fog stands on the terrain's mesh";
  const HeightField groundFog = proceduralFogMap(proceduralTerrain(3, 65), 3, 65);
  const float groundMax = *std::max_element(groundFog.values.begin(), groundFog.values.end());
  EXPECT_GT(groundMax, 0.0f);
  EXPECT_EQ(d.fogLayers[0].thicknessMaxMetres, double(groundMax) * 30.0);
  for (size_t i : {1u, 2u}) {
    EXPECT_EQ(d.fogLayers[i].name, s.fog.layers[i - 1].name);
    ASSERT_NE(d.fogLayers[i].lod, nullptr);
    EXPECT_NEAR(d.fogLayers[i].thicknessMaxMetres, 10.0, 1e-12);
  }
  // The terrain's LOD over the 65 x 65 map: S = 65; the own-base layer's over its 2 x 2 map: S = 3.
  EXPECT_EQ(d.lod->gridSize(), 65);
  EXPECT_EQ(d.fogLayers[1].lod->gridSize(), 65);
  EXPECT_EQ(d.fogLayers[2].lod->gridSize(), 3);
  EXPECT_EQ(d.heights.width, 65);
  EXPECT_TRUE(d.texture.rgba.empty());

  // Fog off: no layers, and a terrain LOD without the fog's roughness.
  s.fog.enabled = false;
  TerrainData bare = loadTerrain(s);
  EXPECT_TRUE(bare.fogLayers.empty());
}

TEST(TerrainData, MeshesAreThoseOfTheMapsLodBuiltDirectly) {
  const SceneDesc s = proceduralScene();
  const TerrainData d = loadTerrain(s);
  const HeightField heights = proceduralTerrain(3, 65);
  const HeightField fog = proceduralFogMap(heights, 3, 65);
  const TerrainLod direct(heights, &fog, s.terrain, &s.fog);
  const glm::dvec3 eye(120.0, 260.0, -80.0);
  const TerrainMesh a = d.lod->build(eye, TerrainLod::allInside(), 300.0);
  const TerrainMesh b = direct.build(eye, TerrainLod::allInside(), 300.0);
  EXPECT_GT(a.triangleCount(), 100u);
  EXPECT_EQ(a.indices, b.indices);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.fogThickness, b.fogThickness);
  EXPECT_EQ(d.heights.values, heights.values);
}

TEST(TerrainData, TextureBecomesOpaqueRgba) {
  SceneDesc s = proceduralScene();
  s.terrain.texture = writeFile("tex.ppm", std::string("P6 2 1 255\n") + "\x01\x02\x03\x04\x05\x06");
  TerrainData d = loadTerrain(s);
  EXPECT_EQ(d.texture.width, 2u);
  EXPECT_EQ(d.texture.height, 1u);
  EXPECT_EQ(d.texture.rgba, (std::vector<uint8_t>{1, 2, 3, 255, 4, 5, 6, 255}));
}

TEST(TerrainData, MissingMapsAreNamed) {
  SceneDesc s = proceduralScene();
  FogLayerDesc l;
  l.name = "sky";
  l.thicknessMap = fs::temp_directory_path() / "nebel-no-such-fog-map.pgm";
  s.fog.layers = {l};
  try {
    loadTerrain(s);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("nebel-no-such-fog-map.pgm"), std::string::npos) << e.what();
  }
  s = proceduralScene();
  s.terrain.procedural = false;
  s.terrain.heightMap = fs::temp_directory_path() / "nebel-no-such-height-map.pgm";
  EXPECT_THROW(loadTerrain(s), UserError);
}

// Issue 14: a map is checked as it is read, the message naming its key and file. A 1x1 height map
// under procedural fog was reported by the fog map generated from it ("procedural fog map: size 1 out
// of range"); a layer's base and thickness maps are named by their index.
TEST(TerrainData, MapsUnderTwoByTwoAreNamedByTheirKey) {
  const fs::path one = writeFile("one.pgm", std::string("P5 1 1 255\n") + char(128));
  const fs::path row = writeFile("row.pgm", std::string("P5 5 1 255\n") + std::string(5, char(128)));
  SceneDesc s = proceduralScene();
  s.terrain.procedural = false;
  s.terrain.heightMap = one;
  std::string m = test::messageOf([&] { loadTerrain(s); });
  EXPECT_NE(m.find("terrain.height_map: " + one.string() + ": the map is 1x1 pixels; it needs at least 2x2"), std::string::npos) << m;
  s.terrain.heightMap = row;
  m = test::messageOf([&] { loadTerrain(s); });
  EXPECT_NE(m.find("terrain.height_map: " + row.string() + ": the map is 5x1 pixels"), std::string::npos) << m;

  s = proceduralScene();
  s.fog.procedural = false;
  s.fog.thicknessMap = one;
  m = test::messageOf([&] { loadTerrain(s); });
  EXPECT_NE(m.find("fog.thickness_map: " + one.string()), std::string::npos) << m;

  s = proceduralScene();
  FogLayerDesc l;
  l.name = "sky";
  l.thicknessMap = writeFile("fine.pgm", "P5 2 2 255\n" + std::string(4, char(9)));
  l.baseIsTerrain = false;
  l.baseHeightMap = row;
  s.fog.layers = {l, l};
  s.fog.layers[0].baseIsTerrain = true;
  m = test::messageOf([&] { loadTerrain(s); });
  EXPECT_NE(m.find("fog.layers.1.base.height_map: " + row.string()), std::string::npos) << m;
  s.fog.layers[1].baseHeightMap = l.thicknessMap;
  s.fog.layers[1].thicknessMap = one;
  m = test::messageOf([&] { loadTerrain(s); });
  EXPECT_NE(m.find("fog.layers.1.thickness_map: " + one.string()), std::string::npos) << m;
}

// Issue 14: a map's metres, |value| x its scale, within 1e7 m (as terrain.size), checked as it is read
// and named by key, file and pixel. An EXR height map of 3e38 made the terrain vanish (exit 0); fog
// thickness maps and a layer's base the same.
TEST(TerrainData, MapsBeyondTenThousandKilometresAreNamedByTheirKey) {
  auto exr = [](const std::string& name, float corner) {
    ImageRGBA img;
    img.width = 3;
    img.height = 2;
    img.pixels.assign(3 * 2 * 4, 1.0f);
    img.pixels[4 * 4] = corner;  // pixel (1, 1)
    const fs::path p = writeFile(name, "");
    writeExr(p, img);
    return p;
  };
  SceneDesc s = proceduralScene();
  s.terrain.procedural = false;
  s.terrain.heightScale = 1.0;
  for (float v : {3e38f, -3e38f, 1.1e7f}) {
    s.terrain.heightMap = exr("huge.exr", v);
    const std::string m = test::messageOf([&] { loadTerrain(s); });
    EXPECT_NE(m.find(fmt::format("terrain.height_map: {}: value {:g} at pixel (1, 1) x terrain.height_scale 1 = {:g} m, "
                                 "outside [-1e+07, 1e+07] m",
                                 s.terrain.heightMap.string(), v, double(v))),
              std::string::npos)
        << m;
  }
  s.terrain.heightMap = exr("edge.exr", -1e6f);
  s.terrain.heightScale = 10.0;  // -1e7 m: on the bound
  EXPECT_NO_THROW(loadTerrain(s));
  s.terrain.heightScale = 10.5;
  EXPECT_NE(test::messageOf([&] { loadTerrain(s); }).find("x terrain.height_scale 10.5 = -1.05e+07 m"), std::string::npos);

  s = proceduralScene();
  s.fog.procedural = false;
  s.fog.thicknessMap = exr("thick.exr", 1e30f);
  EXPECT_NE(test::messageOf([&] { loadTerrain(s); }).find("fog.thickness_map: " + s.fog.thicknessMap.string() + ": value 1e+30"),
            std::string::npos);
  s = proceduralScene();
  FogLayerDesc l;
  l.thicknessMap = exr("layer.exr", 2.0f);
  l.thicknessScale = 1e6;  // 2e6 m
  l.baseIsTerrain = false;
  l.baseHeightMap = exr("base.exr", 2e36f);
  s.fog.layers = {l};
  EXPECT_NE(test::messageOf([&] { loadTerrain(s); }).find("fog.layers.0.base.height_map: " + l.baseHeightMap.string()),
            std::string::npos);
  s.fog.layers[0].baseHeightMap = l.thicknessMap;
  s.fog.layers[0].thicknessScale = 1e7;  // 2e7 m
  EXPECT_NE(test::messageOf([&] { loadTerrain(s); }).find("fog.layers.0.thickness_map: " + l.thicknessMap.string() +
                                                         ": value 2 at pixel (1, 1) x fog.layers.0.thickness_scale 1e+07 = 2e+07 m"),
            std::string::npos);
}
