// The speed/accuracy knobs of the pre-integration table (quality.preint_precision, quality.preint_l_axis)
// against the float, log1p default and the CPU reference. (quality.sort_key: test_gpu_volume.cpp, next to
// the order checker it uses.)
#include "gpu_test.h"
#include "volume_scenes.h"

#include "optics/reference.h"

#include <cstring>

using namespace nebel;
using test::boxMesh;

namespace {

class Quality : public test::GpuTest {};

// The noise blob of the pixel tests (multi-knot transfer functions, up to 8 per metre) at the default table.
SceneDesc noiseBlobScene() {
  TransferRGB e;
  TransferScalar rho;
  test::noiseBlobTransfer(e, rho);
  return test::volumeScene({2.0, 1.5, 2.2}, {0.55, 0.55, 0.55}, e, rho, VolumeMethod::Preintegrated);
}

LatticeMesh noiseBlobMesh() {
  return boxMesh({12, 12, 12}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 5.5, 12.0); });
}

}  // namespace

// A half table (RGBA16F) against the float one. Tolerance: half rounds every texel's radiance and
// optical depth to 2^-11 = 4.9e-4 relative; trilinear filtering of rounded texels keeps that bound per
// lookup, and a pixel's radiance is a sum of segment radiances each dimmed by the transmittance in
// front, so its error is at most 4.9e-4 x (radiance) x (1 + optical depth in front) from both terms:
// about 1.5e-3 x radiance for this blob (optical depth <= 2 along any ray). The budget 2e-3 relative
// (x max(1, value)) has a little margin; an unconverted or mis-scaled table would be O(1) off. The half
// image must also differ from the float one (the knob takes effect) and stay within the pixel tests'
// budget against the reference (2/255: tests/gpu/test_volume_pixels.cpp). Measured: 1.7e-4 max, 3.1e-5 rms.
TEST_F(Quality, HalfTableIsWithinItsRoundingOfTheFloatTable) {
  std::vector<LatticeMesh> meshes{noiseBlobMesh()};
  SceneDesc s = noiseBlobScene();
  ImageRGBA full = test::renderGpu(*ctx, s, nullptr, meshes);
  s.quality.preintPrecision = PreintPrecision::Half;
  FrameStats stats;
  ImageRGBA half = test::renderGpu(*ctx, s, &stats, meshes);
  ImageRGBA ref = renderReference(s, meshes);
  test::ImageDiff d = test::compareImages(half, full, 2e-3, /*withAlpha=*/true, /*relative=*/true);
  test::ImageDiff r = test::compareImages(half, ref, 2.0 / 255.0, true, true);
  std::printf("half table: against float max %.2e rms %.2e; against the reference max %.2e rms %.2e\n", d.maxAbs, d.rms,
              r.maxAbs, r.rms);
  EXPECT_EQ(d.nonFinite, 0u);
  EXPECT_LE(d.maxAbs, 2e-3) << d.pixelsOver << " pixels over";
  EXPECT_GT(d.maxAbs, 0.0) << "the half table should round something";
  EXPECT_LE(r.maxAbs, 2.0 / 255.0);
  EXPECT_GT(stats.tets, 0u);
  if (HasFailure()) test::writeDiff("half-table", half, full);
}

// The linear l axis against log1p where it matters: an opaque medium of constant extinction rho =
// 1000 per metre and source kappa = e / rho = (1, 0.8, 0.6) over cells of 0.2 m (diagonal 0.35 m: up to
// 350 optical depths a segment). Constant functions leave the scalar axes out of it (and keep the exact
// fallback off: rho does not change across texels) and make tau exactly linear in l, so only the
// radiance kappa (1 - exp(-rho l)) along l is interpolated. The default 64 l texels spaced linearly
// step the optical depth by 5.5 a texel: a segment shorter than the first texel (the front tets'
// slivers seen near their edges) gets a radiance interpolated between 0 and saturation, up to ~0.45
// kappa off; log1p resolves 0.5 / rho (Kraus et al. 2004) and is near exact there. The assertion is
// only the order (linear's rms more than 3x log1p's), which any working axis switch shows; the measured
// errors are printed.
TEST_F(Quality, LinearLAxisLosesToLog1pOnOpaqueSegments) {
  LatticeMesh mesh = boxMesh({6, 6, 6}, 0.2, [](int x, int y, int z) { return 0.5f + 0.1f * float((x + y + z) % 5); });
  std::vector<LatticeMesh> meshes{mesh};
  TransferRGB e;
  e.knots = {0.0f};
  e.values = {glm::vec3(1000.0f, 800.0f, 600.0f)};
  TransferScalar rho;
  rho.knots = {0.0f};
  rho.values = {1000.0f};
  SceneDesc s = test::volumeScene({2.0, 1.5, 2.5}, {0.5, 0.5, 0.5}, e, rho, VolumeMethod::Preintegrated);
  s.quality.preintTable = {16, 16, 64};
  ImageRGBA ref = renderReference(s, meshes);
  ImageRGBA log1p = test::renderGpu(*ctx, s, nullptr, meshes);
  s.quality.preintLAxis = PreintLAxis::Linear;
  ImageRGBA linear = test::renderGpu(*ctx, s, nullptr, meshes);
  test::ImageDiff dl = test::compareImages(linear, ref, 1.0, true, true);
  test::ImageDiff dg = test::compareImages(log1p, ref, 1.0, true, true);
  std::printf("l axis, 64 texels, rho 1000 / m: linear max %.2e rms %.2e; log1p max %.2e rms %.2e\n", dl.maxAbs, dl.rms,
              dg.maxAbs, dg.rms);
  EXPECT_EQ(dl.nonFinite, 0u);
  EXPECT_GT(dl.rms, 3.0 * dg.rms);
}
