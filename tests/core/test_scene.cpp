// Scene parsing: defaults, every validation rule, error positions, --set overrides.
#include "core/error.h"
#include "core/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

using namespace nebel;

namespace {

SceneDesc parse(const std::string& text, std::vector<std::string> overrides = {}) {
  return parseScene(text, "s.json", "/base", overrides);
}

// The UserError message of parsing `text`, or "" when it parses.
std::string errorOf(const std::string& text, std::vector<std::string> overrides = {}) {
  try {
    parse(text, overrides);
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Scene, DefaultsMatchTheDocumentedValues) {
  SceneDesc s = parse("{}");
  EXPECT_EQ(s.image.width, 512);
  EXPECT_EQ(s.image.height, 384);
  EXPECT_EQ(s.image.tonemap, Tonemap::Aces);
  EXPECT_EQ(s.camera.fovYDeg, 45.0);
  EXPECT_EQ(s.camera.nearMetres, 0.1);
  EXPECT_EQ(s.camera.farMetres, 100000.0);
  EXPECT_FALSE(s.ground.enabled);
  EXPECT_FALSE(s.sky.enabled);
  EXPECT_FALSE(s.sun.enabled);
  EXPECT_TRUE(s.volumes.empty());
}

TEST(Scene, ReadsEveryStepOneKey) {
  SceneDesc s = parse(R"({"image": {"width": 64, "height": 48, "background": [0.1, 0.2, 0.3], "exposure_ev": 1.5, "tonemap": "none"},
    "camera": {"position": [1, 2, 3], "look_at": [0, 1, 0], "up": [0, 1, 0], "fov_y_deg": 60, "near": 0.5, "far": 500},
    "sky": {"zenith": [0, 0, 1], "horizon": [1, 1, 1]}, "ground": {"height": -2, "albedo": [0.5, 0.4, 0.3], "checker": 4},
    "sun": {"direction": [0, 2, 0], "color": [1, 0.9, 0.8], "intensity": 2}, "ambient": [0.2, 0.2, 0.25]})");
  EXPECT_EQ(s.image.width, 64);
  EXPECT_FLOAT_EQ(s.image.background.z, 0.3f);
  EXPECT_FLOAT_EQ(s.image.exposureEv, 1.5f);
  EXPECT_EQ(s.image.tonemap, Tonemap::None);
  EXPECT_EQ(s.camera.position, glm::dvec3(1, 2, 3));
  EXPECT_EQ(s.camera.fovYDeg, 60.0);
  EXPECT_TRUE(s.sky.enabled);
  EXPECT_TRUE(s.ground.enabled);
  EXPECT_EQ(s.ground.heightMetres, -2.0);
  EXPECT_EQ(s.ground.checkerMetres, 4.0);
  EXPECT_TRUE(s.sun.enabled);
  EXPECT_FLOAT_EQ(s.sun.direction.y, 1.0f);  // normalised
  EXPECT_FLOAT_EQ(s.ambient.z, 0.25f);
}

TEST(Scene, SyntaxErrorsReportFileLineColumn) {
  std::string e = errorOf("{\n  \"image\": {\"width\": 64,,}\n}");
  EXPECT_NE(e.find("s.json:2:"), std::string::npos) << e;
}

TEST(Scene, UnknownKeySuggestsTheClosestValidKey) {
  std::string e = errorOf("{\"image\": {\n   \"widht\": 64}}");
  EXPECT_NE(e.find("s.json:2:4"), std::string::npos) << e;
  EXPECT_NE(e.find("'widht'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'width'"), std::string::npos) << e;
  e = errorOf("{\"camra\": {}}");
  EXPECT_NE(e.find("did you mean 'camera'"), std::string::npos) << e;
}

TEST(Scene, InvalidValuesNameTheKey) {
  EXPECT_NE(errorOf(R"({"image": {"width": 0}})").find("image.width"), std::string::npos);
  EXPECT_NE(errorOf(R"({"image": {"width": -5}})").find("image.width"), std::string::npos);
  EXPECT_NE(errorOf(R"({"image": {"width": 1.5}})").find("image.width"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"fov_y_deg": 0}})").find("camera.fov_y_deg"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"fov_y_deg": 180}})").find("camera.fov_y_deg"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"position": [0, 5, 0], "look_at": [0, 0, 0]}})").find("camera.up"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"near": 10, "far": 10}})").find("camera.near"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"near": 0}})").find("camera.near"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"position": [0, 0]}})").find("camera.position"), std::string::npos);
  EXPECT_NE(errorOf(R"({"image": {"tonemap": "filmic"}})").find("image.tonemap"), std::string::npos);
  EXPECT_NE(errorOf(R"({"image": {"background": [-1, 0, 0]}})").find("image.background"), std::string::npos);
  EXPECT_NE(errorOf(R"({"camera": {"fov_y_deg": "wide"}})").find("must be a number"), std::string::npos);
}

TEST(Scene, ValueErrorsCarryTheKeyPosition) {
  std::string e = errorOf("{\"camera\": {\n\n  \"fov_y_deg\": 200}}");
  EXPECT_NE(e.find("s.json:3:3: camera.fov_y_deg"), std::string::npos) << e;
}

TEST(Scene, DuplicateKeysAndDeepNestingAreRejected) {
  EXPECT_NE(errorOf(R"({"image": {"width": 1, "width": 2}})").find("duplicate key 'width'"), std::string::npos);
  std::string deep(100000, '[');
  std::string e = errorOf("{\"comment\": " + deep);
  EXPECT_NE(e.find("nesting deeper"), std::string::npos) << e.substr(0, 200);
}

TEST(Scene, SetOverridesAnyKey) {
  SceneDesc s = parse(R"({"image": {"width": 64}})", {"image.width=32", "camera.position=[1,2,3]", "image.tonemap=reinhard"});
  EXPECT_EQ(s.image.width, 32);
  EXPECT_EQ(s.camera.position, glm::dvec3(1, 2, 3));
  EXPECT_EQ(s.image.tonemap, Tonemap::Reinhard);
  std::string e = errorOf("{}", {"camera.fov_y_deg=500"});
  EXPECT_NE(e.find("--set camera.fov_y_deg=500"), std::string::npos) << e;
  EXPECT_NE(errorOf("{}", {"image.hieght=3"}).find("did you mean 'height'"), std::string::npos);
  EXPECT_NE(errorOf("{}", {"novalue"}).find("key.path=value"), std::string::npos);
}

TEST(Scene, VolumePathsResolveAgainstTheSceneFolder) {
  SceneDesc s = parse(R"({"volumes": [{"file": "clouds/c.vdb", "emission": [[0, [0, 0, 0]], [1, [1, 0.5, 0.25]]],
     "absorption": [[0, 0], [1, 2]], "method": "exact", "density_scale": 2}]})");
  ASSERT_EQ(s.volumes.size(), 1u);
  EXPECT_EQ(s.volumes[0].file, std::filesystem::path("/base/clouds/c.vdb"));
  EXPECT_EQ(s.volumes[0].method, VolumeMethod::Exact);
  EXPECT_FLOAT_EQ(s.volumes[0].emission.eval(0.5f).y, 0.25f);
  EXPECT_FLOAT_EQ(s.volumes[0].absorption.eval(2.0f), 2.0f);  // clamped to the last knot
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "a.vdb", "absorption": [[1, 0], [0, 1]]}]})").find("increase"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "a.vdb", "method": "fast"}]})").find("volumes.0.method"), std::string::npos);
}

// volumes[].refine: an integer 1..8, default 1.
TEST(Scene, VolumeRefine) {
  EXPECT_EQ(parse(R"({"volumes": [{"file": "c.vdb"}]})").volumes[0].refine, 1);
  EXPECT_EQ(parse(R"({"volumes": [{"file": "c.vdb", "refine": 2}]})").volumes[0].refine, 2);
  for (const char* bad : {"0", "9", "1.5", "\"2\""})
    EXPECT_NE(errorOf(std::string(R"({"volumes": [{"file": "c.vdb", "refine": )") + bad + "}]}").find("volumes.0.refine"),
              std::string::npos) << bad;
}

// volumes[].phase (docs/scene-format.md): a name or an object per type, each type's own keys, |g| <= 0.99.
TEST(Scene, CloudPhaseKeys) {
  const std::string pre = R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "phase": )", post = "}]}";
  EXPECT_TRUE(parse(pre + R"("isotropic")" + post).volumes[0].phase.isotropic());
  EXPECT_TRUE(parse(R"({"volumes": [{"file": "c.vdb", "optics": "cloud"}]})").volumes[0].phase.isotropic()) << "the default";
  const PhaseDesc hg = parse(pre + R"({"type": "henyey_greenstein", "g": 0.85})" + post).volumes[0].phase;
  EXPECT_EQ(hg.type, PhaseType::HenyeyGreenstein);
  EXPECT_DOUBLE_EQ(hg.gForward, 0.85);
  const PhaseDesc two = parse(pre + R"({"type": "two_lobe", "g_forward": 0.7, "g_back": -0.2, "weight": 0.6})" + post).volumes[0].phase;
  EXPECT_EQ(two.type, PhaseType::TwoLobe);
  EXPECT_DOUBLE_EQ(two.gBack, -0.2);
  EXPECT_DOUBLE_EQ(two.weight, 0.6);
  EXPECT_NE(errorOf(pre + R"({"type": "henyey_greenstein", "g": 1.0})" + post).find("volumes.0.phase.g"), std::string::npos);
  EXPECT_NE(errorOf(pre + R"({"type": "henyey_greenstein", "weight": 0.5})" + post).find("two_lobe"), std::string::npos);
  EXPECT_NE(errorOf(pre + R"({"type": "two_lobe", "g": 0.5})" + post).find("g_forward"), std::string::npos);
  EXPECT_NE(errorOf(pre + R"("henyey_greenstein")" + post).find("object"), std::string::npos);
  EXPECT_NE(errorOf(pre + R"({"type": "mie"})" + post).find("volumes.0.phase.type"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "phase": "isotropic"}]})").find("only applies"), std::string::npos);
}

TEST(Scene, CloudOpticsKeys) {
  SceneDesc s = parse(R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "absorption": 0.25, "albedo": [0.9, 0.8, 0.7]}]})");
  ASSERT_EQ(s.volumes.size(), 1u);
  EXPECT_EQ(s.volumes[0].optics, VolumeOptics::Cloud);
  EXPECT_DOUBLE_EQ(s.volumes[0].cloudExtinction, 0.25);
  EXPECT_FLOAT_EQ(s.volumes[0].albedo.y, 0.8f);
  SceneDesc d = parse(R"({"volumes": [{"file": "c.vdb", "optics": "cloud"}]})");
  EXPECT_DOUBLE_EQ(d.volumes[0].cloudExtinction, 0.1);
  EXPECT_EQ(d.volumes[0].albedo, glm::vec3(1.0f));
  EXPECT_EQ(parse(R"({"volumes": [{"file": "c.vdb"}]})").volumes[0].optics, VolumeOptics::Emissive);
  // Each mistake names the key.
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "emission": [[0, [1, 1, 1]]]}]})").find("volumes.0.emission"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "absorption": [[0, 0], [1, 1]]}]})").find("must be a number"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "absorption": 0}]})").find("volumes.0.absorption"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "optics": "cloud", "albedo": [1.5, 1, 1]}]})").find("[0, 1]"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "albedo": [1, 1, 1]}]})").find("only applies"), std::string::npos);
  EXPECT_NE(errorOf(R"({"volumes": [{"file": "c.vdb", "optics": "smoke"}]})").find("volumes.0.optics"), std::string::npos);
}

TEST(Scene, TransformsReadAsRowsOrComponents) {
  SceneDesc s = parse(R"({"volumes": [{"file": "a.vdb", "transform": [[1,0,0,5],[0,1,0,6],[0,0,1,7],[0,0,0,1]]},
                                       {"file": "b.vdb", "transform": {"rotate_axis": [1,0,0], "rotate_deg": -90, "translate": [0, 1, 0]}}]})");
  glm::dvec4 p = s.volumes[0].worldFromFile * glm::dvec4(0, 0, 0, 1);
  EXPECT_EQ(glm::dvec3(p), glm::dvec3(5, 6, 7));
  // Blender's Z-up: file +z becomes world +y.
  glm::dvec4 up = s.volumes[1].worldFromFile * glm::dvec4(0, 0, 1, 1);
  EXPECT_NEAR(up.x, 0.0, 1e-12);
  EXPECT_NEAR(up.y, 2.0, 1e-12);
  EXPECT_NEAR(up.z, 0.0, 1e-12);
}

TEST(Scene, SetValuesThatAreNotUtf8OrTooDeepAreErrors) {
  // Found by tests/fuzz (fuzz_scene): a bare-string value with invalid UTF-8 made nlohmann throw
  // type_error 316 while the error message was formatted.
  EXPECT_NE(errorOf("{}", {"camera.fov_y_deg=\xff"}).find("not valid UTF-8"), std::string::npos);
  std::string deep = "camera.fov_y_deg=" + std::string(100000, '[');
  std::string e = errorOf("{}", {deep});
  EXPECT_NE(e.find("camera.fov_y_deg"), std::string::npos);
  EXPECT_LT(e.size(), 400u);  // the option is quoted shortened
}

TEST(Scene, FogLayersReadEveryKeyAndNameTheirErrors) {
  const std::string terrain = R"("terrain": {"procedural": {}, "lod": {"res": 8000}})";
  SceneDesc s = parse("{" + terrain + R"(, "fog": {"thickness_map": "g.pgm", "layers": [
      {"name": "sky", "base": {"height_map": "maps/b.pgm", "height_scale": 38.25}, "thickness_map": "t.pgm",
       "thickness_scale": 102, "displace": 150, "emission": [0.00175, 0.002125, 0.0025], "absorption": 0.5,
       "method": "mip", "lod": {"res_factor": 0.125}},
      {"procedural": {"seed": 7}}]}})");
  ASSERT_TRUE(s.fog.hasGround());
  EXPECT_EQ(s.fog.thicknessMap, std::filesystem::path("/base/g.pgm"));
  ASSERT_EQ(s.fog.layers.size(), 2u);
  const FogLayerDesc& sky = s.fog.layers[0];
  EXPECT_EQ(sky.name, "sky");
  EXPECT_FALSE(sky.baseIsTerrain);
  EXPECT_EQ(sky.baseHeightMap, std::filesystem::path("/base/maps/b.pgm"));
  EXPECT_DOUBLE_EQ(sky.baseHeightScale, 38.25);
  EXPECT_EQ(sky.thicknessMap, std::filesystem::path("/base/t.pgm"));
  EXPECT_DOUBLE_EQ(sky.thicknessScale, 102.0);
  EXPECT_DOUBLE_EQ(sky.displaceMetres, 150.0);
  EXPECT_FLOAT_EQ(sky.emission.y, 0.002125f);
  EXPECT_FLOAT_EQ(sky.absorption, 0.5f);
  EXPECT_EQ(sky.method, FogMethod::Mip);
  EXPECT_DOUBLE_EQ(sky.lodResFactor, 0.125);
  // Defaults: the base is the terrain, the ground fog's defaults, the terrain's res, a name by index.
  const FogLayerDesc& d = s.fog.layers[1];
  EXPECT_EQ(d.name, "layer 1");
  EXPECT_TRUE(d.baseIsTerrain);
  EXPECT_TRUE(d.procedural);
  EXPECT_EQ(d.seed, 7u);
  EXPECT_DOUBLE_EQ(d.thicknessScale, 38.25);
  EXPECT_DOUBLE_EQ(d.displaceMetres, 0.0);
  EXPECT_EQ(d.emission, glm::vec3(0.0075f, 0.0075f, 0.01f));
  EXPECT_EQ(d.method, FogMethod::Pcp);
  EXPECT_DOUBLE_EQ(d.lodResFactor, 1.0);
  EXPECT_TRUE(parse("{" + terrain + R"(, "fog": {"thickness_map": "g.pgm", "layers": [{"base": "terrain", "thickness_map": "t.pgm"}]}})")
                  .fog.layers[0].baseIsTerrain);
  for (auto [name, method] : {std::pair{"pcp_prisms", FogMethod::PcpPrisms}, std::pair{"pcp_multipass", FogMethod::PcpMultipass},
                              std::pair{"preintegrated", FogMethod::Preintegrated}})
    EXPECT_EQ(parse("{" + terrain + R"(, "fog": {"thickness_map": "g.pgm", "method": ")" + name + R"("}})").fog.method, method);
  // A fog of layers only has no ground fog; --set drops the layers.
  SceneDesc only = parse("{" + terrain + R"(, "fog": {"layers": [{"thickness_map": "t.pgm"}]}})");
  EXPECT_TRUE(only.fog.enabled);
  EXPECT_FALSE(only.fog.hasGround());
  EXPECT_EQ(only.fog.layers.size(), 1u);
  SceneDesc dropped = parse("{" + terrain + R"(, "fog": {"thickness_map": "g.pgm", "layers": [{"thickness_map": "t.pgm"}]}})",
                            {"fog.layers=[]"});
  EXPECT_TRUE(dropped.fog.hasGround());
  EXPECT_TRUE(dropped.fog.layers.empty());

  // Each mistake names the key (and its position).
  auto fogError = [&](const std::string& fog) { return errorOf("{" + terrain + ", \"fog\": " + fog + "}"); };
  struct Case {
    std::string fog, mustContain;
  } cases[] = {
      {R"({"thickness_map": "g.pgm", "layers": {}})", "fog.layers: must be an array"},
      {R"({"layers": [3]})", "'fog.layers.0' must be an object"},
      {R"({"layers": [{}]})", "'fog.layers.0' needs exactly one of \"thickness_map\" and \"procedural\""},
      {R"({"layers": [{"thickness_map": "t.pgm", "procedural": {}}]})", "exactly one of"},
      {R"({"layers": [{"thickness_map": "t.pgm", "base": "sky"}]})", "fog.layers.0.base: must be \"terrain\""},
      {R"({"layers": [{"thickness_map": "t.pgm", "base": {"height_scale": 3}}]})", "'fog.layers.0.base' needs a \"height_map\""},
      {R"({"layers": [{"thickness_map": "t.pgm", "base": {"height_map": "b.pgm", "height_scale": -1}}]})",
       "fog.layers.0.base.height_scale"},
      {R"({"layers": [{"thickness_map": "t.pgm", "base": {"height_map": "b.pgm", "textrue": "x.ppm"}}]})", "unknown key 'textrue'"},
      {R"({"layers": [{"thickness_map": "t.pgm", "lod": {"res_factor": 0}}]})", "fog.layers.0.lod.res_factor"},
      {R"({"layers": [{"thickness_map": "t.pgm", "lod": {"res": 10}}]})", "did you mean 'res_factor'"},
      {R"({"layers": [{"thickness_map": "t.pgm", "method": "pcpp"}]})", "fog.layers.0.method"},
      {R"({"layers": [{"thickness_map": "t.pgm", "emission": [-1, 0, 0]}]})", "fog.layers.0.emission"},
      {R"({"layers": [{"thickness_map": "t.pgm", "thickness_scale": -2}]})", "fog.layers.0.thickness_scale"},
      {R"({"layers": [{"thickness_map": "t.pgm", "name": 5}]})", "fog.layers.0.name: must be a string"},
      {R"({"layers": [{"thickness_map": "t.pgm", "texture": "x.ppm"}]})", "unknown key 'texture' in 'fog.layers.0'"},
      {R"({"layers": [{"thickness_map": "t.pgm"}], "displace": 3})", "fog.displace: applies to the ground fog"},
      {R"({"emission": [1, 1, 1]})", "'fog' needs exactly one of \"thickness_map\" and \"procedural\" (or only \"layers\")"},
      {R"({"thickness_map": "g.pgm", "base": "terrain"})", "unknown key 'base' in 'fog'"},
  };
  for (const Case& c : cases) {
    std::string e = fogError(c.fog);
    EXPECT_NE(e.find(c.mustContain), std::string::npos) << c.fog << "\n" << e;
  }
  EXPECT_NE(fogError("{\"layers\": [{\"thickness_map\": \"t.pgm\",\n \"displace\": \"up\"}]}").find("s.json:2:2: fog.layers.0.displace"),
            std::string::npos);
  // Layers lie over the terrain, as the ground fog does.
  EXPECT_NE(errorOf(R"({"fog": {"layers": [{"thickness_map": "t.pgm"}]}})").find("needs a \"terrain\""), std::string::npos);
}

TEST(Scene, HazeKeysDefaultsAndErrors) {
  const std::string terrain = R"("terrain": {"procedural": {}})";
  SceneDesc d = parse("{" + terrain + R"(, "haze": {}})");
  EXPECT_TRUE(d.haze.enabled);
  EXPECT_DOUBLE_EQ(d.haze.density, 1.0);
  EXPECT_DOUBLE_EQ(d.haze.scaleHeightMetres, 8000.0);
  EXPECT_EQ(d.haze.rayleigh, glm::dvec3(5.802e-6, 13.558e-6, 33.1e-6));
  EXPECT_DOUBLE_EQ(d.haze.seaLevelMetres, 0.0);
  EXPECT_FALSE(parse("{" + terrain + "}").haze.enabled);
  SceneDesc s = parse("{" + terrain + R"(, "haze": {"density": 20, "scale_height": 1200, "rayleigh": [1e-5, 2e-5, 4e-5], "sea_level": -50}})");
  EXPECT_DOUBLE_EQ(s.haze.density, 20.0);
  EXPECT_DOUBLE_EQ(s.haze.scaleHeightMetres, 1200.0);
  EXPECT_DOUBLE_EQ(s.haze.rayleigh.z, 4e-5);
  EXPECT_DOUBLE_EQ(s.haze.seaLevelMetres, -50.0);
  auto hazeError = [&](const std::string& haze) { return errorOf("{" + terrain + ", \"haze\": " + haze + "}"); };
  EXPECT_NE(hazeError(R"({"density": -1})").find("haze.density"), std::string::npos);
  EXPECT_NE(hazeError(R"({"scale_height": 0})").find("haze.scale_height"), std::string::npos);
  EXPECT_NE(hazeError(R"({"rayleigh": [1e-5, -1, 0]})").find("haze.rayleigh: components must be in [0, 1]"), std::string::npos);
  EXPECT_NE(hazeError(R"({"rayleigh": [1e-5, 0]})").find("haze.rayleigh"), std::string::npos);
  EXPECT_NE(hazeError(R"({"sea_level": "low"})").find("haze.sea_level: must be a number"), std::string::npos);
  EXPECT_NE(hazeError(R"({"scale_hieght": 10})").find("did you mean 'scale_height'"), std::string::npos);
  // Haze needs no terrain: it lies in front of volumes and the ground plane too.
  EXPECT_TRUE(parse(R"({"haze": {}})").haze.enabled);
}

TEST(Scene, QualitySpeedAccuracyKeys) {
  SceneDesc d = parse("{}");
  EXPECT_EQ(d.quality.preintPrecision, PreintPrecision::Float);
  EXPECT_EQ(d.quality.preintLAxis, PreintLAxis::Log1p);
  EXPECT_EQ(d.quality.sortKey, SortKey::Exact);
  SceneDesc s = parse(R"({"quality": {"preint_precision": "half", "preint_l_axis": "linear", "sort_key": "centroid"}})");
  EXPECT_EQ(s.quality.preintPrecision, PreintPrecision::Half);
  EXPECT_EQ(s.quality.preintLAxis, PreintLAxis::Linear);
  EXPECT_EQ(s.quality.sortKey, SortKey::Centroid);
  EXPECT_EQ(parse("{}", {"quality.sort_key=centroid"}).quality.sortKey, SortKey::Centroid);
  EXPECT_NE(errorOf(R"({"quality": {"preint_precision": "double"}})").find("quality.preint_precision: must be \"float\" or \"half\""),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"quality": {"preint_l_axis": "log"}})").find("quality.preint_l_axis"), std::string::npos);
  EXPECT_NE(errorOf(R"({"quality": {"sort_key": 1}})").find("quality.sort_key"), std::string::npos);
  EXPECT_NE(errorOf(R"({"quality": {"sort_kee": "exact"}})").find("did you mean 'sort_key'"), std::string::npos);
  // quality.walks: 0 (the octaves) by default, paths a lattice point otherwise.
  EXPECT_EQ(d.quality.walks, 0);
  EXPECT_EQ(parse(R"({"quality": {"walks": 256}})").quality.walks, 256);
  EXPECT_NE(errorOf(R"({"quality": {"walks": -1}})").find("quality.walks"), std::string::npos);
  EXPECT_NE(errorOf(R"({"quality": {"walks": 1.5}})").find("quality.walks"), std::string::npos);
  // quality.walk_device: where they run, the GPU by default.
  EXPECT_EQ(d.quality.walkDevice, WalkDevice::Gpu);
  EXPECT_EQ(parse(R"({"quality": {"walk_device": "cpu"}})").quality.walkDevice, WalkDevice::Cpu);
  EXPECT_NE(errorOf(R"({"quality": {"walk_device": "tpu"}})").find("quality.walk_device"), std::string::npos);
  // quality.brick_step: 0 (the exact walk) by default, cells between samples otherwise, not below 1/8.
  EXPECT_EQ(d.quality.brickStep, 0.0);
  EXPECT_EQ(parse(R"({"quality": {"brick_step": 1.5}})").quality.brickStep, 1.5);
  EXPECT_NE(errorOf(R"({"quality": {"brick_step": 0.05}})").find("quality.brick_step: must be 0 (the exact walk) or at least 0.125"),
            std::string::npos);
  EXPECT_NE(errorOf(R"({"quality": {"brick_step": 65}})").find("quality.brick_step"), std::string::npos);
}

// Step 9: ill-conditioned transforms are rejected at load, naming the key; the accepted range is
// scale factors (singular values) in [1e-6, 1e6], the largest at most 1e6 times the smallest, and a
// translation within 1e9 m.
TEST(Scene, IllConditionedTransformsAreRejectedNamingTheKey) {
  auto transformError = [](const std::string& t) {
    return errorOf(R"({"volumes": [{"file": "a.vdb", "transform": )" + t + "}]}");
  };
  for (const char* bad : {R"({"scale": 1e300})", R"({"scale": 1e30})", R"({"scale": 1e-300})", R"({"scale": [1, 1, 1e-7]})",
                          R"({"scale": [1e5, 1e5, 1e-2]})", R"({"translate": [1e10, 0, 0]})",
                          "[[1e200,0,0,0],[0,1e200,0,0],[0,0,1e-300,0],[0,0,0,1]]",
                          "[[1,0,0,0],[0,1,0,0],[0,0,1e-7,0],[0,0,0,1]]", "[[1,1,0,0],[1,1,0,0],[0,0,1,0],[0,0,0,1]]",
                          "[[1,0,0,2e9],[0,1,0,0],[0,0,1,0],[0,0,0,1]]"}) {
    std::string e = transformError(bad);
    EXPECT_NE(e.find("volumes.0.transform"), std::string::npos) << bad << ": " << e;
  }
  // Inside the range: the shipped scenes' transforms, the extremes, and a rotated anisotropic matrix.
  for (const char* good : {R"({"scale": 400, "rotate_axis": [1, 0, 0], "rotate_deg": -90})", R"({"scale": 1e-6})",
                           R"({"scale": 1e6})", R"({"scale": [1, 1, -1]})", R"({"translate": [1e9, -1e9, 0]})",
                           "[[0,-2,0,5],[3,0,0,6],[0,0,1,7],[0,0,0,1]]"})
    EXPECT_EQ(transformError(good), "") << good;
}

// The scale factors are the singular values: a rotation times scale (2, 3, 5) gives 2, 3, 5 (to 1e-12
// relative: Jacobi's rounding on a 3x3).
TEST(Scene, ScaleFactorsAreTheSingularValues) {
  glm::dmat4 m = glm::dmat4(1.0);
  const double c = std::cos(0.7), s = std::sin(0.7);
  glm::dmat4 rot(1.0);
  rot[0][0] = c, rot[0][1] = s, rot[1][0] = -s, rot[1][1] = c;  // about z
  glm::dmat4 rot2(1.0);
  rot2[1][1] = c, rot2[1][2] = s, rot2[2][1] = -s, rot2[2][2] = c;  // about x
  glm::dmat4 scale(1.0);
  scale[0][0] = 5, scale[1][1] = 2, scale[2][2] = 3;
  m = rot * scale * rot2;
  glm::dvec3 sv = scaleFactors(m);
  EXPECT_NEAR(sv.x, 2.0, 2e-12);
  EXPECT_NEAR(sv.y, 3.0, 3e-12);
  EXPECT_NEAR(sv.z, 5.0, 5e-12);
  EXPECT_EQ(scaleFactors(glm::dmat4(0.0)), glm::dvec3(0.0));
}

// Values whose range makes the float GPU path overflow are bounded at load, naming the key and range.
TEST(Scene, ValuesBeyondTheFloatPathAreRejectedNamingKeyAndRange) {
  struct Case {
    const char* scene;
    const char* mustContain;
  } cases[] = {
      {R"({"camera": {"position": [1e300, 0, 0], "look_at": [0, 0, 0]}})", "camera.position: coordinates must be in [-1e+09, 1e+09]"},
      {R"({"camera": {"position": [1.7e308, 0, 0]}})", "camera.position"},
      {R"({"camera": {"look_at": [0, 0, -2e9]}})", "camera.look_at"},
      {R"({"camera": {"far": 1e9}})", "camera.far: must be in (0, 10000000]"},
      {R"({"camera": {"far": 1e12}})", "camera.far"},
      {R"({"image": {"background": [1e31, 0, 0]}})", "image.background: components must be in [0, 1e+09]"},
      {R"({"sky": {"zenith": [0, 2e9, 0]}})", "sky.zenith"},
      {R"({"terrain": {"procedural": {}, "size": [1e300, 10]}})", "terrain.size: both extents must be in (0, 1e+07]"},
      {R"({"volumes": [{"file": "a.vdb", "emission": [[0, [0, 0, 0]], [1, [1e20, 0, 0]]]}]})",
       "volumes.0.emission: values must be in [0, 1e+09]"},
      // knot positions beyond float (1e39 was +Inf: the reference aborted, the GPU drew nothing) and
      // pairs whose difference overflows it (-3e38 and 3e38: the GPU's interpolation lost the knots)
      {R"({"volumes": [{"file": "a.vdb", "emission": [[0, [0, 0, 0]], [1e39, [1, 1, 1]]]}]})",
       "volumes.0.emission: knot positions must be in [-1e+38, 1e+38], got 1e+39"},
      {R"({"volumes": [{"file": "a.vdb", "absorption": [[-3e38, 0], [3e38, 1]]}]})",
       "volumes.0.absorption: knot positions must be in [-1e+38, 1e+38], got -3e+38"},
  };
  for (const Case& c : cases) {
    std::string e = errorOf(c.scene);
    EXPECT_NE(e.find(c.mustContain), std::string::npos) << c.scene << ": " << e;
  }
  EXPECT_EQ(errorOf(R"({"camera": {"far": 1e7}, "image": {"background": [1e9, 0, 0]}})"), "");
  EXPECT_EQ(errorOf(R"({"volumes": [{"file": "a.vdb", "absorption": [[-1e38, 0], [1e38, 1e9]]}]})"), "");
}

// Messages that used to blame the wrong thing: a --set that creates keys names the option, not the
// scene file; a NUL in a file name is an error, not the prefix silently opened.
TEST(Scene, MessagesBlameWhatIsWrong) {
  std::string e = errorOf("{}", {"a.b.c.d=1"});
  EXPECT_EQ(e.find("--set a.b.c.d=1: unknown key 'a'"), 0u) << e;
  e = errorOf(std::string(R"({"volumes": [{"file": "a.vdb\u0000.txt"}]})"));
  EXPECT_NE(e.find("volumes.0.file: must not contain a NUL character"), std::string::npos) << e;
  e = errorOf(std::string(R"({"terrain": {"height_map": "m\u0000.pgm"}})"));
  EXPECT_NE(e.find("terrain.height_map: must not contain a NUL"), std::string::npos) << e;
}

// Series of different lengths: the scene has the longest one's steps, numbered by its frames (the
// first series being shorter used to number steps 2 and 3 alike, writing step 3 over step 2).
TEST(Scene, SeriesStepsAreNumberedByTheLongestSeries) {
  SceneDesc s = parse(R"({"volumes": [{"file": "a{frame}.pvm", "series": {"first": 1, "last": 2}},
                                      {"file": "b{frame}.pvm", "series": {"first": 10, "last": 12}}]})");
  ASSERT_EQ(seriesSteps(s), 3);
  EXPECT_EQ(seriesFrame(s, 0), 10);
  EXPECT_EQ(seriesFrame(s, 2), 12);
  EXPECT_EQ(sceneAtStep(s, 2).volumes[0].file.filename(), "a2.pvm");  // the shorter holds its last file
  EXPECT_EQ(sceneAtStep(s, 2).volumes[1].file.filename(), "b12.pvm");
}

// Step 9 (issue 14 item 7): a {frame} field is at most 64 characters wide and a name at most 4096
// (`{frame:>1000000000}` built a gigabyte string and message); the messages stay short.
TEST(Scene, FramePatternsAreBounded) {
  EXPECT_EQ(formatFrame("t{frame:02}.pvm", 7, "-o"), "t07.pvm");
  EXPECT_EQ(formatFrame("t{frame:>64}", 7, "-o").size(), 65u);
  EXPECT_EQ(formatFrame("{{frame}}{frame}", 3, "-o"), "{frame}3");
  for (const std::string& p : {std::string("x{frame:>1000000000}.pvm"), std::string("x{frame:65}"), std::string("x{frame:.99}"),
                               std::string("x{frame:0100}"), "x" + std::string(5000, 'y') + "{frame}"}) {
    std::string msg;
    try {
      formatFrame(p, 1, "-o");
    } catch (const UserError& e) {
      msg = e.what();
    }
    EXPECT_EQ(msg.rfind("-o: ", 0), 0u) << p.substr(0, 40) << ": " << msg;
    EXPECT_LT(msg.size(), 300u) << msg;
  }
  const std::string msg = errorOf(R"({"volumes": [{"file": "x{frame:>1000000000}.pvm", "series": {"first": 1, "last": 2}}]})");
  EXPECT_NE(msg.find("volumes.0.file: {frame} pattern '/base/x{frame:>1000000000}.pvm': a field width or precision of at most 64"),
            std::string::npos) << msg;
}

// Step 9 (issue 14 item 6): loadScene refuses what is not a regular file (a link to /dev/zero never
// ends) and files beyond kMaxSceneFileBytes, before reading them.
TEST(Scene, SceneFilesMustBeRegularAndBounded) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("nebel-scene-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::filesystem::create_symlink("/dev/zero", dir / "zero.json");
  {
    std::ofstream big(dir / "big.json");
    big << "{\"comment\": \"" << std::string(kMaxSceneFileBytes, ' ') << "\"}";
    std::ofstream(dir / "ok.json") << "{\"comment\": \"" << std::string(kMaxSceneFileBytes - 20, ' ') << "\"}";
  }
  auto messageOf = [](const std::filesystem::path& p) {
    try {
      loadScene(p);
    } catch (const UserError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(messageOf(dir / "zero.json").find("zero.json: not a regular file"), std::string::npos);
  EXPECT_NE(messageOf(dir).find("is a directory, not a scene file"), std::string::npos);
  EXPECT_NE(messageOf(dir / "big.json").find("big.json: scene file larger than 16 MiB"), std::string::npos);
  EXPECT_NE(messageOf(dir / "missing.json").find("missing.json: cannot open scene file: no such file"), std::string::npos);
  EXPECT_EQ(messageOf(dir / "ok.json"), "");  // at the cap: read
  std::filesystem::remove_all(dir);
}
