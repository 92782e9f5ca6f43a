// GPU test fixture and image comparison.
#include "gpu_test.h"

#include "core/tonemap.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace nebel::test {

void GpuTest::SetUp() {
  vk::ContextOptions o;
  o.device = "llvmpipe";
  o.validation = true;
  ctx = std::make_unique<vk::Context>(o);
}

void GpuTest::TearDown() {
  EXPECT_EQ(ctx->validationMessageCount(), 0u) << "Vulkan validation reported messages (see stderr)";
  ctx.reset();
}

ImageRGBA renderGpu(vk::Context& ctx, const SceneDesc& scene, FrameStats* stats, const std::vector<LatticeMesh>& meshes) {
  Renderer renderer(ctx, scene, scene.image.width, scene.image.height, meshes);
  FrameStats local;
  renderer.renderFrame(scene.camera, stats ? *stats : local);
  ImageRGBA img = renderer.readback();
  dumpImage(img);
  return img;
}

void dumpImage(const ImageRGBA& img) {
  const char* dir = std::getenv("NEBEL_TEST_IMAGE_DUMP");
  if (!dir || !*dir) return;
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : std::string("none");
  for (char& c : name)
    if (c == '/') c = '_';
  static std::string last;
  static int n = 0;
  n = name == last ? n + 1 : 0;
  last = name;
  std::filesystem::create_directories(dir);
  std::filesystem::path path = std::filesystem::path(dir) / (name + "." + std::to_string(n) + ".bin");
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  int32_t size[2] = {img.width, img.height};
  std::fwrite(size, sizeof size, 1, f);
  std::fwrite(img.pixels.data(), sizeof(float), img.pixels.size(), f);
  std::fclose(f);
}

void writeDiff(const std::string& name, const ImageRGBA& a, const ImageRGBA& b) {
  std::filesystem::path dir = std::filesystem::current_path() / "test-output";
  std::filesystem::create_directories(dir);
  ImageRGBA diff = a;
  for (size_t i = 0; i < diff.pixels.size(); ++i) diff.pixels[i] = std::abs(a.pixels[i] - b.pixels[i]);
  writeExr(dir / (name + "-gpu.exr"), a);
  writeExr(dir / (name + "-expected.exr"), b);
  writeExr(dir / (name + "-absdiff.exr"), diff);
  // PNGs to look at: the images as rendered (clamped), the difference x 10.
  DisplaySettings clamp{0.0f, Tonemap::None};
  writeImage(dir / (name + "-gpu.png"), a, clamp);
  writeImage(dir / (name + "-expected.png"), b, clamp);
  for (float& v : diff.pixels) v *= 10.0f;
  writeImage(dir / (name + "-absdiff-x10.png"), diff, clamp);
  std::fprintf(stderr, "wrote %s/%s-{gpu,expected,absdiff}.exr\n", dir.c_str(), name.c_str());
}

}  // namespace nebel::test
