// Pixel test of the opaque pass: the lit ground plane under a sky gradient, against the same shading
// evaluated exactly on the CPU along every pixel's centre ray.
#include "gpu_test.h"

#include "core/camera.h"
#include "optics/shading.h"

using namespace nebel;

namespace {

SceneDesc groundScene() {
  SceneDesc s;
  s.image.width = 64;
  s.image.height = 48;
  s.camera.position = {3.0, 2.0, 9.0};
  s.camera.lookAt = {0.0, 0.0, 0.0};
  s.camera.fovYDeg = 50.0;
  s.camera.nearMetres = 0.1;
  s.camera.farMetres = 200.0;
  s.sky.enabled = true;
  s.ground.enabled = true;
  s.ground.albedo = {0.6f, 0.5f, 0.4f};
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, 0.2f));
  s.sun.intensity = 2.0f;
  s.ambient = {0.2f, 0.25f, 0.3f};
  return s;
}

// The exact image: per pixel centre, the ground if the ray meets it within [near, far], else the sky.
ImageRGBA expectedImage(const SceneDesc& s) {
  Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  ImageRGBA img;
  img.width = s.image.width;
  img.height = s.image.height;
  img.pixels.resize(size_t(img.width) * img.height * 4);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      glm::dvec3 dir = cam.rayDirection(x + 0.5, y + 0.5);
      double t = groundHitDepth(s, cam.eye, dir);
      glm::vec3 c;
      if (t >= cam.nearMetres && t <= cam.farMetres) {
        glm::dvec3 p = cam.eye + t * dir;
        c = groundRadiance(s, p.x, p.z);
      } else {
        c = skyRadiance(s, glm::vec3(glm::normalize(dir)));
      }
      float* px = img.at(x, y);
      px[0] = c.r, px[1] = c.g, px[2] = c.b, px[3] = 0.0f;
    }
  return img;
}

}  // namespace

class GroundPixels : public test::GpuTest {};

// Tolerance: interior pixels differ only by float rounding of the interpolated attributes (< 1e-5 of
// values ~1). Pixels whose centre lies within a fraction of a pixel of the horizon line can fall on
// either side in the rasteriser's fixed-point coverage test: at most one row's worth (64 of 3072
// pixels) may differ by more.
TEST_F(GroundPixels, LitPlaneUnderSkyMatchesTheExactShading) {
  SceneDesc s = groundScene();
  FrameStats stats;
  ImageRGBA gpu = test::renderGpu(*ctx, s, &stats);
  ImageRGBA want = expectedImage(s);
  test::ImageDiff d = test::compareImages(gpu, want, 1e-4, true);
  EXPECT_EQ(d.nonFinite, 0u);
  EXPECT_LE(d.pixelsOver, size_t(s.image.width)) << "max " << d.maxAbs;
  EXPECT_LT(d.rms, 2e-2);
  EXPECT_EQ(stats.triangles, 2u);
  ASSERT_FALSE(stats.passMs.empty());
  EXPECT_EQ(stats.passMs[0].first, "opaque");
  if (HasFailure()) test::writeDiff("ground", gpu, want);
}

TEST_F(GroundPixels, CheckerPatternAndCameraFarFromTheOrigin) {
  SceneDesc s = groundScene();
  s.ground.checkerMetres = 2.0;
  s.camera.position += glm::dvec3(1e5, 0, -2e5);  // checker cells are 2 m: still resolved at 1e5 m
  s.camera.lookAt += glm::dvec3(1e5, 0, -2e5);
  ImageRGBA gpu = test::renderGpu(*ctx, s);
  ImageRGBA want = expectedImage(s);
  // Checker edges add coverage ties like the horizon: allow 5% of pixels at cell edges.
  test::ImageDiff d = test::compareImages(gpu, want, 1e-4);
  EXPECT_LE(d.pixelsOver, size_t(s.image.width * s.image.height / 20)) << "max " << d.maxAbs;
  if (HasFailure()) test::writeDiff("ground-checker", gpu, want);
}

TEST_F(GroundPixels, NoGroundAndNoSkyGiveTheBackground) {
  SceneDesc s;
  s.image.width = 16;
  s.image.height = 12;
  s.image.background = {0.25f, 0.5f, 0.75f};
  FrameStats stats;
  ImageRGBA gpu = test::renderGpu(*ctx, s, &stats);
  for (int y = 0; y < s.image.height; ++y)
    for (int x = 0; x < s.image.width; ++x) {
      EXPECT_EQ(gpu.at(x, y)[0], 0.25f);
      EXPECT_EQ(gpu.at(x, y)[2], 0.75f);
      EXPECT_EQ(gpu.at(x, y)[3], 0.0f);
    }
  EXPECT_EQ(stats.triangles, 0u);
}

TEST_F(GroundPixels, CameraBelowTheGroundSeesTheSky) {
  SceneDesc s = groundScene();
  s.camera.position.y = -1.0;
  s.camera.lookAt.y = -2.0;
  ImageRGBA gpu = test::renderGpu(*ctx, s);
  ImageRGBA want = expectedImage(s);
  test::ImageDiff d = test::compareImages(gpu, want, 1e-4);
  EXPECT_EQ(d.pixelsOver, 0u) << "max " << d.maxAbs;
}
