// Step 7, determinism in one process: the default scene (procedural terrain, valley fog, a lit cumulus)
// rendered twice with fresh renderers on one device gives bit-identical pixels and byte-identical EXR
// files. (tests/cli checks the same across two processes.)
#include "gpu_test.h"

#include "core/image_io.h"
#include "volume/procedural_volume.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <unistd.h>

using namespace nebel;

namespace {

std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

class Determinism : public test::GpuTest {};

TEST_F(Determinism, TwoRenderersGiveIdenticalImages) {
  SceneDesc scene = loadScene(std::filesystem::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json",
                              {"image.width=64", "image.height=48", "volumes.0.procedural.size=16",
                               "terrain.procedural.resolution=65"});
  ASSERT_TRUE(scene.terrain.enabled);
  std::vector<LatticeMesh> meshes;
  for (const VolumeDesc& v : scene.volumes) meshes.push_back(loadSceneVolume(v, meshes.size()));
  ASSERT_EQ(meshes.size(), 1u);
  FrameStats s1, s2;
  const ImageRGBA a = test::renderGpu(*ctx, scene, &s1, meshes);
  const ImageRGBA b = test::renderGpu(*ctx, scene, &s2, meshes);
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_GT(s1.tets, 0u);
  EXPECT_GT(s1.prisms, 0u);     // fog drawn
  EXPECT_GT(s1.triangles, 0u);  // terrain drawn
  EXPECT_EQ(s1.tets, s2.tets);
  EXPECT_EQ(s1.prisms, s2.prisms);
  EXPECT_EQ(s1.triangles, s2.triangles);
  size_t differ = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) differ += std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(float)) != 0;
  EXPECT_EQ(differ, 0u) << "of " << a.pixels.size() << " values";
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("nebel-determinism-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  writeExr(dir / "a.exr", a);
  writeExr(dir / "b.exr", b);
  EXPECT_TRUE(readBytes(dir / "a.exr") == readBytes(dir / "b.exr"));
  std::filesystem::remove_all(dir);
}

// Renderer::resize (the viewer's window resize) remakes only the size-dependent targets: each size's
// frame must be bit for bit a fresh Renderer's at that size, including the pcp fog's per-pixel target,
// going up and back down. (Rendered without test::renderGpu, so tools/image_identity sees no new image.)
TEST_F(Determinism, ResizedRendererGivesTheImageOfAFreshOne) {
  SceneDesc scene = loadScene(std::filesystem::path(NEBEL_SOURCE_DIR) / "scenes" / "default.json",
                              {"volumes.0.procedural.size=16", "terrain.procedural.resolution=65"});
  ASSERT_EQ(scene.fog.method, FogMethod::Pcp);
  std::vector<LatticeMesh> meshes;
  for (const VolumeDesc& v : scene.volumes) meshes.push_back(loadSceneVolume(v, meshes.size()));
  auto fresh = [&](int w, int h) {
    SceneDesc s = scene;
    s.image.width = w;
    s.image.height = h;
    Renderer r(*ctx, s, w, h, meshes);
    FrameStats stats;
    r.renderFrame(s.camera, stats);
    return r.readback();
  };
  SceneDesc small = scene;
  small.image.width = 40;
  small.image.height = 30;
  Renderer resized(*ctx, small, 40, 30, meshes);
  FrameStats stats;
  resized.renderFrame(scene.camera, stats);
  for (auto [w, h] : {std::pair{64, 48}, std::pair{40, 30}}) {
    resized.resize(w, h);
    EXPECT_EQ(resized.width(), w);
    EXPECT_EQ(resized.height(), h);
    resized.renderFrame(scene.camera, stats);
    const ImageRGBA a = resized.readback(), b = fresh(w, h);
    ASSERT_EQ(a.width, w);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    size_t differ = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) differ += std::memcmp(&a.pixels[i], &b.pixels[i], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << w << "x" << h << ": of " << a.pixels.size() << " values";
  }
}
