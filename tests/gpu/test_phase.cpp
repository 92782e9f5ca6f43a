// Phase functions on the GPU (step 12, item 3): the raster applies the phase of each pixel's ray to the
// single scattering (g + (4 pi p(mu) - 1) E/(4 pi) T per vertex) and the reference does the same per
// ray, so a Henyey-Greenstein cloud matches the reference on every primitive; back-lit, its thin rim
// shines (the silver lining) many times brighter than with the isotropic phase while its thick core
// barely changes; front-lit it is darker.
#include "gpu_test.h"

#include "volume_scenes.h"

#include "core/enum_names.h"
#include "optics/reference.h"
#include "render/renderer.h"

#include <cmath>

using namespace nebel;

namespace {

// A noise blob 2.4 m across (optical diameter ~4 at k = 2), its centre at (1.1, 1.1, 1.1).
LatticeMesh blob() {
  return test::boxMesh({16, 16, 16}, 0.15, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 7.5, 20.0); });
}

// The camera 4 m from the blob; the sun behind it 8 degrees off the view axis (back-lit) or behind the
// camera (front-lit).
SceneDesc phaseScene(bool backLit, PhaseDesc phase, VolumePrimitive primitive, double k = 2.0) {
  const glm::dvec3 centre(1.1), eye = centre + glm::dvec3(0.0, 0.6, 4.0);
  SceneDesc s = test::volumeScene(eye, centre, {}, {}, VolumeMethod::Exact);
  VolumeDesc& v = s.volumes[0];
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = k;
  v.albedo = glm::vec3(0.95f);
  v.emission.knots = {0.0f};
  v.emission.values = {glm::vec3(0.0f)};
  v.absorption.knots = {0.0f};
  v.absorption.values = {0.0f};
  v.phase = phase;
  const glm::dvec3 axis = glm::normalize(centre - eye);  // the view direction
  const double a = 8.0 * M_PI / 180.0;
  const glm::dvec3 side = glm::normalize(glm::cross(axis, glm::dvec3(0.0, 1.0, 0.0)));
  const glm::dvec3 toSun = std::cos(a) * axis + std::sin(a) * glm::normalize(glm::cross(side, axis));
  s.sun.enabled = true;
  s.sun.direction = glm::vec3(backLit ? toSun : -toSun + glm::dvec3(0.0, 0.4, 0.0));
  s.sun.direction = glm::normalize(s.sun.direction);
  s.sun.intensity = 3.0f;
  s.ambient = glm::vec3(0.05f, 0.07f, 0.1f);
  s.image.background = glm::vec3(0.0f);
  s.quality.primitive = primitive;
  return s;
}

PhaseDesc hg(double g) { return {PhaseType::HenyeyGreenstein, g, 0.0, 1.0}; }

class Phase : public test::GpuTest {};

}  // namespace

TEST_F(Phase, HenyeyGreensteinMatchesTheReferenceOnEveryPrimitive) {
  const std::vector<LatticeMesh> meshes{blob()};
  for (const PhaseDesc& phase : {hg(0.85), PhaseDesc{PhaseType::TwoLobe, 0.8, -0.3, 0.7}})
    for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets}) {
      const SceneDesc s = phaseScene(true, phase, p);
      const ImageRGBA got = test::renderGpu(*ctx, s, nullptr, meshes);
      const ImageRGBA ref = renderReference(s, meshes);
      // The end-to-end budget of the isotropic cloud (test_cloud.cpp: the lighting's and the raster's
      // float error), relative above 1: the rim's radiance reaches ~10 here.
      const test::ImageDiff d = test::compareImages(got, ref, 2.0 / 255.0, true, true);
      std::printf("phase %d, %-7s: max %.2e rms %.2e\n", int(phase.type), std::string(enumName(p)).c_str(), d.maxAbs, d.rms);
      EXPECT_EQ(d.nonFinite, 0u);
      EXPECT_LE(d.maxAbs, 2.0 / 255.0) << enumName(p) << ": " << d.pixelsOver << " px over";
      if (HasFailure()) test::writeDiff("phase-" + std::string(enumName(p)), got, ref);
    }
}

TEST_F(Phase, BackLitTheRimShinesFrontLitTheCloudDarkens) {
  const std::vector<LatticeMesh> meshes{blob()};
  // Optically thick (k = 20: ~40 across), as cumulus are: the sun reaches its core's front only through it.
  auto render = [&](bool backLit, PhaseDesc phase) {
    return test::renderGpu(*ctx, phaseScene(backLit, phase, VolumePrimitive::Bricks, 20.0), nullptr, meshes);
  };
  const ImageRGBA iso = render(true, PhaseDesc{}), forward = render(true, hg(0.85));
  // The rim: pixels the cloud covers thinly (alpha 0.05..0.5); the core: opaque (alpha > 0.999).
  double rimIso = 0.0, rimHg = 0.0, coreIso = 0.0, coreHg = 0.0;
  int rim = 0, core = 0;
  for (int y = 0; y < iso.height; ++y)
    for (int x = 0; x < iso.width; ++x) {
      const float a = iso.at(x, y)[3];
      if (a > 0.05f && a < 0.5f) rimIso += iso.at(x, y)[1], rimHg += forward.at(x, y)[1], ++rim;
      if (a > 0.999f) coreIso += iso.at(x, y)[1], coreHg += forward.at(x, y)[1], ++core;
    }
  std::printf("back-lit: rim %d px, HG 0.85 / isotropic %.2f; core %d px, %.2f; rim / core with HG %.2f\n", rim,
              rimHg / rimIso, core, coreHg / coreIso, (rimHg / rim) / (coreHg / core));
  ASSERT_GT(rim, 20);
  ASSERT_GT(core, 20);
  // The sun 8 degrees off the view axis: 4 pi p = 0.2775 / (1.7225 - 1.7 cos 8)^1.5 ~ 22 for the rim's
  // single scattering.
  EXPECT_GT(rimHg / rimIso, 4.0) << "the silver lining";
  EXPECT_GT((rimHg / rim) / (coreHg / core), 1.5) << "the rim brighter than the core";
  EXPECT_LT(coreHg / coreIso, rimHg / rimIso / 2.0) << "the core, lit by multiple scattering, changes less";
  // Front-lit (scattering angle ~160 degrees: 4 pi p ~ 0.045), the cloud is darker with HG.
  const ImageRGBA isoFront = render(false, PhaseDesc{}), hgFront = render(false, hg(0.85));
  double sumIso = 0.0, sumHg = 0.0;
  for (size_t i = 0; i < isoFront.pixels.size(); i += 4) sumIso += isoFront.pixels[i + 1], sumHg += hgFront.pixels[i + 1];
  std::printf("front-lit: HG 0.85 / isotropic %.2f\n", sumHg / sumIso);
  EXPECT_LT(sumHg, 0.9 * sumIso);
}
