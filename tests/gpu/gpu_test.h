// Shared by GPU and pixel tests: lavapipe chosen explicitly (results independent of the machine's GPU),
// the Khronos validation layer on (NEBEL_VALIDATION=sync adds synchronization validation), any
// validation message fails the test; image comparison that writes a diff image on failure.
#pragma once

#include "core/image_compare.h"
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

// The tests' image comparison is the bench's (core/image_compare.h).
using nebel::compareImages;
using nebel::ImageDiff;

// Writes a.exr, b.exr and |a - b| x scale to build/test-output/<name>-*.exr for inspection.
void writeDiff(const std::string& name, const ImageRGBA& a, const ImageRGBA& b);

}  // namespace nebel::test
