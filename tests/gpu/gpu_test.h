// Shared by GPU and pixel tests: lavapipe chosen explicitly (results independent of the machine's GPU),
// the Khronos validation layer on (NEBEL_VALIDATION=sync adds synchronization validation), any
// validation message fails the test; image comparison that writes a diff image on failure.
#pragma once

#include "core/image_io.h"
#include "core/scene.h"
#include "render/renderer.h"
#include "vk/context.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace nebel::test {

class GpuTest : public ::testing::Test {
 protected:
  void SetUp() override;
  void TearDown() override;
  std::unique_ptr<vk::Context> ctx;
};

// tools/image_identity: with NEBEL_TEST_IMAGE_DUMP=DIR in the environment, every image a GPU test
// renders is also written raw (width, height, then the float RGBA values) to DIR/<suite>.<test>.<n>.bin,
// so a change that must not alter any image can be checked bit for bit. Without it, nothing happens.
void dumpImage(const ImageRGBA& img);

// Renders one frame of `scene` at its image size.
ImageRGBA renderGpu(vk::Context& ctx, const SceneDesc& scene, FrameStats* stats = nullptr,
                    const std::vector<LatticeMesh>& meshes = {});

struct ImageDiff {
  double maxAbs = 0.0;  // max |a - b| over RGB of all pixels
  double rms = 0.0;     // over RGB of all pixels
  size_t pixelsOver = 0;  // pixels whose max |a - b| over RGB exceeds the threshold
  size_t nonFinite = 0;   // NaN or Inf values in `a`
};

// Compares RGB (alpha too when `withAlpha`) of `a` against the expected `b`. The error of a value is
// |a - b|, divided by max(1, |b|) when `relative` (radiance above 1 is judged relative to itself).
ImageDiff compareImages(const ImageRGBA& a, const ImageRGBA& b, double threshold, bool withAlpha = false,
                        bool relative = false);
// Writes a.exr, b.exr and |a - b| x scale to build/test-output/<name>-*.exr for inspection.
void writeDiff(const std::string& name, const ImageRGBA& a, const ImageRGBA& b);

}  // namespace nebel::test
