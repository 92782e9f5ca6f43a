// The terrain's shadow (step 12, terrain/sun_horizon.h) in the image: a step of 20 m in a flat terrain
// under a sun 30 degrees high casts a shadow 20 / tan(30) = 34.6 m long on the low ground, against the
// closed form (the ground there lit by the ambient alone, beyond it by the sun too) and against the CPU
// reference, which casts a ray to the sun from every hit.
#include "gpu_test.h"

#include "core/camera.h"
#include "optics/reference.h"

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
