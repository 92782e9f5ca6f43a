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

// Renders one frame of `scene` at its image size.
ImageRGBA renderGpu(vk::Context& ctx, const SceneDesc& scene, FrameStats* stats = nullptr);

struct ImageDiff {
  double maxAbs = 0.0;  // max |a - b| over RGB of all pixels
  double rms = 0.0;     // over RGB of all pixels
  size_t pixelsOver = 0;  // pixels whose max |a - b| over RGB exceeds the threshold
  size_t nonFinite = 0;   // NaN or Inf values in `a`
};

// Compares RGB (alpha too when `withAlpha`); on failure of the caller's assertions the images can be
// written with writeDiff.
ImageDiff compareImages(const ImageRGBA& a, const ImageRGBA& b, double threshold, bool withAlpha = false);
// Writes a.exr, b.exr and |a - b| x scale to build/test-output/<name>-*.exr for inspection.
void writeDiff(const std::string& name, const ImageRGBA& a, const ImageRGBA& b);

}  // namespace nebel::test
