// The terrain's shadow (step 12, terrain/sun_horizon.h) in the image: a step of 20 m in a flat terrain
// under a sun 30 degrees high casts a shadow 20 / tan(30) = 34.6 m long on the low ground, against the
// closed form (the ground there lit by the ambient alone, beyond it by the sun too) and against the CPU
// reference, which casts a ray to the sun from every hit.
#include "gpu_test.h"

#include "volume_scenes.h"

#include "core/camera.h"
#include "optics/lighting.h"
#include "optics/reference.h"
#include "render/renderer.h"
#include "render/volume_renderer.h"
#include "terrain/sun_horizon.h"
#include "terrain/terrain_data.h"

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

class TerrainShadow : public test::GpuTest {
 protected:
  void SetUp() override {
    test::GpuTest::SetUp();
    dir = fs::temp_directory_path() / ("nebel_terrain_shadow_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream f(dir / "step.pgm", std::ios::binary);
    f << "P5\n65 65\n255\n";
    for (int j = 0; j < 65; ++j)
      for (int i = 0; i < 65; ++i) f.put(char(i >= 32 ? 255 : 0));  // x >= 0: 20 m up
  }
  void TearDown() override { fs::remove_all(dir); }

  SceneDesc scene() const {
    SceneDesc s;
    s.image.width = 64;
    s.image.height = 48;
    s.camera.position = {-40.0, 160.0, 0.0};
    s.camera.lookAt = {-40.0, 0.0, -1.0};
    s.camera.fovYDeg = 40.0;
    s.camera.nearMetres = 1.0;
    s.camera.farMetres = 5000.0;
    s.terrain.enabled = true;
    s.terrain.heightMap = dir / "step.pgm";
    s.terrain.sizeMetres = {640.0, 640.0};
    s.terrain.heightScale = 20.0;
    s.terrain.lodRes = 1e9;  // the full-resolution grid in view: the step one cell wide, as the closed form has it
    s.sun.enabled = true;
    s.sun.direction = glm::vec3(float(std::cos(M_PI / 6.0)), 0.5f, 0.0f);  // 30 degrees high, towards +x
    s.sun.intensity = 2.0f;
    s.ambient = {0.2f, 0.2f, 0.2f};
    return s;
  }
  fs::path dir;
};

}  // namespace

TEST_F(TerrainShadow, AStepShadowsTheGroundHOverTanEFromItsEdge) {
  const SceneDesc s = scene();
  const ImageRGBA got = test::renderGpu(*ctx, s);
  SceneDesc off = s;
  off.terrain.shadows = false;
  const ImageRGBA unshadowed = test::renderGpu(*ctx, off);
  // Closed form on the low ground (y = 0, x < -10): albedo x ambient inside the shadow (x > -34.6),
  // albedo x (ambient + sun x sin 30) beyond it; a pixel of margin (2.4 m here) on either side, and
  // nothing nearer the step than x = -22: the grid point at its foot (x = -10) has a vertex normal
  // tilted towards the step's face (smooth shading), which the cell [-20, -10] interpolates.
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  const glm::dvec3 albedo(s.terrain.albedo), ambient(s.ambient);
  const double sun = s.sun.intensity * 0.5, length = 20.0 / std::tan(M_PI / 6.0);
  size_t inShadow = 0, lit = 0;
  double worst = 0.0;
  for (int y = 0; y < s.image.height; ++y)
    for (int x = 0; x < s.image.width; ++x) {
      const glm::dvec3 d = cam.rayDirection(x + 0.5, y + 0.5);
      const glm::dvec3 p = cam.eye + (-cam.eye.y / d.y) * d;
      double want = -1.0;
      if (p.x > -length + 2.5 && p.x < -22.0) want = albedo.r * ambient.r, ++inShadow;
      if (p.x < -length - 2.5) want = albedo.r * (ambient.r + sun), ++lit;
      if (want < 0.0) continue;
      worst = std::max(worst, std::abs(got.at(x, y)[0] - want));
      if (p.x > -length + 2.5) EXPECT_GT(unshadowed.at(x, y)[0], want + 0.3) << "no shadow without terrain.shadows";
    }
  EXPECT_GT(inShadow, 100u);
  EXPECT_GT(lit, 200u);
  EXPECT_LT(worst, 1e-4) << "the closed form of the shadow (float shading)";
  // Against the CPU reference (full-resolution terrain, a ray to the sun per hit): equal but at the
  // shadow's end (the GPU's grid horizon crosses the surface there to rounding, the pixel centres of the
  // rasterised mesh and of the reference's rays may fall either side) and the step's own faces.
  const ImageRGBA ref = renderReference(s, {});
  const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
  EXPECT_LE(e.pixelsOver, size_t(2 * s.image.height)) << "max " << e.maxAbs;
  std::printf("terrain shadow: %zu px in it, %zu lit; closed form max %.2e; reference: max %.2e, rms %.2e, %zu px over 2/255\n",
              inShadow, lit, worst, e.maxAbs, e.rms, e.pixelsOver);
}

// A cloud behind the step, partly in its shadow: its vertices below the ray grazing the step's edge
// (y < 20 - |x| tan 30, the shadow's top) have no sun terms, the sky's only (their g is the g of the
// same cloud without a sun), those above keep them (their g is the g without the terrain); the GPU's
// radiance pass gives every vertex what the CPU twin gives (the same visibility per vertex: measured
// 1.2e-6), and the image matches the CPU reference.
TEST_F(TerrainShadow, ACloudInTheStepsShadowLosesItsSunBelowTheShadowsTop) {
  SceneDesc s = scene();
  s.camera.position = {-80.0, 30.0, 40.0};
  s.camera.lookAt = {-22.0, 8.0, 0.0};
  s.sky.enabled = true;
  const double voxel = 1.0;
  const glm::dvec3 lo(-30.0, 1.0, -6.0);
  const LatticeMesh mesh = test::boxMesh({16, 12, 12}, voxel, [](int, int, int) { return 1.0f; }, lo);
  VolumeDesc v;
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = 0.15;
  v.albedo = glm::vec3(0.9f);
  s.volumes.push_back(v);
  const TerrainData data = loadTerrain(s);
  const SunHorizon horizon = sunHorizon(*data.lod, glm::dvec3(s.sun.direction));
  LightingParams lit = cloudLighting(s, v), dark = lit;
  lit.terrainShadow = &horizon;
  dark.sunRadiance = glm::vec3(0.0f);
  const std::vector<glm::vec3> gShadow = computeVertexRadiance(mesh, lit), gFree = computeVertexRadiance(mesh, cloudLighting(s, v)),
                               gSky = computeVertexRadiance(mesh, dark);
  size_t below = 0, above = 0;
  for (size_t k = 0; k < mesh.values.size(); ++k) {
    const glm::dvec3 p = glm::dvec3(mesh.worldFromLattice * glm::dvec4(glm::dvec3(mesh.vertexLattice[k]), 1.0));
    const double top = 20.0 + p.x * std::tan(M_PI / 6.0);  // the shadow's top above x < 0
    if (std::abs(p.y - top) < 0.6) continue;                // a grid cell's interpolation either side
    const bool shadowed = p.y < top;
    (shadowed ? below : above)++;
    const glm::vec3 want = shadowed ? gSky[k] : gFree[k];
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(gShadow[k][c], want[c], 1e-6 * (1.0 + want[c])) << k << (shadowed ? " shadowed" : " lit");
  }
  EXPECT_GT(below, 100u);
  EXPECT_GT(above, 100u);
  // The GPU: its g per vertex within the twins' usual 1e-3 of the CPU's, and the image against the
  // reference.
  std::vector<LatticeMesh> meshes{mesh};
  Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
  FrameStats stats;
  r.renderFrame(s.camera, stats);
  const std::vector<glm::vec4> rad = r.volume(0).readRadiance();
  ASSERT_EQ(rad.size(), mesh.values.size());  // the default primitive lights the mesh's vertices
  double worst = 0.0;
  for (size_t k = 0; k < rad.size(); ++k)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(double(rad[k][c]) - gShadow[k][c]) / (1e-3 + gShadow[k][c]));
  EXPECT_LT(worst, 1e-3) << "GPU g against the CPU twin";
  const ImageRGBA got = r.readback();
  const ImageRGBA ref = renderReference(s, meshes);
  const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
  // Over the default budget only where the ground's shadow edge falls between the reference's rays
  // and the GPU's grid horizon (measured: 2 pixels, at its far end), and at the edge of the cloud's own
  // shadow on the ground (its sun-space map's columns against the reference's exact rays: 4 pixels),
  // not on the cloud.
  EXPECT_LE(e.pixelsOver, 8u) << "max " << e.maxAbs;
  EXPECT_LT(e.rms, 1e-3);
  if (HasFailure()) test::writeDiff("cloud-in-terrain-shadow", got, ref);
  SceneDesc off = s;
  off.terrain.shadows = false;
  const ImageDiff shadowSeen = compareImages(test::renderGpu(*ctx, off, nullptr, meshes), got, 0.05);
  EXPECT_GT(shadowSeen.pixelsOver, 20u) << "the cloud's shadowed part";
  std::printf("cloud in the terrain's shadow: %zu vertices below its top, %zu above; GPU g within %.2e; image max %.2e, rms %.2e; %zu px change without the shadow\n",
              below, above, worst, e.maxAbs, e.rms, shadowSeen.pixelsOver);
}
