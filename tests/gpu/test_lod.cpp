// The volumes' level of detail (quality.lod_error > 0): the tetrahedral hierarchy's view-dependent cut,
// drawn in its BSP order, against the CPU reference.
//
// The hierarchy's leaves split each unit cube along its all-even to all-odd diagonal, not Kuhn's
// 0 -> 7 (src/volume/tet_hierarchy.h), so at a tiny lod_error it represents that field exactly, and
// the reference renders the same field with setLeafDiagonals(true): then the pixel budgets of
// test_volume_pixels.cpp apply (exact 1e-3, preintegrated and pcp 2/255). Against the Kuhn field (the
// full-resolution mesh's), the difference is the LOD's image error, which the sweep reports.
#include "gpu_test.h"
#include "volume_scenes.h"

#include "core/enum_names.h"
#include "optics/lighting.h"
#include "optics/reference.h"
#include "render/volume_renderer.h"

#include <array>
#include <cmath>
#include <functional>

using namespace nebel;
using test::boxMesh;

namespace {

float tent(double x, double c, double w) { return float(std::max(0.0, 1.0 - std::abs(x - c) / w)); }

// Three crossing slabs of tent profiles: zero far from them, so the hierarchy has flat and empty parts.
LatticeMesh separableMesh() {
  return boxMesh({24, 24, 24}, 0.1, [](int x, int y, int z) {
    return 0.5f * tent(x, 8.0, 5.0) + 0.3f * tent(y, 14.0, 6.0) + 0.4f * tent(z, 11.0, 4.0);
  });
}

LatticeMesh blobMesh() {
  return boxMesh({32, 32, 32}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 15.5, 60.0); });
}

SceneDesc lodScene(VolumeMethod method, double lodError, glm::dvec3 eye = {3.613, 2.587, 4.021}) {
  TransferRGB e;
  TransferScalar rho;
  test::noiseBlobTransfer(e, rho);
  SceneDesc s = test::volumeScene(eye, {1.2, 1.2, 1.2}, e, rho, method);
  s.quality.lodErrorPixels = lodError;
  return s;
}

struct Result {
  test::ImageDiff diff;
  uint64_t tets = 0;
};

Result renderAndCompare(vk::Context& ctx, const SceneDesc& s, const LatticeMesh& mesh, double threshold,
                        bool leafDiagonals = false) {
  std::vector<LatticeMesh> meshes{mesh};
  FrameStats stats;
  ImageRGBA gpu = test::renderGpu(ctx, s, &stats, meshes);
  ReferenceRenderer reference(s, meshes);
  reference.setLeafDiagonals(leafDiagonals);
  ImageRGBA ref = reference.render();
  Result r;
  r.diff = test::compareImages(gpu, ref, threshold, /*withAlpha=*/true, /*relative=*/true);
  r.tets = stats.tets;
  if (r.diff.pixelsOver > 16) test::writeDiff("lod-" + std::to_string(s.quality.lodErrorPixels), gpu, ref);
  return r;
}

// Tets drawn with the blob seen from 4 m and from 16 m along one direction (every pixel finite);
// `configure` sets the scene's quality.
std::array<uint64_t, 2> tetsNearAndFar(vk::Context& ctx, const LatticeMesh& mesh, double lodError,
                                       const std::function<void(SceneDesc&)>& configure) {
  glm::dvec3 centre(1.55), dir = glm::normalize(glm::dvec3(2.0, 1.4, 2.8));
  std::array<uint64_t, 2> tets{};
  for (int i = 0; i < 2; ++i) {
    SceneDesc s = lodScene(VolumeMethod::Preintegrated, lodError, centre + (i == 0 ? 4.0 : 16.0) * dir);
    s.camera.lookAt = centre;
    configure(s);
    FrameStats stats;
    std::vector<LatticeMesh> meshes{mesh};
    ImageRGBA img = test::renderGpu(ctx, s, &stats, meshes);
    tets[size_t(i)] = stats.tets;
    for (float v : img.pixels) EXPECT_TRUE(std::isfinite(v));
  }
  return tets;
}

}  // namespace

class Lod : public test::GpuTest {};

TEST_F(Lod, FineCutMatchesTheReferenceOfTheLeafField) {
  for (bool separable : {false, true}) {
    LatticeMesh mesh = separable ? separableMesh() : blobMesh();
    for (VolumeMethod m : {VolumeMethod::Preintegrated, VolumeMethod::Exact, VolumeMethod::Pcp}) {
      double budget = m == VolumeMethod::Exact ? 1e-3 : 2.0 / 255.0;
      Result full = renderAndCompare(*ctx, lodScene(m, 0.0), mesh, budget);
      Result lod = renderAndCompare(*ctx, lodScene(m, 1e-6), mesh, budget, /*leafDiagonals=*/true);
      const char* name = enumName(m).data();  // the table's names are string literals
      std::printf("%s, %s: full %llu tets (max %.2e, %zu px over), lod 1e-6 px %llu tets (max %.2e rms %.2e, %zu px over)\n",
                  separable ? "separable" : "blob", name, (unsigned long long)full.tets, full.diff.maxAbs, full.diff.pixelsOver, (unsigned long long)lod.tets,
                  lod.diff.maxAbs, lod.diff.rms, lod.diff.pixelsOver);
      EXPECT_EQ(lod.diff.nonFinite, 0u);
      // The LOD adds no error of its own: its RMS stays far inside the budget, and the few pixels over
      // it are the ones the full-resolution mesh gets wrong too (isolated pixels whose rays graze tet
      // edges: 0-4 of 3072 here, max 1e-2 relative, both paths alike; a known defect of the fans,
      // docs/architecture.md). A wrong order, a crack or a wrong value shows in hundreds of pixels.
      EXPECT_LE(lod.diff.rms, budget / 8) << name;
      EXPECT_LE(lod.diff.pixelsOver, full.diff.pixelsOver + 2) << name;
      EXPECT_LE(lod.diff.maxAbs, 0.1) << name;
      EXPECT_GT(lod.tets, 0u);
      // Flat and empty regions stay coarse: fewer tets than the full lattice mesh draws.
      EXPECT_LT(lod.tets, full.tets);
    }
  }
}

TEST_F(Lod, ErrorKnobTradesTetsForAccuracy) {
  LatticeMesh mesh = blobMesh();
  uint64_t previous = ~uint64_t(0);
  double previousRms = 0.0, rmsAtQuarterPixel = 0.0;
  for (double px : {0.25, 1.0, 4.0, 16.0}) {
    Result r = renderAndCompare(*ctx, lodScene(VolumeMethod::Exact, px), mesh, 1.0);
    std::printf("blob lod_error %5.2f px: %7llu tets, max %.2e rms %.2e\n", px, (unsigned long long)r.tets,
                r.diff.maxAbs, r.diff.rms);
    EXPECT_EQ(r.diff.nonFinite, 0u);
    EXPECT_LT(r.tets, previous) << px;       // a larger error draws fewer tets
    EXPECT_GT(r.diff.rms, previousRms) << px;  // and errs more
    previous = r.tets;
    previousRms = r.diff.rms;
    if (px == 0.25) rmsAtQuarterPixel = r.diff.rms;
  }
  Result full = renderAndCompare(*ctx, lodScene(VolumeMethod::Exact, 0.0), mesh, 1.0);
  std::printf("blob full resolution: %llu tets\n", (unsigned long long)full.tets);
  // Against the Kuhn field (the full-resolution mesh's): measured rms 6.3e-3 at 0.25 px (max 6.9e-2 on
  // silhouettes), 1.6e-2 at 1 px, 4.7e-2 at 16 px with 78x fewer tets.
  EXPECT_LE(rmsAtQuarterPixel, 1e-2);
  EXPECT_LT(previous * 4, full.tets);
}

TEST_F(Lod, DistantCloudCostsFewerTets) {
  const std::array<uint64_t, 2> tets = tetsNearAndFar(*ctx, blobMesh(), 1.0, [](SceneDesc&) {});
  std::printf("near %llu tets, 4x farther %llu tets\n", (unsigned long long)tets[0], (unsigned long long)tets[1]);
  EXPECT_LT(tets[1] * 3, tets[0]);
}

TEST_F(Lod, LitCloudWithLodMatchesTheReference) {
  // optics cloud + LOD: g at every lattice point from the radiance pass over the dense grid.
  LatticeMesh mesh = separableMesh();
  SceneDesc s = lodScene(VolumeMethod::Exact, 1e-6);
  s.volumes[0].optics = VolumeOptics::Cloud;
  s.volumes[0].cloudExtinction = 3.0;
  s.volumes[0].emission.knots = {0.0f};
  s.volumes[0].emission.values = {glm::vec3(0.0f)};
  s.volumes[0].absorption.knots = {0.0f};
  s.volumes[0].absorption.values = {0.0f};
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, 0.5f));
  s.ambient = glm::vec3(0.1f, 0.15f, 0.2f);
  Result r = renderAndCompare(*ctx, s, mesh, 0.1, /*leafDiagonals=*/true);
  std::printf("lit cloud, lod 1e-6 px: %llu tets, max %.2e rms %.2e\n", (unsigned long long)r.tets, r.diff.maxAbs,
              r.diff.rms);
  EXPECT_EQ(r.diff.nonFinite, 0u);
  // The hierarchy refines by f alone: where f is linear a coarse tet also interpolates g linearly, which
  // g is not (measured max 4.6e-2, rms 4.7e-3 at 1e-6 px; the full mesh: 1.1e-2, 2.3e-4).
  EXPECT_LE(r.diff.rms, 2.0 / 255.0);
  EXPECT_LE(r.diff.maxAbs, 0.1);
  EXPECT_GT(r.tets, 0u);
}

TEST_F(Lod, DenseRadiancePassMatchesCpuGrid) {
  LatticeMesh mesh = separableMesh();
  SceneDesc s = lodScene(VolumeMethod::Exact, 1.0);
  s.volumes[0].optics = VolumeOptics::Cloud;
  s.volumes[0].cloudExtinction = 3.0;
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, 0.5f));
  std::vector<LatticeMesh> meshes{mesh};
  Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
  FrameStats stats;
  r.renderFrame(s.camera, stats);
  std::vector<glm::vec4> gpu = r.volume(0).readRadiance();
  std::vector<glm::vec3> cpu = computeGridRadiance(denseGridOf(mesh), cloudLighting(s, s.volumes[0]));
  ASSERT_EQ(gpu.size(), cpu.size());
  double maxDiff = 0.0, gMax = 0.0;
  for (size_t i = 0; i < cpu.size(); ++i) {
    maxDiff = std::max(maxDiff, double(std::abs(gpu[i].r - cpu[i].r)));
    gMax = std::max(gMax, double(cpu[i].r));
  }
  std::printf("dense radiance: max diff %.2e of %.3f\n", maxDiff, gMax);
  EXPECT_LE(maxDiff, 1e-3 * gMax);
}

// Primitive bricks with quality.brick_lod: a brick is drawn at the coarsest level of the field's mip
// chain whose cells project to at most brick_lod pixels (src/render/brick_source.h). Against the
// reference of the full-resolution field: 0 is exact; larger values draw fewer cells and err more.
TEST_F(Lod, BrickLodTradesCellsForAccuracy) {
  LatticeMesh mesh = blobMesh();
  uint64_t previous = ~uint64_t(0);
  double previousRms = -1.0;
  uint64_t tets[5];
  int i = 0;
  for (double px : {0.0, 2.0, 4.0, 8.0, 16.0}) {
    SceneDesc s = lodScene(VolumeMethod::Exact, 0.0);
    s.quality.primitive = VolumePrimitive::Bricks;
    s.quality.brickLodPixels = px;
    Result r = renderAndCompare(*ctx, s, mesh, 1e-3);
    std::printf("blob brick_lod %5.2f px: %7llu tets, max %.2e rms %.2e, %zu px over 1e-3\n", px, (unsigned long long)r.tets,
                r.diff.maxAbs, r.diff.rms, r.diff.pixelsOver);
    EXPECT_EQ(r.diff.nonFinite, 0u);
    if (px == 0.0) {
      EXPECT_LE(r.diff.maxAbs, 1e-3);  // the full-resolution field: the exact method's budget
    } else {
      EXPECT_LE(r.tets, previous) << px;        // a coarser level draws fewer cells
      EXPECT_GE(r.diff.rms, previousRms) << px;  // and errs more
    }
    previous = r.tets;
    previousRms = r.diff.rms;
    tets[i++] = r.tets;
  }
  // Measured (64x48, cells ~5 px across at level 0; the 32^3 blob is one brick of the default 32^3, so
  // its level changes as a whole): 50,604 tets up to 2 px, 7,554 from 4 px on (rms 1.9e-2); with
  // 8^3 bricks 50,574 up to 4 px, 11,034 at 8 px (rms 1.7e-2), 7,554 at 16 px.
  EXPECT_LT(tets[4] * 4, tets[0]);
}

TEST_F(Lod, BrickLodMakesADistantCloudCostItsScreenSize) {
  const std::array<uint64_t, 2> tets = tetsNearAndFar(*ctx, blobMesh(), 0.0, [](SceneDesc& s) {
    s.quality.primitive = VolumePrimitive::Bricks;
    s.quality.brickLodPixels = 1.0;
  });
  std::printf("bricks, brick_lod 1: near %llu tets, 4x farther %llu tets\n", (unsigned long long)tets[0],
              (unsigned long long)tets[1]);
  // 4x farther: a quarter of the size in pixels, drawn at a coarse level (measured 50,604 -> 1,230).
  EXPECT_LT(tets[1] * 4, tets[0]);
}
