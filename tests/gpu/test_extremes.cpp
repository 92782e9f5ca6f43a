// Extremes of the volume pipeline against the CPU reference, for every method and both primitives:
// extinction from 0 to 1e6 per metre, cells of 1e-4 m and 1e3 m, a scene 1e6 m from the origin, rays
// exactly through lattice vertices and edges and eyes on lattice planes (outside a cloud and inside
// it), sliver and near-zero-volume tets, and the preintegrated table's convergence with its resolution.
//
// Tolerances: the budgets of test_volume_pixels.cpp (test::pixelBudget: exact 1e-3, preintegrated and
// pcp 2/255 max and 1/255 RMS, relative above 1), which every scene here meets, with one exception:
// pcp on 1000:1 slivers may have 4 silhouette pixels up to 0.1 (the known grazing-ray defect,
// docs/architecture.md; measured 3 at 4.5e-2). Translating a scene by 1e6 m changes the image by float
// rounding only (camera-relative rendering): <= 1e-5 against the scene at the origin (measured 0).
#include "gpu_test.h"
#include "volume_scenes.h"

#include "optics/reference.h"

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <cstdio>

using namespace nebel;
using test::boxMesh;
using test::Variant;

namespace {

float checker(int x, int y, int z) { return 0.5f + 0.1f * float((x + y + z) % 5); }

}  // namespace

class Extremes : public test::GpuTest {};

class ExtremePixels : public test::GpuTest, public ::testing::WithParamInterface<Variant> {
 protected:
  SceneDesc scene(glm::dvec3 eye, glm::dvec3 centre, float emission, float rho) const {
    SceneDesc s = test::volumeScene(eye, centre, test::rampEmission({emission, 0.5f * emission, 0.25f * emission}),
                                    test::rampAbsorption(rho), GetParam().method);
    s.quality.primitive = GetParam().primitive;
    return s;
  }

  // Every pixel finite and within the method's budget against the reference. A known, bounded defect
  // (docs/architecture.md) instead allows at most `isolated` pixels over the budget, each within
  // `isolatedMax` (the RMS is then not checked: those pixels dominate it).
  void expectWithinBudget(const std::string& label, const SceneDesc& s, const LatticeMesh& mesh, size_t isolated = 0,
                          double isolatedMax = 0.0) {
    test::PixelBudget b = test::pixelBudget(s.volumes[0].method);
    test::ReferenceComparison c = test::renderAgainstReference(*ctx, s, {mesh}, b.maxAbs);
    std::string name = label + "-" + test::variantName(GetParam());
    std::printf("%-34s max %.2e rms %.2e (%zu px over %.1e) tets %llu\n", name.c_str(), c.diff.maxAbs, c.diff.rms,
                c.diff.pixelsOver, b.maxAbs, (unsigned long long)c.tets);
    EXPECT_EQ(c.diff.nonFinite, 0u) << name;
    if (isolated > 0) {
      EXPECT_LE(c.diff.pixelsOver, isolated) << name;
      EXPECT_LE(c.diff.maxAbs, isolatedMax) << name;
    } else {
      EXPECT_LE(c.diff.maxAbs, b.maxAbs) << name << ": " << c.diff.pixelsOver << " pixels over";
      EXPECT_LE(c.diff.rms, b.rms) << name;
    }
    EXPECT_GT(c.tets, 0u) << name;
    if (HasFailure()) test::writeDiff("extremes-" + name, c.gpu, c.ref);
  }
};

// rho = 0 (emission only, alpha 0) and rho = 1e6 per metre (optical depth ~1e5 a cell: opaque).
TEST_P(ExtremePixels, ExtinctionFromZeroToAMillionPerMetre) {
  LatticeMesh mesh = boxMesh({6, 6, 6}, 0.2, checker);
  for (float rho : {0.0f, 1e6f}) {
    SceneDesc s = scene({2.0, 1.5, 2.5}, {0.5, 0.5, 0.5}, rho == 0.0f ? 1.0f : rho, rho);
    expectWithinBudget("rho-" + std::to_string(int(rho)), s, mesh);
  }
}

// The same scene with cells of 1e-4 m and of 1e3 m (camera, clip planes and transfer functions scaled
// with it, so optical depths are those of the 0.2 m scene).
TEST_P(ExtremePixels, CellsOfATenthOfAMillimetreAndOfAKilometre) {
  for (double voxel : {1e-4, 1e3}) {
    double k = voxel / 0.2;
    LatticeMesh mesh = boxMesh({6, 6, 6}, voxel, checker);
    SceneDesc s = scene(glm::dvec3(2.0, 1.5, 2.5) * k, glm::dvec3(0.5) * k, float(2.0 / k), float(2.0 / k));
    s.camera.nearMetres *= k;
    s.camera.farMetres *= k;
    expectWithinBudget("cell-" + std::to_string(voxel), s, mesh);
  }
}

// A scene 1e6 m from the origin renders as at the origin (positions reach the GPU camera-relative).
TEST_P(ExtremePixels, SceneTranslatedByAMillionMetres) {
  const glm::dvec3 offset(1e6, -1e6, 1e6);
  LatticeMesh here = boxMesh({12, 12, 12}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 5.5, 12.0); });
  LatticeMesh there = boxMesh({12, 12, 12}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 5.5, 12.0); },
                              offset);
  SceneDesc s = scene({2.0, 1.5, 2.2}, {0.55, 0.55, 0.55}, 1.0f, 1.0f);
  test::noiseBlobTransfer(s.volumes[0].emission, s.volumes[0].absorption);
  SceneDesc t = s;
  t.camera.position += offset;
  t.camera.lookAt += offset;
  expectWithinBudget("translated-1e6", t, there);
  test::ImageDiff d = test::compareImages(test::renderGpu(*ctx, t, nullptr, {there}), test::renderGpu(*ctx, s, nullptr, {here}),
                                          1e-5, /*withAlpha=*/true, /*relative=*/true);
  std::printf("  translated vs at the origin: max %.2e rms %.2e\n", d.maxAbs, d.rms);
  EXPECT_LE(d.maxAbs, 1e-5);
}

// Rays exactly through lattice vertices and along edges: an odd image (the centre pixel's ray is the
// view axis) looking along the cells' main diagonal through lattice vertices (the edge all 6 Kuhn tets
// of a cell share), along a lattice edge, and eyes lying exactly on lattice planes (rows and columns
// of rays inside tet faces: axis-aligned and Kuhn diagonal planes), outside the volume and inside it
// (where the tets and cells around the eye are drawn as near-plane boxes). No cracks and no double
// counting: within the budget. Before the fix (docs/architecture.md "Rays in faces seen edge-on")
// whole rows and columns cracked, up to 0.8 relative.
TEST_P(ExtremePixels, RaysThroughVerticesEdgesAndFaces) {
  const double h = 0.25;  // voxel (0,0,0) at the origin: lattice planes at multiples of h
  LatticeMesh mesh = boxMesh({8, 8, 8}, h, [](int x, int y, int z) { return 0.3f + 0.05f * float((x + 2 * y + 3 * z) % 9); });
  struct View {
    const char* name;
    glm::dvec3 eye, centre;
  };
  const View views[] = {
      {"diagonal", glm::dvec3(-4.0 * h), glm::dvec3(3.0 * h)},                       // along (1,1,1) through vertices
      {"edge", glm::dvec3(3.0 * h, 4.0 * h, 14.0 * h), glm::dvec3(3.0 * h, 4.0 * h, 3.0 * h)},  // along a z edge
      {"eye-on-planes", glm::dvec3(10.0 * h, 3.0 * h, 12.0 * h), glm::dvec3(3.0 * h, 3.0 * h, 4.0 * h)},
      {"eye-on-diagonal-plane", glm::dvec3(11.0 * h, 11.0 * h, -6.0 * h), glm::dvec3(3.5 * h, 3.5 * h, 3.5 * h)},
      {"inside-on-planes", glm::dvec3(3.0 * h, 4.0 * h, 2.5 * h), glm::dvec3(6.0 * h, 4.0 * h, 6.5 * h)},  // near boxes
  };
  for (const View& v : views) {
    SceneDesc s = scene(v.eye, v.centre, 0.8f, 1.2f);
    s.image.width = 63;
    s.image.height = 47;
    expectWithinBudget(v.name, s, mesh);
  }
}

// Sliver tets (cells 1000 x flatter than wide, rho scaled so a ray across the slab sees an optical
// depth ~1) seen obliquely and exactly edge-on (the eye at mid-height: every ray grazes the slab), and
// cells of near zero volume (1e-7 of the width thick, below float resolution of the camera-relative
// positions: such tets are degenerate on the GPU) with a finite rho: nothing but the background.
TEST_P(ExtremePixels, SliverAndNearZeroVolumeTets) {
  for (double flat : {1e-3, 1e-7}) {
    LatticeMesh mesh = boxMesh({6, 6, 6}, 0.2, checker);
    mesh.worldFromLattice = glm::scale(glm::dmat4(1.0), glm::dvec3(0.2, 0.2 * flat, 0.2));
    const float rho = flat > 1e-4 ? float(5.0 / flat) : 5.0f;
    const double mid = 0.2 * flat * 3.5;
    for (glm::dvec3 eye : {glm::dvec3(1.8, 1.2, 2.3), glm::dvec3(1.9, mid, 2.4)}) {
      if (flat < 1e-4 && eye.y < 1.0) continue;  // edge-on, a sheet below float resolution shows nothing
      SceneDesc s = scene(eye, {0.5, mid, 0.5}, rho, rho);
      // pcp (no absorption: radiance ~9 here) on 1000:1 slivers: a few silhouette pixels, where the
      // fans' length l is the difference of two nearly equal depths, measured up to 4.5e-2 relative.
      bool pcpSliver = GetParam().method == VolumeMethod::Pcp && flat > 1e-4 && eye.y > 1.0;
      expectWithinBudget("flat-" + std::to_string(flat) + (eye.y < 1.0 ? "-edge-on" : ""), s, mesh, pcpSliver ? 4 : 0,
                         0.1);
    }
  }
}

// Scalars at their bound (issue 14, kMaxVolumeScalar 1e38: density_scale x value, knot positions)
// with emission at its cap, 1e9 per metre: values up to 0.9e38, knots up to 1e38 (one ramp, and knots
// inside the values' range, where pcp's mean emission sums trapezoids). The float path's sums and
// differences of two scalars stay finite; pcp weighted each trapezoid by its interval of s before
// dividing by the segment's (1e9 x 1e38: +Inf, and every pixel of the volume non-finite).
TEST_P(ExtremePixels, ScalarsNearTheBound) {
  LatticeMesh mesh = boxMesh({6, 6, 6}, 0.2, [](int x, int y, int z) { return 1e38f * checker(x, y, z); });
  SceneDesc s = scene({2.0, 1.5, 2.5}, {0.5, 0.5, 0.5}, 1e9f, 2.0f);
  s.volumes[0].emission.knots = {0.0f, 1e38f};
  s.volumes[0].absorption.knots = {0.0f, 1e38f};
  expectWithinBudget("scalar-1e38-ramp", s, mesh);
  s.volumes[0].emission.knots = {0.0f, 0.55e38f, 0.7e38f, 1e38f};
  s.volumes[0].emission.values = {glm::vec3(0.0f), glm::vec3(1e9f, 2e8f, 5e8f), glm::vec3(3e8f, 1e9f, 1e8f),
                                  glm::vec3(6e8f, 4e8f, 1e9f)};
  expectWithinBudget("scalar-1e38-knots", s, mesh);
}

INSTANTIATE_TEST_SUITE_P(Methods, ExtremePixels, ::testing::ValuesIn(test::allVariants()),
                         [](const ::testing::TestParamInfo<Variant>& i) { return test::variantName(i.param); });

// The preintegrated method converges to the reference as the table grows: tables [n, n, n / 2] for
// n = 32, 64, 128, 256 on the noise blob (multi-knot transfer functions, rho up to 8 per metre), image
// RMS against the reference. Measured (docs/accuracy.md "Convergence"): rms 1.63e-4, 3.8e-5, 9.5e-6,
// 3.1e-6: second order (rate 2.09, 2.01, then 1.64 where the float floor of the fans' interpolation,
// ~1.4e-6 rms for the exact method on this scene, takes over). Asserted: rate >= 1.7 from 32 to 128
// and a 30x smaller RMS at 256 than at 32 (measured 53x), RMS at the default 128 <= 1.5e-5.
TEST_F(Extremes, PreintegratedTableConvergesToTheReference) {
  LatticeMesh mesh = boxMesh({12, 12, 12}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 5.5, 12.0); });
  TransferRGB e;
  TransferScalar rho;
  test::noiseBlobTransfer(e, rho);
  SceneDesc s = test::volumeScene({2.0, 1.5, 2.2}, {0.55, 0.55, 0.55}, e, rho, VolumeMethod::Preintegrated);
  ImageRGBA ref = renderReference(s, {mesh});
  std::vector<double> rms;
  for (int n : {32, 64, 128, 256}) {
    s.quality.preintTable = {n, n, n / 2};
    test::ImageDiff d = test::compareImages(test::renderGpu(*ctx, s, nullptr, {mesh}), ref, 1.0, true, true);
    EXPECT_EQ(d.nonFinite, 0u);
    rms.push_back(d.rms);
    std::printf("table %3d x %3d x %3d: rms %.3e max %.3e", n, n, n / 2, d.rms, d.maxAbs);
    if (rms.size() > 1) std::printf("  rate %.2f", std::log2(rms[rms.size() - 2] / d.rms));
    std::printf("\n");
  }
  EXPECT_GE(std::log2(rms[0] / rms[2]) / 2.0, 1.7);
  EXPECT_GE(rms[0] / rms[3], 30.0);
  EXPECT_LE(rms[2], 1.5e-5);
}
