// PCP ground fog against its closed form: a uniform layer over flat ground adds emission x (the path
// length inside the layer) to every pixel, seen from above the layer and from inside it, and fog
// behind an opaque hill is hidden.
#include "gpu_test.h"

#include "core/camera.h"

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

void writePgm(const fs::path& p, int n, int value) {
  std::ofstream out(p, std::ios::binary);
  out << "P5\n" << n << " " << n << "\n255\n";
  for (int i = 0; i < n * n; ++i) out.put(char(value));
}

class Fog : public test::GpuTest {
 protected:
  void SetUp() override {
    test::GpuTest::SetUp();
    dir = fs::temp_directory_path() / ("nebel-fog-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    writePgm(dir / "flat.pgm", 17, 0);
    writePgm(dir / "fog.pgm", 17, 255);
  }
  void TearDown() override {
    fs::remove_all(dir);
    test::GpuTest::TearDown();
  }

  // Flat terrain y = 0 over 20 km, a uniform 10 m fog layer (thickness_scale 10), camera looking down
  // 35 degrees so every pixel's ray meets the ground inside the terrain.
  SceneDesc scene(double eyeHeight, bool fog, FogMethod method = FogMethod::Pcp) {
    SceneDesc s;
    s.image.width = 64;
    s.image.height = 48;
    s.camera.position = {0.0, eyeHeight, 0.0};
    s.camera.lookAt = {0.0, eyeHeight - std::tan(35.0 * M_PI / 180.0), -1.0};
    s.camera.fovYDeg = 40.0;
    s.camera.nearMetres = 0.05;
    s.camera.farMetres = 50000.0;
    s.terrain.enabled = true;
    s.terrain.heightMap = dir / "flat.pgm";
    s.terrain.sizeMetres = {20000.0, 20000.0};
    s.terrain.heightScale = 100.0;
    s.fog.enabled = fog;
    s.fog.thicknessMap = dir / "fog.pgm";
    s.fog.thicknessScale = 10.0;
    s.fog.emission = {0.01f, 0.02f, 0.03f};
    s.fog.method = method;
    return s;
  }

  // Renders with and without fog; checks that the difference is emission x path length in the layer.
  void expectClosedForm(double eyeHeight, FogMethod method = FogMethod::Pcp) {
    SceneDesc with = scene(eyeHeight, true, method), without = scene(eyeHeight, false);
    FrameStats stats;
    ImageRGBA a = test::renderGpu(*ctx, with, &stats);
    ImageRGBA b = test::renderGpu(*ctx, without);
    EXPECT_GT(stats.prisms, 0u);
    Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
    double maxRel = 0.0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        glm::dvec3 ray = cam.rayDirection(x + 0.5, y + 0.5);
        glm::dvec3 d = glm::normalize(ray);
        ASSERT_LT(d.y, 0.0);
        // The layer lies between y = 0 and y = 10; rays start at the near plane (planar depth `near`,
        // at distance near x |ray| along the ray), which matters only with the eye inside the layer.
        double length = std::min(eyeHeight, 10.0) / -d.y;
        if (eyeHeight < 10.0) length -= with.camera.nearMetres * glm::length(ray);
        for (int c = 0; c < 3; ++c) {
          double want = with.fog.emission[c] * length;
          double got = double(a.at(x, y)[c]) - double(b.at(x, y)[c]);
          ASSERT_TRUE(std::isfinite(got));
          maxRel = std::max(maxRel, std::abs(got - want) / want);
        }
      }
    // Float: the plane intersections and the subtraction of two radiances of ~1 lose ~1e-6 relative.
    EXPECT_LT(maxRel, 1e-3) << "eye height " << eyeHeight;
    std::printf("fog eye %.1f m: max relative error %.2e, %llu prisms\n", eyeHeight, maxRel, (unsigned long long)stats.prisms);
  }
  fs::path dir;
};

}  // namespace

TEST_F(Fog, UniformLayerSeenFromAbove) { expectClosedForm(50.0); }

TEST_F(Fog, UniformLayerSeenFromInside) { expectClosedForm(4.0); }

// The seed's multipass scheme in float (signed depths, then colour) gives the same closed form;
// from inside the layer the near plane clips the entries, which the count of signs corrects.
TEST_F(Fog, MultipassSeenFromAbove) { expectClosedForm(50.0, FogMethod::PcpMultipass); }

TEST_F(Fog, MultipassSeenFromInside) { expectClosedForm(4.0, FogMethod::PcpMultipass); }

// MIP: every pixel that sees the 10 m layer shows max(behind, emission x 10) per channel.
TEST_F(Fog, MaximumIntensityOfAUniformLayer) {
  SceneDesc s = scene(50.0, true, FogMethod::Mip);
  ImageRGBA a = test::renderGpu(*ctx, s);
  ImageRGBA b = test::renderGpu(*ctx, scene(50.0, false));
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(a.at(x, y)[c], std::max(b.at(x, y)[c], s.fog.emission[c] * 10.0f), 1e-5) << x << "," << y;
}

TEST_F(Fog, FogBehindAGroundPlaneAboveItIsHidden) {
  SceneDesc s = scene(50.0, true);
  s.ground.enabled = true;  // an opaque plane at y = 20 hides the fog layer below it entirely
  s.ground.heightMetres = 20.0;
  ImageRGBA a = test::renderGpu(*ctx, s);
  s.fog.enabled = false;
  ImageRGBA b = test::renderGpu(*ctx, s);
  for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_EQ(a.pixels[i], b.pixels[i]);
}
