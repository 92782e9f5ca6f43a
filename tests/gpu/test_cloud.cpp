// Cloud optics on the GPU (optics: cloud): the `radiance` pass against its CPU twin, and the three
// methods against the CPU reference, which integrates albedo x g x rho(f) with rho = k f exactly over
// the same piecewise-linear f and g.
//
// Tolerances (linear radiance, relative above 1, as in test_volume_pixels.cpp):
// - radiance pass vs CPU lighting: max |g_gpu - g_cpu| <= 1e-3 x max g. The GPU sums optical depth in
//   float and the texture unit interpolates with 8-bit fractional weights (lavapipe), the CPU in double
//   with exact weights; measured on lavapipe: 3e-7 x max g (printed); the budget leaves room for GPUs.
// - Pixels, with the reference given the GPU's g (so only the raster is judged):
//   exact <= 1e-3 (float quadrature and plane intersections, as for emissive volumes);
//   pcp <= 2/255 (the same fan attributes as emissive PCP);
//   preintegrated (the seed's rho_max trick): <= 2/255. The trick is exact where f is constant along a
//   segment; on this blob f changes by up to ~50% across a cell, and the measured error is printed.
// - End to end, the reference with its own CPU lighting: exact <= 2/255 (adds the lighting difference).
#include "gpu_test.h"
#include "volume_scenes.h"

#include "core/enum_names.h"
#include "optics/lighting.h"
#include "optics/reference.h"
#include "render/volume_renderer.h"

#include <cmath>

using namespace nebel;
using test::boxMesh;

namespace {

const char* name(VolumeMethod m) {
  return m == VolumeMethod::Preintegrated ? "preintegrated" : m == VolumeMethod::Exact ? "exact" : "pcp";
}

// A cloud blob 2.4 m across (optical diameter ~4), lit from the upper left, with a blue sky.
LatticeMesh cloudMesh() {
  return boxMesh({16, 16, 16}, 0.15, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 7.5, 20.0); });
}

SceneDesc cloudScene(VolumeMethod method, VolumePrimitive primitive) {
  SceneDesc s = test::volumeScene({3.2, 2.0, 3.6}, {1.1, 1.1, 1.1}, {}, {}, method);
  s.volumes[0].optics = VolumeOptics::Cloud;
  s.volumes[0].cloudExtinction = 2.0;
  s.volumes[0].albedo = glm::vec3(0.95f, 0.9f, 0.85f);
  s.volumes[0].emission.knots = {0.0f};
  s.volumes[0].emission.values = {glm::vec3(0.0f)};
  s.volumes[0].absorption.knots = {0.0f};
  s.volumes[0].absorption.values = {0.0f};
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(-0.5f, 0.8f, 0.3f));
  s.sun.color = glm::vec3(1.0f, 0.95f, 0.9f);
  s.sun.intensity = 3.0f;
  s.ambient = glm::vec3(0.1f, 0.15f, 0.25f);
  s.quality.primitive = primitive;
  return s;
}

// Renders one frame and returns the image and the GPU's g per vertex.
ImageRGBA renderCloud(vk::Context& ctx, const SceneDesc& scene, const LatticeMesh& mesh, std::vector<glm::vec3>& g,
                      FrameStats& stats) {
  std::vector<LatticeMesh> meshes{mesh};
  Renderer r(ctx, scene, scene.image.width, scene.image.height, meshes);
  r.renderFrame(scene.camera, stats);
  std::vector<glm::vec4> rad = r.volume(0).readRadiance();
  g.resize(mesh.values.size());
  if (rad.size() == mesh.values.size()) {
    for (size_t i = 0; i < rad.size(); ++i) g[i] = glm::vec3(rad[i]);
  } else {  // bricks: g at every lattice point (x fastest); the reference takes it per mesh vertex
    const glm::ivec3 n = mesh.vertexDims;
    for (size_t v = 0; v < g.size(); ++v) {
      const glm::ivec3 p = mesh.vertexLattice[v];
      g[v] = glm::vec3(rad.at(size_t(p.x) + size_t(n.x) * (size_t(p.y) + size_t(n.y) * size_t(p.z))));
    }
  }
  ImageRGBA img = r.readback();
  test::dumpImage(img);
  return img;
}

}  // namespace

class Cloud : public test::GpuTest {};

TEST_F(Cloud, RadiancePassMatchesCpuLighting) {
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Tets);
  FrameStats stats;
  std::vector<glm::vec3> gpu;
  renderCloud(*ctx, s, mesh, gpu, stats);
  std::vector<glm::vec3> cpu = computeVertexRadiance(mesh, cloudLighting(s, s.volumes[0]));
  ASSERT_EQ(gpu.size(), cpu.size());
  double gMax = 0.0, maxDiff = 0.0, sumDiff = 0.0;
  for (size_t i = 0; i < cpu.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      ASSERT_TRUE(std::isfinite(gpu[i][c])) << i;
      gMax = std::max(gMax, double(cpu[i][c]));
      double d = std::abs(double(gpu[i][c]) - double(cpu[i][c]));
      maxDiff = std::max(maxDiff, d);
      sumDiff += d;
    }
  std::printf("radiance pass vs CPU: max |diff| %.2e, mean %.2e, of max g %.3f (%zu vertices)\n", maxDiff,
              sumDiff / double(3 * cpu.size()), gMax, cpu.size());
  EXPECT_GT(gMax, 0.1);
  EXPECT_LE(maxDiff, 1e-3 * gMax);
  // The pass is named in the frame's statistics.
  bool named = false;
  for (auto& [pass, ms] : stats.passMs) named = named || pass == "radiance";
  EXPECT_TRUE(named);
}

TEST_F(Cloud, WithoutSunOrSkyNoRadiancePassRunsAndTheCloudOnlyAbsorbs) {
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(VolumeMethod::Preintegrated, VolumePrimitive::Cells);
  s.sun.enabled = false;
  s.ambient = glm::vec3(0.0f);
  FrameStats stats;
  std::vector<glm::vec3> g;
  ImageRGBA img = renderCloud(*ctx, s, mesh, g, stats);
  for (auto& [pass, ms] : stats.passMs) EXPECT_NE(pass, "radiance");
  for (const glm::vec3& v : g) ASSERT_EQ(v, glm::vec3(0.0f));
  // Dark cloud over the background: radiance = T x background <= background, alpha > 0 somewhere.
  double alpha = 0.0;
  for (size_t i = 0; i < img.pixels.size(); i += 4) {
    ASSERT_LE(img.pixels[i + 2], s.image.background.b + 1e-6f);
    alpha += img.pixels[i + 3];
  }
  EXPECT_GT(alpha, 10.0);
}

TEST_F(Cloud, SunlitSideIsBrighterThanTheShadowedSide) {
  // A behavioural check of the lighting, independent of the reference: g falls into the cloud away
  // from the sun.
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Tets);
  std::vector<glm::vec3> g = computeVertexRadiance(mesh, cloudLighting(s, s.volumes[0]));
  double sunSide = 0.0, farSide = 0.0;
  int nSun = 0, nFar = 0;
  glm::dvec3 sun = glm::dvec3(s.sun.direction);
  for (uint32_t v = 0; v < mesh.values.size(); ++v) {
    if (mesh.values[v] < 0.3f) continue;
    glm::dvec3 p = mesh.vertexWorld(v) - glm::dvec3(1.1);
    double side = glm::dot(p, sun);
    if (side > 0.5) sunSide += g[v].r, ++nSun;
    if (side < -0.5) farSide += g[v].r, ++nFar;
  }
  ASSERT_GT(nSun, 0);
  ASSERT_GT(nFar, 0);
  EXPECT_GT(sunSide / nSun, 1.5 * farSide / nFar);
}

struct CloudVariant {
  VolumeMethod method;
  VolumePrimitive primitive;
};

class CloudPixels : public test::GpuTest, public ::testing::WithParamInterface<CloudVariant> {};

TEST_P(CloudPixels, NoiseCloudAgainstReference) {
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(GetParam().method, GetParam().primitive);
  FrameStats stats;
  std::vector<glm::vec3> g;
  ImageRGBA gpu = renderCloud(*ctx, s, mesh, g, stats);
  std::vector<LatticeMesh> meshes{mesh};
  ReferenceRenderer ref(s, meshes);
  ref.setRadiance(0, g);
  ImageRGBA expected = ref.render();
  double budget = GetParam().method == VolumeMethod::Exact ? 1e-3 : 2.0 / 255.0;
  test::ImageDiff d = test::compareImages(gpu, expected, budget, /*withAlpha=*/true, /*relative=*/true);
  std::string label = std::string("cloud-") + name(GetParam().method) + "-" + std::string(enumName(GetParam().primitive));
  std::printf("%-28s max %.2e rms %.2e tets %llu\n", label.c_str(), d.maxAbs, d.rms, (unsigned long long)stats.tets);
  EXPECT_EQ(d.nonFinite, 0u);
  EXPECT_LE(d.maxAbs, budget) << d.pixelsOver << " pixels over";
  EXPECT_GT(stats.tets, 0u);
  // The cloud is visible: it changes the image (a blank render would pass a loose budget). PCP only
  // adds light (alpha 0): judge it by the radiance above the background.
  double sum = 0.0;
  for (size_t i = 0; i < expected.pixels.size(); i += 4)
    sum += GetParam().method == VolumeMethod::Pcp ? expected.pixels[i] - s.image.background.r : expected.pixels[i + 3];
  EXPECT_GT(sum / double(expected.width * expected.height), 0.05);
  if (HasFailure()) test::writeDiff(label, gpu, expected);
}

std::vector<CloudVariant> cloudVariants() {
  std::vector<CloudVariant> v;
  for (const EnumName<VolumePrimitive>& p : kVolumePrimitiveNames)
    for (const EnumName<VolumeMethod>& m : kVolumeMethodNames) v.push_back({m.value, p.value});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Methods, CloudPixels, ::testing::ValuesIn(cloudVariants()),
                         [](const ::testing::TestParamInfo<CloudVariant>& i) {
                           return std::string(name(i.param.method)) + "_" + std::string(enumName(i.param.primitive));
                         });

// quality.brick_step on a lit cloud (f and g sampled along the ray, each piece by the method): against
// the reference given the GPU's g, within the default quality's 2/255 at a quarter cell (measured
// 4.4e-4), and visibly off at 2 cells (so the check can fail), with an HG phase so the per-ray phase
// gain goes through the samples too.
TEST_F(Cloud, BrickMarchAgainstReference) {
  LatticeMesh mesh = cloudMesh();
  std::vector<LatticeMesh> meshes{mesh};
  for (double step : {2.0, 0.25}) {
    SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Bricks);
    s.volumes[0].phase.type = PhaseType::HenyeyGreenstein;
    s.volumes[0].phase.gForward = 0.6;
    s.quality.brickStep = step;
    FrameStats stats;
    std::vector<glm::vec3> g;
    ImageRGBA gpu = renderCloud(*ctx, s, mesh, g, stats);
    ReferenceRenderer ref(s, meshes);
    ref.setRadiance(0, g);
    ImageRGBA expected = ref.render();
    test::ImageDiff d = test::compareImages(gpu, expected, 2.0 / 255.0, /*withAlpha=*/true, /*relative=*/true);
    std::printf("cloud, brick_step %.2f: max %.2e rms %.2e\n", step, d.maxAbs, d.rms);
    EXPECT_EQ(d.nonFinite, 0u);
    if (step == 2.0) EXPECT_GT(d.maxAbs, 2.0 / 255.0);
    if (step == 0.25) {
      EXPECT_LE(d.maxAbs, 2.0 / 255.0);
      EXPECT_LE(d.rms, 1.0 / 255.0);
    }
  }
}

TEST_F(Cloud, EndToEndAgainstReferenceWithItsOwnLighting) {
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Cells);
  FrameStats stats;
  std::vector<glm::vec3> g;
  ImageRGBA gpu = renderCloud(*ctx, s, mesh, g, stats);
  ImageRGBA expected = renderReference(s, {mesh});
  test::ImageDiff d = test::compareImages(gpu, expected, 2.0 / 255.0, true, true);
  std::printf("cloud end to end: max %.2e rms %.2e\n", d.maxAbs, d.rms);
  EXPECT_EQ(d.nonFinite, 0u);
  EXPECT_LE(d.maxAbs, 2.0 / 255.0);
}

// The accurate lighting (quality.walks) with walk_device "cpu": the radiance pass adds the CPU walks'
// J_ms (binding 5) to its single-scattering terms, so the GPU's g equals the CPU twin's with the same walks (the budget of
// RadiancePassMatchesCpuLighting), and the image the reference's with its own lighting (2/255, as end
// to end). A forward phase makes the walks view-dependent: a second frame from another eye redoes them
// (runs 2) and g is then the CPU twin's for that eye.
TEST_F(Cloud, AccurateLightingWalksMatchTheCpuTwinAndFollowTheEye) {
  LatticeMesh mesh = cloudMesh();
  SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Bricks);
  s.quality.walks = 16;
  s.quality.walkDevice = WalkDevice::Cpu;
  s.volumes[0].phase = {PhaseType::HenyeyGreenstein, 0.6, 0.0, 1.0};
  std::vector<LatticeMesh> meshes{mesh};
  Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
  auto gOf = [&] {
    std::vector<glm::vec4> rad = r.volume(0).readRadiance();
    std::vector<glm::vec3> g(mesh.values.size());
    const glm::ivec3 n = mesh.vertexDims;
    for (size_t v = 0; v < g.size(); ++v) {
      const glm::ivec3 p = mesh.vertexLattice[v];
      g[v] = glm::vec3(rad.at(size_t(p.x) + size_t(n.x) * (size_t(p.y) + size_t(n.y) * size_t(p.z))));
    }
    return g;
  };
  auto maxDiff = [](const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b, double& gMax) {
    double d = 0.0;
    gMax = 0.0;
    for (size_t i = 0; i < a.size(); ++i)
      for (int c = 0; c < 3; ++c) d = std::max(d, std::abs(double(a[i][c]) - double(b[i][c]))), gMax = std::max(gMax, double(b[i][c]));
    return d;
  };
  FrameStats stats;
  r.renderFrame(s.camera, stats);
  ImageRGBA gpu = r.readback();
  const std::vector<glm::vec3> g1 = gOf();
  const std::vector<glm::vec3> cpu1 = computeVertexRadiance(mesh, cloudLighting(s, s.volumes[0]));
  double gMax = 0.0;
  const double d1 = maxDiff(g1, cpu1, gMax);
  SceneDesc octaves = s;
  octaves.quality.walks = 0;
  const std::vector<glm::vec3> gOct = computeVertexRadiance(mesh, cloudLighting(octaves, octaves.volumes[0]));
  double gMaxOct = 0.0;
  const double dOct = maxDiff(gOct, cpu1, gMaxOct);
  std::printf("walks: GPU vs CPU twin max |diff| %.2e of max g %.3f; octaves differ by up to %.3f\n", d1, gMax, dOct);
  EXPECT_GT(gMax, 0.1);
  EXPECT_LE(d1, 1e-3 * gMax);
  EXPECT_GT(dOct, 0.02 * gMax) << "the walks are in use";
  EXPECT_EQ(r.volume(0).walkStats().runs, 1);
  EXPECT_GT(r.volume(0).walkStats().points, mesh.values.size() / 2);
  ImageRGBA expected = renderReference(s, {mesh});
  test::ImageDiff d = test::compareImages(gpu, expected, 2.0 / 255.0, true, true);
  std::printf("walks end to end: max %.2e rms %.2e\n", d.maxAbs, d.rms);
  EXPECT_EQ(d.nonFinite, 0u);
  EXPECT_LE(d.maxAbs, 2.0 / 255.0);
  if (HasFailure()) test::writeDiff("cloud-walks", gpu, expected);

  // Another eye: the walks again, towards it.
  SceneDesc moved = s;
  moved.camera.position = glm::dvec3(-2.6, 1.4, 3.9);
  r.renderFrame(moved.camera, stats);
  EXPECT_EQ(r.volume(0).walkStats().runs, 2);
  const std::vector<glm::vec3> g2 = gOf();
  const std::vector<glm::vec3> cpu2 = computeVertexRadiance(mesh, cloudLighting(moved, moved.volumes[0]));
  double gMax2 = 0.0;
  const double d2 = maxDiff(g2, cpu2, gMax2), dMoved = maxDiff(cpu1, cpu2, gMax2);
  std::printf("walks, moved eye: GPU vs CPU twin %.2e; the first eye's g differs by %.3f\n", d2, dMoved);
  EXPECT_LE(d2, 1e-3 * gMax2);
  EXPECT_GT(dMoved, 0.02 * gMax2) << "the view changes the forward-scattered light";
  // The same eye again: nothing is redone.
  r.renderFrame(moved.camera, stats);
  EXPECT_EQ(r.volume(0).walkStats().runs, 2);
  // The viewer while the camera moves: the eye's lighting stays until it may follow again.
  r.setLightingFollowsEye(false);
  r.renderFrame(s.camera, stats);
  EXPECT_EQ(r.volume(0).walkStats().runs, 2);
  EXPECT_EQ(gOf(), g2);
  r.setLightingFollowsEye(true);
  r.renderFrame(s.camera, stats);
  EXPECT_EQ(r.volume(0).walkStats().runs, 3);
  EXPECT_EQ(gOf(), g1) << "back at the first eye: its walks again (the same random numbers)";
}

// walk_device "gpu" (the default): glsl/walks.comp, the same estimator in float with its own random
// numbers, so its J_ms agrees with the CPU walks' within their noise, not bit for bit. Measured per lit
// vertex of the blob (HG 0.6 towards the eye, and isotropic), g with the GPU walks against g with the
// CPU walks (seed 1), beside the CPU walks with seed 2 against seed 1 (the noise itself):
//  - the ratio of the sums of g within 0.5% (a bias, such as a lost albedo factor or a wrong majorant,
//    moves it by more: J_ms is ~40% of g here, and the sum over ~3000 vertices averages the noise out);
//  - the mean per-vertex relative difference at most 1.3 x the seeds' (the same noise, not more);
//  - the same numbers on every run (the random numbers depend on the point, the path and the seed).
TEST_F(Cloud, GpuWalksAgreeWithTheCpuWalksWithinTheirNoise) {
  LatticeMesh mesh = cloudMesh();
  for (PhaseDesc phase : {PhaseDesc{PhaseType::HenyeyGreenstein, 0.6, 0.0, 1.0}, PhaseDesc{}}) {
    SceneDesc s = cloudScene(VolumeMethod::Exact, VolumePrimitive::Tets);
    s.quality.walks = 64;
    s.volumes[0].phase = phase;
    std::vector<LatticeMesh> meshes{mesh};
    auto gpuG = [&] {
      Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
      FrameStats stats;
      r.renderFrame(s.camera, stats);
      EXPECT_EQ(r.volume(0).walkStats().runs, 1);
      EXPECT_GT(r.volume(0).walkStats().collisions, 0u);
      std::vector<glm::vec4> rad = r.volume(0).readRadiance();
      std::vector<glm::vec3> g(rad.size());
      for (size_t v = 0; v < g.size(); ++v) g[v] = glm::vec3(rad[v]);
      return g;
    };
    const std::vector<glm::vec3> gpu = gpuG();
    ASSERT_EQ(gpu.size(), mesh.values.size());
    LightingParams params = cloudLighting(s, s.volumes[0]);
    const std::vector<glm::vec3> cpu1 = computeVertexRadiance(mesh, params);
    params.walkSeed = 2;
    const std::vector<glm::vec3> cpu2 = computeVertexRadiance(mesh, params);
    double gMax = 0.0;
    for (const glm::vec3& g : cpu1) gMax = std::max({gMax, double(g.x), double(g.y), double(g.z)});
    double sumGpu = 0.0, sumCpu = 0.0, relGpu = 0.0, relSeeds = 0.0;
    size_t n = 0;
    for (size_t v = 0; v < gpu.size(); ++v) {
      const double ref = cpu1[v].y;
      if (!(ref > 1e-3 * gMax)) continue;
      sumGpu += gpu[v].y, sumCpu += ref;
      relGpu += std::abs(double(gpu[v].y) - ref) / ref;
      relSeeds += std::abs(double(cpu2[v].y) - ref) / ref;
      ++n;
    }
    relGpu /= double(n), relSeeds /= double(n);
    std::printf("%s walks 64: GPU / CPU sums %.4f, per vertex GPU vs CPU %.2f%%, seed 2 vs seed 1 %.2f%% (%zu vertices)\n",
                std::string(enumName(phase.type)).c_str(), sumGpu / sumCpu, 100.0 * relGpu, 100.0 * relSeeds, n);
    EXPECT_GT(n, mesh.values.size() / 4);
    EXPECT_NEAR(sumGpu / sumCpu, 1.0, 0.005);
    EXPECT_LE(relGpu, 1.3 * relSeeds);
    EXPECT_GT(relSeeds, 0.0);
    EXPECT_EQ(gpuG(), gpu) << "the same numbers again";
    if (phase.isotropic()) continue;
    // Towards another eye and back: redone on the GPU each time (runs), back at the first the same g.
    Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
    FrameStats stats;
    r.renderFrame(s.camera, stats);
    CameraDesc moved = s.camera;
    moved.position = glm::dvec3(-2.6, 1.4, 3.9);
    r.renderFrame(moved, stats);
    EXPECT_EQ(r.volume(0).walkStats().runs, 2);
    auto gOf = [&] {
      std::vector<glm::vec4> rad = r.volume(0).readRadiance();
      std::vector<glm::vec3> g(rad.size());
      for (size_t v = 0; v < g.size(); ++v) g[v] = glm::vec3(rad[v]);
      return g;
    };
    EXPECT_NE(gOf(), gpu);
    r.renderFrame(s.camera, stats);
    EXPECT_EQ(r.volume(0).walkStats().runs, 3);
    EXPECT_EQ(gOf(), gpu) << "back at the first eye: its walks again";
  }
}

TEST_F(Cloud, RhoMaxTrickErrorAcrossOpticalThickness) {
  // What the seed's trick costs: preintegrated (table at rho_max, stretched segments) and exact against
  // the reference (given the GPU's g), from a thin cloud to one whose cells are optically thick. The
  // trick is exact for constant f along a segment; its error comes from f varying inside a cell (the
  // emission weights along the segment differ from those of a uniform medium of the same depth).
  LatticeMesh mesh = cloudMesh();
  double worst = 0.0;
  for (double k : {0.25, 2.0, 8.0, 32.0}) {
    double err[2] = {0.0, 0.0};
    for (int m = 0; m < 2; ++m) {
      SceneDesc s = cloudScene(m == 0 ? VolumeMethod::Preintegrated : VolumeMethod::Exact, VolumePrimitive::Cells);
      s.volumes[0].cloudExtinction = k;
      FrameStats stats;
      std::vector<glm::vec3> g;
      ImageRGBA gpu = renderCloud(*ctx, s, mesh, g, stats);
      std::vector<LatticeMesh> meshes{mesh};  // the reference keeps a reference to them
      ReferenceRenderer ref(s, meshes);
      ref.setRadiance(0, g);
      ImageRGBA expected = ref.render();
      test::ImageDiff d = test::compareImages(gpu, expected, 1.0, true, true);
      EXPECT_EQ(d.nonFinite, 0u);
      err[m] = d.maxAbs;
    }
    // Optical depth of one cell at the blob's peak density (~1): k x 0.15 m.
    std::printf("k %6.2f (cell depth %.3f): trick max err %.2e, exact %.2e\n", k, k * 0.15, err[0], err[1]);
    EXPECT_LE(err[1], 1e-3);
    // Measured (lavapipe, 128x128x64 table): 2.3e-5, 7.3e-4, 6.1e-3, 2.0e-2. Up to cells of optical
    // depth ~1 the trick keeps the pixel budget; beyond, segments whose depth changes by more than
    // NEBEL_CLOUD_MAX_DEPTH_CHANGE are integrated exactly, and the rest still err by up to ~2e-2
    // (without that fallback: ~5e-2). A finer l axis (512) does not change these: the error is the
    // trick's (the emission weights of a uniform medium), not the table's.
    EXPECT_LE(err[0], k * 0.15 <= 1.2 ? 2.0 / 255.0 : 3e-2) << k;
    worst = std::max(worst, err[0]);
  }
  EXPECT_GT(worst, 1e-4);  // the trick is an approximation: a zero error would mean it was not used
}
