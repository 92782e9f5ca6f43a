// Step 7, device limits and faults, as a user meets them through `nebel render`: volumes beyond one
// storage buffer drawn in slabs, tables and density grids beyond maxImageDimension3D clamped with a
// message, a lost device reported cleanly, and (NEBEL_LIMITS_SLOW, test_limits_slow, label slow) a
// 512^3 noise cloud with level of detail within a stated memory budget. Lavapipe's own limits are large
// (128 MiB, 4096 texels), so the tests lower them with the test hooks NEBEL_LIMIT_STORAGE_BUFFER_RANGE
// and NEBEL_LIMIT_IMAGE_DIMENSION_3D (src/vk/context.cpp), which reach the same code as a small device.
#include "core/image_io.h"
#include "run_nebel.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sys/resource.h>
#include <unistd.h>

namespace fs = std::filesystem;
using nebel::test::Result;

namespace {

class Limits : public nebel::test::TempFolderTest {
 protected:
  Limits() : TempFolderTest("nebel-limits") {}

  Result render(const std::string& scene, const std::string& out, const std::string& args, const std::string& env = "") {
    std::ofstream(dir / "s.json") << scene;
    return nebel::test::runShell(nebel::test::nebelEnvironment() + env + " " + NEBEL_BINARY + " render " +
                                 (dir / "s.json").string() + " -o " + (dir / out).string() + " " + args);
  }
  nlohmann::json stats(const std::string& name) { return nlohmann::json::parse(std::ifstream(dir / name)); }
};

// A procedural cumulus (1.5 km across, 62.5 m voxels at size 24), seen from the side at mid height: the
// eye's lattice z lies inside the volume's z range, so slabs on both sides of it are drawn. Drawn as
// tets: the limits of the lattice mesh's buffers (primitive bricks uploads no mesh).
std::string cloudScene(const std::string& volumeKeys, const std::string& camera = R"([4000, 400, 700])") {
  return R"({"image": {"width": 64, "height": 48, "background": [0.1, 0.1, 0.1]}, "quality": {"primitive": "tets"},
             "camera": {"position": )" + camera + R"(, "look_at": [700, 400, 700], "fov_y_deg": 40, "far": 20000},
             "volumes": [{"procedural": {"type": "cumulus", "seed": 5, "size": 24}, )" + volumeKeys + "}]}";
}
const char* kEmissive = R"("emission": [[0, [0, 0, 0]], [1, [0.004, 0.003, 0.002]]], "absorption": [[0, 0], [1, 0.003]])";
const char* kLit = R"("optics": "cloud", "absorption": 0.004)";
const char* kSun = R"(, "sun": {"direction": [0.4, 0.7, 0.3], "intensity": 2.0}, "sky": {})";

std::string withSun(std::string scene) {
  scene.insert(scene.rfind('}'), kSun);
  return scene;
}

double maxAbsDiff(const nebel::ImageRGBA& a, const nebel::ImageRGBA& b, double* maxValue) {
  double d = 0.0, m = 0.0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    d = std::max(d, double(std::fabs(a.pixels[i] - b.pixels[i])));
    m = std::max(m, double(std::fabs(a.pixels[i])));
  }
  *maxValue = m;
  return d;
}

}  // namespace

#ifndef NEBEL_LIMITS_SLOW

// A volume whose vertices or cells exceed one storage buffer is drawn as slabs of cell layers, farthest
// from the eye first. Along every ray the fragments then reach the blending in the order the whole
// volume's sort gives them, so the image is the unsplit one: identical for the sorted methods (the same
// float operations in the same order), within float summation-order noise (1e-5 of the largest value)
// for pcp's unsorted additive blending.
TEST_F(Limits, VolumeBeyondOneStorageBufferIsDrawnInSlabs) {
  struct Case {
    std::string name, scene, set;
    double relTolerance;
  } cases[] = {
      {"preintegrated tets", cloudScene(kEmissive), "", 0.0},
      {"exact cells", cloudScene(kEmissive), "--set quality.primitive=\"cells\" --set volumes.0.method=\"exact\"", 0.0},
      {"pcp tets", cloudScene(kEmissive), "--set volumes.0.method=\"pcp\"", 1e-5},
      {"lit cloud, cells", withSun(cloudScene(kLit)), "--set quality.primitive=\"cells\"", 0.0},
      {"looking down the slabs", cloudScene(kEmissive, "[700, 400, 4500]"), "", 0.0},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Result whole = render(c.scene, "whole.exr", c.set + " --stats " + (dir / "whole.json").string());
    ASSERT_EQ(whole.exitCode, 0) << whole.output;
    // 32 KiB: at most 2048 vertices and 910 cells a slab.
    Result split = render(c.scene, "split.exr", c.set + " --stats " + (dir / "split.json").string(),
                          "NEBEL_LIMIT_STORAGE_BUFFER_RANGE=32768");
    ASSERT_EQ(split.exitCode, 0) << split.output;
    nlohmann::json st = stats("split.json");
    ASSERT_EQ(st["notices"].size(), 1u) << st.dump();
    const std::string notice = st["notices"][0];
    EXPECT_NE(notice.find("exceed one storage buffer (32768 bytes): drawn as "), std::string::npos) << notice;
    EXPECT_NE(split.output.find(notice), std::string::npos) << "the notice is printed: " << split.output;
    int slabs = std::stoi(notice.substr(notice.find("drawn as ") + 9));
    EXPECT_GE(slabs, 3) << notice;
    EXPECT_TRUE(stats("whole.json")["notices"].empty());
    EXPECT_EQ(st["tets"], stats("whole.json")["tets"]);
    nebel::ImageRGBA a = nebel::readExr(dir / "whole.exr"), b = nebel::readExr(dir / "split.exr");
    double maxValue = 0.0;
    double diff = maxAbsDiff(a, b, &maxValue);
    EXPECT_GT(maxValue, 0.15) << "the cloud is in view";
    EXPECT_LE(diff, c.relTolerance * maxValue) << "slabs change the image by " << diff;
  }
}

// Primitive bricks needs the lattice in a 3D image and a lit cloud's g at every lattice point in one
// storage buffer; a volume beyond either is drawn as cells (with a notice), and the image is the cells'
// one: the same field, within 5e-3 of the bricks' own image (both exact; cells keep a few grazing pixels
// off by up to 2.3e-3 here, the known defect of docs/architecture.md).
TEST_F(Limits, BricksBeyondTheirLimitsAreDrawnAsCells) {
  const std::string bricks = R"(--set quality.primitive="bricks" --set volumes.0.method="exact")";
  struct Case {
    std::string name, scene, env, why;
  } cases[] = {
      {"lit cloud, g beyond one storage buffer", withSun(cloudScene(kLit)), "NEBEL_LIMIT_STORAGE_BUFFER_RANGE=65536",
       "needs g at more lattice points than one storage buffer holds"},
      {"lattice beyond maxImageDimension3D", cloudScene(kEmissive), "NEBEL_LIMIT_IMAGE_DIMENSION_3D=16",
       "exceeds maxImageDimension3D"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Result whole = render(c.scene, "whole.exr", bricks + " --quiet");
    ASSERT_EQ(whole.exitCode, 0) << whole.output;
    Result limited = render(c.scene, "limited.exr", bricks + " --stats " + (dir / "st.json").string(), c.env);
    ASSERT_EQ(limited.exitCode, 0) << limited.output;
    nlohmann::json st = stats("st.json");
    bool named = false;
    for (const auto& n : st["notices"]) named = named || (n.get<std::string>().find(c.why) != std::string::npos &&
                                                          n.get<std::string>().find("drawn as cells") != std::string::npos);
    EXPECT_TRUE(named) << st.dump();
    EXPECT_TRUE(st["device_bytes_by_name"].contains("cells")) << "the lattice mesh was uploaded";
    EXPECT_FALSE(st["device_bytes_by_name"].contains("brick grid"));
    nebel::ImageRGBA a = nebel::readExr(dir / "whole.exr"), b = nebel::readExr(dir / "limited.exr");
    double maxValue = 0.0;
    double diff = maxAbsDiff(a, b, &maxValue);
    EXPECT_GT(maxValue, 0.15) << "the cloud is in view";
    EXPECT_LE(diff, 5e-3 * std::max(maxValue, 1.0)) << "cells change the image by " << diff;
  }
}

// One cell layer beyond a buffer cannot be split further: a clear error that says what to do.
TEST_F(Limits, CellLayerBeyondOneStorageBufferIsACleanError) {
  Result r = render(cloudScene(kEmissive), "o.exr", "--quiet", "NEBEL_LIMIT_STORAGE_BUFFER_RANGE=1024");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("alone has"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("quality.lod_error"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "o.exr"));
}

// Beyond maxImageDimension3D the table is clamped and a lit cloud's density grid halved until it fits,
// each with a notice. The image is then an approximation: with 16 texels a table axis and the 26^3 grid
// lit from a 13^3 copy, the mean absolute difference from the unclamped image stays within 1% of its
// mean (measured 0.13%), and every pixel is finite.
TEST_F(Limits, TablesAndDensityGridsBeyondMaxImageDimension3DAreClamped) {
  const std::string scene = withSun(cloudScene(kLit));
  Result full = render(scene, "full.exr", "--quiet");
  ASSERT_EQ(full.exitCode, 0) << full.output;
  Result clamped = render(scene, "clamped.exr", "--stats " + (dir / "st.json").string(), "NEBEL_LIMIT_IMAGE_DIMENSION_3D=16");
  ASSERT_EQ(clamped.exitCode, 0) << clamped.output;
  nlohmann::json st = stats("st.json");
  ASSERT_EQ(st["notices"].size(), 2u) << st.dump();
  EXPECT_NE(st["notices"][0].get<std::string>().find("quality.preint_table [128, 128, 64] exceeds maxImageDimension3D 16: clamped"),
            std::string::npos) << st.dump();
  EXPECT_NE(st["notices"][1].get<std::string>().find("density grid exceeds maxImageDimension3D 16: lit from a "),
            std::string::npos) << st.dump();
  nebel::ImageRGBA a = nebel::readExr(dir / "full.exr"), b = nebel::readExr(dir / "clamped.exr");
  double sumDiff = 0.0, sum = 0.0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    ASSERT_TRUE(std::isfinite(b.pixels[i]));
    sumDiff += std::fabs(a.pixels[i] - b.pixels[i]);
    sum += std::fabs(a.pixels[i]);
  }
  std::fprintf(stderr, "clamped images: mean |difference| / mean = %.4f\n", sumDiff / sum);
  EXPECT_LT(sumDiff, 0.01 * sum);
}

// A lost device (injected at the k-th fence wait, after the work completed) ends every time with the
// message, exit 1, no output file and no validation message (no object leaked on the way out).
TEST_F(Limits, DeviceLossIsReportedAtEveryWait) {
  const std::string scene = cloudScene(kEmissive);
  int k = 1;
  for (; k < 200; ++k) {
    Result r = render(scene, "o.exr", "--frames 2 --quiet", "NEBEL_INJECT_DEVICE_LOST=" + std::to_string(k));
    if (r.exitCode == 0) break;
    EXPECT_EQ(r.exitCode, 1) << "k=" << k << "\n" << r.output;
    EXPECT_NE(r.output.find("the Vulkan device was lost (VK_ERROR_DEVICE_LOST"), std::string::npos) << "k=" << k << "\n" << r.output;
    EXPECT_EQ(r.output.find("validation"), std::string::npos) << "k=" << k << "\n" << r.output;
    EXPECT_FALSE(fs::exists(dir / "o.exr")) << "k=" << k;
    if (HasFailure()) break;
  }
  EXPECT_GT(k, 3);    // set-up uploads, then two frames: every wait was tried
  EXPECT_LT(k, 200);  // and the render succeeded once the loss came after the last one
  EXPECT_TRUE(fs::exists(dir / "o.exr"));
}

#else

// A 512^3 noise cloud (134 M voxels) with level of detail: budget 2.5 GiB of host memory (peak resident
// size of the process, measured 1.4 GB with validation) and 256 MiB of device memory (`--stats`
// volume_gpu_bytes, measured 126 MB: the per-frame tet list and fan buffers; the mesh itself is not
// uploaded with LOD).
TEST_F(Limits, A512CubedNoiseCloudRendersWithLodWithinItsMemoryBudget) {
  const std::string scene = R"({"image": {"width": 64, "height": 48},
      "camera": {"position": [750, 500, 3500], "look_at": [750, 350, 750], "far": 20000},
      "volumes": [{"procedural": {"type": "cumulus", "seed": 1, "size": 512},
                   "emission": [[0, [0, 0, 0]], [1, [0.002, 0.002, 0.002]]], "absorption": [[0, 0], [1, 0.002]]}],
      "quality": {"lod_error": 2}})";
  Result r = render(scene, "o.exr", "--quiet --stats " + (dir / "st.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.output;
  rusage usage{};
  ASSERT_EQ(getrusage(RUSAGE_CHILDREN, &usage), 0);
  const double hostBytes = double(usage.ru_maxrss) * 1024.0;  // the largest child waited for: nebel
  nlohmann::json st = stats("st.json");
  const double deviceBytes = st["volume_gpu_bytes"];
  std::fprintf(stderr, "512^3 with lod_error 2: %.0f MB host (peak), %.0f MB device, %d of %lld tets drawn\n", hostBytes / 1e6,
               deviceBytes / 1e6, st["tets"].get<int>(), st["mesh_tets"].get<long long>());
  EXPECT_LT(hostBytes, 2.5 * (1 << 30));
  EXPECT_LT(deviceBytes, 256.0 * (1 << 20));
  EXPECT_GT(st["mesh_tets"].get<double>(), 5e7);  // the full mesh would be tens of millions of tets
  EXPECT_GT(st["tets"].get<int>(), 1000);
  nebel::ImageRGBA img = nebel::readExr(dir / "o.exr");
  double alpha = 0.0;
  for (size_t i = 3; i < img.pixels.size(); i += 4) alpha += img.pixels[i];
  EXPECT_GT(alpha, 30.0) << "the cloud covers part of the image (measured 85 of 3072)";
}

#endif
