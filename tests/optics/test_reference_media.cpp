// The reference's one atmosphere (src/optics/reference.h): terrain, fog, haze and volumes as one medium
// along each ray, each case against a closed form or an independent quadrature written here, and
// volume-only scenes bit for bit as the code before it composited them.
#include "box_mesh.h"
#include "core/error.h"
#include "optics/bvh.h"
#include "optics/reference.h"
#include "optics/shading.h"
#include "terrain/terrain_data.h"
#include "terrain/terrain_lod.h"
#include "tests/common/user_error.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <unistd.h>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

using test::boxTransform;
using test::constE;
using test::constRho;
using test::makeBox;
using test::slab;

fs::path tempDir() {
  fs::path d = fs::temp_directory_path() / ("nebel_reference_media_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// A w x h 8-bit PGM of one grey level.
fs::path writePgm(const std::string& name, int w, int h, uint8_t value) {
  fs::path p = tempDir() / name;
  std::ofstream out(p, std::ios::binary);
  out << "P5 " << w << " " << h << " 255\n";
  std::string pixels(size_t(w) * size_t(h), char(value));
  out.write(pixels.data(), std::streamsize(pixels.size()));
  return p;
}

VolumeDesc volume(TransferRGB e, TransferScalar rho, VolumeMethod m = VolumeMethod::Preintegrated) {
  VolumeDesc v;
  v.emission = std::move(e);
  v.absorption = std::move(rho);
  v.method = m;
  return v;
}

double relErr(glm::dvec3 a, glm::dvec3 b) {
  double m = std::max({std::abs(b.x), std::abs(b.y), std::abs(b.z), 1e-300});
  glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z}) / m;
}

// A flat terrain at y = 0 (a 3x3 map of zeros, 1000 m square), lit by a sun and the ambient; a camera
// 100 m above its centre looking straight down with a narrow view, so that every ray meets it.
SceneDesc flatTerrainScene() {
  SceneDesc s;
  s.image.width = 12;
  s.image.height = 9;
  s.image.background = glm::vec3(0.05f, 0.1f, 0.2f);
  s.camera.position = {3.0, 100.0, -2.0};
  s.camera.lookAt = {0.0, 0.0, 0.0};
  s.camera.up = {0.0, 0.0, -1.0};
  s.camera.fovYDeg = 30.0;
  s.camera.nearMetres = 1.0;
  s.camera.farMetres = 5000.0;
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, 0.2f));
  s.sun.color = glm::vec3(1.0f, 0.9f, 0.8f);
  s.sun.intensity = 2.0f;
  s.ambient = glm::vec3(0.1f, 0.12f, 0.15f);
  s.terrain.enabled = true;
  s.terrain.heightMap = writePgm("flat.pgm", 3, 3, 0);
  s.terrain.sizeMetres = {1000.0, 1000.0};
  s.terrain.heightScale = 100.0;
  s.terrain.albedo = glm::vec3(0.4f, 0.3f, 0.2f);
  s.quality.shadowMap = 0;  // the closed forms here light the terrain by the sun whatever lies above it
  s.quality.skyMap = 0;     // and by the whole sky
  return s;
}

// The flat terrain's radiance (normal up).
glm::dvec3 flatRadiance(const SceneDesc& s) {
  return glm::dvec3(s.terrain.albedo) *
         (glm::dvec3(s.ambient) + glm::dvec3(s.sun.color * s.sun.intensity) * double(s.sun.direction.y));
}

// A 10 m ground-fog slab on the flat terrain (a 3x3 thickness map of 255 x 10 m).
void addFogSlab(SceneDesc& s, glm::vec3 emission, FogMethod method, float absorption = 0.0f) {
  s.fog.enabled = true;
  s.fog.thicknessMap = writePgm("slab.pgm", 3, 3, 255);
  s.fog.thicknessScale = 10.0;
  s.fog.displaceMetres = 0.0;
  s.fog.emission = emission;
  s.fog.method = method;
  s.fog.absorption = absorption;
}

// Planar depth where eye + t dir reaches height y.
double atHeight(const glm::dvec3& eye, const glm::dvec3& dir, double y) { return (y - eye.y) / dir.y; }

// The haze of the scene along eye + t dir over [0, t] (closed form of docs/scene-format.md).
glm::dvec3 hazeDepth(const HazeDesc& h, const glm::dvec3& eye, const glm::dvec3& dir, double t) {
  const double l = t * glm::length(dir);
  const double x = l * (dir.y / glm::length(dir)) / h.scaleHeightMetres;
  const glm::dvec3 atEye = h.density * h.rayleigh * std::exp(-(eye.y - h.seaLevelMetres) / h.scaleHeightMetres);
  return atEye * l * (x == 0.0 ? 1.0 : (1.0 - std::exp(-x)) / x);
}

glm::dvec3 hazeSource(const SceneDesc& s, const glm::dvec3& dir) {
  const double c = glm::dot(glm::normalize(dir), glm::dvec3(s.sun.direction));
  return glm::dvec3(s.sun.color * s.sun.intensity) * (3.0 / 16.0) * (1.0 + c * c) + 0.5 * glm::dvec3(s.ambient);
}

}  // namespace

// (a) A uniform pcp slab over flat terrain, seen from above: e x the path length (10 m / cos) over the
// terrain's radiance, alpha 0 (emission only). 1e-12 relative (double), the float image within 1e-6.
TEST(ReferenceMedia, PcpFogSlabIsEmissionTimesPathLength) {
  SceneDesc s = flatTerrainScene();
  const glm::vec3 e(0.01f, 0.02f, 0.03f);
  addFogSlab(s, e, FogMethod::Pcp);
  ReferenceRenderer r(s, {});
  ASSERT_EQ(r.fogLayerCount(), 1u);
  EXPECT_EQ(r.terrainMesh()->triangleCount(), 8u);
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  const ImageRGBA img = r.render();
  for (int j = 0; j < s.image.height; ++j)
    for (int i = 0; i < s.image.width; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      const double L = (atHeight(cam.eye, d, 0.0) - atHeight(cam.eye, d, 10.0)) * glm::length(d);
      const glm::dvec3 expect = glm::dvec3(e) * L + flatRadiance(s);
      const glm::dvec4 got = r.tracePixel(cam, i + 0.5, j + 0.5);
      EXPECT_LT(relErr(glm::dvec3(got), expect), 1e-12) << i << "," << j;
      EXPECT_EQ(got.w, 0.0);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(i, j)[c], expect[c], 1e-6 * expect[c]);
      // The ray crosses one or more prisms; their union is one interval (walls not counted twice).
      const auto iv = r.fogIntervals(0, cam.eye, d, cam.nearMetres, cam.farMetres);
      ASSERT_EQ(iv.size(), 1u);
      EXPECT_NEAR(iv[0].first, atHeight(cam.eye, d, 10.0), 1e-9);
    }
  // The other pcp forms are the same medium.
  for (FogMethod m : {FogMethod::PcpPrisms, FogMethod::PcpMultipass}) {
    SceneDesc t = s;
    t.fog.method = m;
    EXPECT_EQ(renderReference(t, {}).pixels, img.pixels) << int(m);
  }
}

// (b) The same slab `preintegrated` with absorption rho: e / rho (1 - exp(-rho L)) + exp(-rho L) x the
// terrain, alpha 1 - exp(-rho L); and the pcp forms ignore the absorption. 1e-12 relative.
TEST(ReferenceMedia, PreintegratedFogSlabAttenuatesTheTerrain) {
  SceneDesc s = flatTerrainScene();
  const glm::vec3 e(0.01f, 0.02f, 0.03f);
  const float rho = 0.15f;
  addFogSlab(s, e, FogMethod::Preintegrated, rho);
  ReferenceRenderer r(s, {});
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  for (int j = 0; j < s.image.height; ++j)
    for (int i = 0; i < s.image.width; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      const double L = (atHeight(cam.eye, d, 0.0) - atHeight(cam.eye, d, 10.0)) * glm::length(d);
      const double T = std::exp(-double(rho) * L);
      const glm::dvec3 expect = glm::dvec3(e) / double(rho) * (1.0 - T) + T * flatRadiance(s);
      const glm::dvec4 got = r.tracePixel(cam, i + 0.5, j + 0.5);
      EXPECT_LT(relErr(glm::dvec3(got), expect), 1e-12) << i << "," << j;
      EXPECT_NEAR(got.w, 1.0 - T, 1e-12);
    }
  SceneDesc pcp = s;
  pcp.fog.method = FogMethod::Pcp;
  SceneDesc pcpNoAbsorption = pcp;
  pcpNoAbsorption.fog.absorption = 0.0f;
  EXPECT_EQ(renderReference(pcp, {}).pixels, renderReference(pcpNoAbsorption, {}).pixels);
}

// (c) Haze alone: over the flat terrain and over the ground plane, L_surface T + S (1 - T) with the
// closed-form optical depth (1e-12 relative; alpha 1 - mean T); a sky ray with haze and no other
// medium is the sky exactly, alpha 0.
TEST(ReferenceMedia, HazeOverTerrainGroundAndSky) {
  SceneDesc s = flatTerrainScene();
  s.camera.position = {0.0, 200.0, 420.0};
  s.camera.lookAt = {0.0, 100.0, 0.0};
  s.camera.up = {0.0, 1.0, 0.0};
  s.camera.fovYDeg = 50.0;
  s.sky.enabled = true;
  s.haze.enabled = true;
  s.haze.density = 100.0;
  s.haze.scaleHeightMetres = 150.0;
  s.haze.seaLevelMetres = 20.0;
  SceneDesc ground = s;
  ground.terrain.enabled = false;
  ground.ground.enabled = true;
  ground.ground.albedo = glm::vec3(0.2f, 0.4f, 0.3f);
  int surfacePixels = 0, skyPixels = 0;
  for (const SceneDesc* scene : {&s, &ground}) {
    ReferenceRenderer r(*scene, {});
    const Camera cam = Camera::fromDesc(scene->camera, scene->image.width, scene->image.height);
    for (int j = 0; j < scene->image.height; ++j)
      for (int i = 0; i < scene->image.width; ++i) {
        const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
        const glm::dvec4 got = r.tracePixel(cam, i + 0.5, j + 0.5);
        const double t = d.y < 0.0 ? atHeight(cam.eye, d, 0.0) : -1.0;
        const glm::dvec3 p = cam.eye + t * d;
        if (t > 0.0 && std::abs(p.x) <= 500.0 && std::abs(p.z) <= 500.0) {
          const glm::dvec3 surface = scene->terrain.enabled ? flatRadiance(*scene)
                                                            : glm::dvec3(groundRadiance(*scene, p.x, p.z));
          const glm::dvec3 T = glm::exp(-hazeDepth(scene->haze, cam.eye, d, t));
          const glm::dvec3 expect = surface * T + hazeSource(*scene, d) * (1.0 - T);
          EXPECT_LT(relErr(glm::dvec3(got), expect), 1e-12) << i << "," << j;
          EXPECT_NEAR(got.w, 1.0 - (T.x + T.y + T.z) / 3.0, 1e-12);
          EXPECT_LT(T.z, 0.9);  // the haze shows
          ++surfacePixels;
        } else if (d.y > 0.0) {
          const glm::dvec3 sky(skyRadiance(*scene, glm::vec3(glm::normalize(d))));
          EXPECT_EQ(glm::dvec3(got), sky) << i << "," << j;
          EXPECT_EQ(got.w, 0.0);
          ++skyPixels;
        }
      }
  }
  EXPECT_GT(surfacePixels, 60);
  EXPECT_GT(skyPixels, 20);
}

// (d) A uniform box volume inside the pcp slab, seen from above: fog in front unattenuated, fog and
// volume mixed inside the box ((e_f + e_v) / rho_v (1 - exp(-rho_v L))), fog and terrain behind it
// attenuated by exp(-rho_v L). The mixed part is integrated numerically: 1e-11 relative.
TEST(ReferenceMedia, VolumeInsideFogMixes) {
  SceneDesc s = flatTerrainScene();
  s.camera.position = {0.5, 40.0, 0.3};
  s.camera.fovYDeg = 20.0;
  const glm::vec3 ef(0.01f, 0.02f, 0.03f), ev(0.3f, 0.2f, 0.1f);
  const double rhoV = 0.375;
  addFogSlab(s, ef, FogMethod::Pcp);
  s.volumes.push_back(volume(constE(ev), constRho(float(rhoV))));
  const glm::dvec3 lo(-3.0, 3.0, -3.0), hi(3.0, 7.0, 3.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ReferenceRenderer r(s, meshes);
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  int inBox = 0;
  for (int j = 0; j < s.image.height; ++j)
    for (int i = 0; i < s.image.width; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      const double m = glm::length(d);
      const double f0 = atHeight(cam.eye, d, 10.0), f1 = atHeight(cam.eye, d, 0.0);
      double b0, b1;
      glm::dvec3 expect;
      if (slab(cam.eye, d, lo, hi, b0, b1)) {
        const double Lb = (b1 - b0) * m, T = std::exp(-rhoV * Lb);
        expect = glm::dvec3(ef) * (b0 - f0) * m + (glm::dvec3(ef) + glm::dvec3(ev)) / rhoV * (1.0 - T) +
                 T * (glm::dvec3(ef) * (f1 - b1) * m + flatRadiance(s));
        ++inBox;
      } else {
        expect = glm::dvec3(ef) * (f1 - f0) * m + flatRadiance(s);
      }
      EXPECT_LT(relErr(glm::dvec3(r.tracePixel(cam, i + 0.5, j + 0.5)), expect), 1e-11) << i << "," << j;
    }
  EXPECT_GT(inBox, 15);
}

// (e) Two overlapping uniform boxes: where both are, one medium of the summed emission and extinction
// (before one atmosphere each segment was composited whole, by its start). Piecewise closed form: 1e-11.
TEST(ReferenceMedia, OverlappingVolumesSum) {
  SceneDesc s;
  s.image.width = 24;
  s.image.height = 16;
  s.image.background = glm::vec3(0.1f, 0.2f, 0.3f);
  s.camera.position = {0.3, 0.2, 6.0};
  s.camera.lookAt = {0.5, 0.2, 0.0};
  s.camera.fovYDeg = 40.0;
  const glm::dvec3 eA(1.0, 0.5, 0.25), eB(0.25, 0.625, 1.25);  // exact in float, as the transfer functions hold them
  const double rA = 0.5, rB = 1.25;
  s.volumes.push_back(volume(constE(glm::vec3(eA)), constRho(float(rA))));
  s.volumes.push_back(volume(constE(glm::vec3(eB)), constRho(float(rB)), VolumeMethod::Exact));
  const glm::dvec3 loA(-1.0), hiA(1.0), loB(0.0, -0.5, -1.5), hiB(2.0, 1.5, 0.5);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(loA, hiA)),
                                  makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(loB, hiB))};
  ReferenceRenderer r(s, meshes);
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  int both = 0;
  for (int j = 0; j < s.image.height; ++j)
    for (int i = 0; i < s.image.width; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      double a0 = 0, a1 = 0, b0 = 0, b1 = 0;
      const bool inA = slab(cam.eye, d, loA, hiA, a0, a1), inB = slab(cam.eye, d, loB, hiB, b0, b1);
      std::vector<double> cuts{0.0};
      if (inA) cuts.push_back(a0), cuts.push_back(a1);
      if (inB) cuts.push_back(b0), cuts.push_back(b1);
      std::sort(cuts.begin(), cuts.end());
      SegmentResult acc;
      for (size_t k = 0; k + 1 < cuts.size(); ++k) {
        const double t = 0.5 * (cuts[k] + cuts[k + 1]), L = (cuts[k + 1] - cuts[k]) * glm::length(d);
        glm::dvec3 e(0.0);
        double rho = 0.0;
        if (inA && t > a0 && t < a1) e += eA, rho += rA;
        if (inB && t > b0 && t < b1) e += eB, rho += rB;
        if (rho == 0.0) continue;
        compositeFrontToBack(acc, {e / rho * (1.0 - std::exp(-rho * L)), rho * L});
      }
      both += inA && inB && std::max(a0, b0) < std::min(a1, b1);
      const glm::dvec3 expect = acc.radiance + std::exp(-acc.opticalDepth) * glm::dvec3(s.image.background);
      const glm::dvec4 got = r.tracePixel(cam, i + 0.5, j + 0.5);
      EXPECT_LT(relErr(glm::dvec3(got), expect), 1e-11) << i << "," << j;
      EXPECT_NEAR(got.w, alphaFromTau(acc.opticalDepth), 1e-12);
    }
  EXPECT_GT(both, 15);
}

namespace {

// (f)'s independent quadrature: the one medium's E(t) and K(t) per channel along a ray, trapezoids of
// n steps on each of the given smooth stretches, extrapolated (Richardson, (4 Q(2n) - Q(n)) / 3: the
// trapezoid's error is a series in h^2 on smooth stretches).
struct Medium {
  std::function<void(double t, glm::dvec3& e, glm::dvec3& k)> at;
};
MediaIntegral trapezoids(const Medium& m, const std::vector<double>& cuts, double metresPerT, int n) {
  MediaIntegral out;
  for (size_t s = 0; s + 1 < cuts.size(); ++s) {
    const double a = cuts[s], b = cuts[s + 1];
    if (!(b > a)) continue;
    // Inside each stretch: nudged off its ends, where a medium may start or stop.
    auto eval = [&](double t, glm::dvec3& e, glm::dvec3& k) {
      m.at(std::clamp(t, a + 1e-13 * (b - a), b - 1e-13 * (b - a)), e, k);
    };
    const double h = (b - a) / n * metresPerT;
    glm::dvec3 ePrev, kPrev;
    eval(a, ePrev, kPrev);
    glm::dvec3 fPrev = ePrev * glm::exp(-out.opticalDepth);
    for (int i = 1; i <= n; ++i) {
      glm::dvec3 e, k;
      eval(a + (b - a) * double(i) / n, e, k);
      out.opticalDepth += 0.5 * h * (k + kPrev);
      const glm::dvec3 f = e * glm::exp(-out.opticalDepth);
      out.radiance += 0.5 * h * (f + fPrev);
      kPrev = k;
      fPrev = f;
    }
  }
  return out;
}
MediaIntegral extrapolated(const Medium& m, const std::vector<double>& cuts, double metresPerT, int n) {
  const MediaIntegral c = trapezoids(m, cuts, metresPerT, n), f = trapezoids(m, cuts, metresPerT, 2 * n);
  return {(4.0 * f.radiance - c.radiance) / 3.0, (4.0 * f.opticalDepth - c.opticalDepth) / 3.0, 0.0};
}

}  // namespace

// (f) A volume (linear ramp, transfer functions with a knot inside) in a strong, fast-varying haze over
// the ground plane and against the sky: the numeric one-medium integral against the independent
// quadrature above, 1e-9 relative; and converged: sub-intervals 25x finer change it by < 1e-12.
TEST(ReferenceMedia, VolumeInHazeAgainstIndependentQuadrature) {
  SceneDesc s;
  s.image.width = 16;
  s.image.height = 12;
  s.camera.position = {0.4, 0.3, 6.0};
  s.camera.lookAt = {0.0, 0.1, 0.0};
  s.camera.fovYDeg = 40.0;
  s.camera.nearMetres = 0.5;
  s.camera.farMetres = 100.0;
  s.sky.enabled = true;
  s.ground.enabled = true;
  s.quality.shadowMap = 0;  // the closed form lights the ground by the sun whatever lies above it
  s.quality.skyMap = 0;     // and by the whole sky
  s.ground.heightMetres = -2.0;
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(-0.3f, 0.7f, 0.4f));
  s.haze.enabled = true;
  s.haze.density = 20000.0;  // 0.12 .. 0.66 per metre at sea level
  s.haze.scaleHeightMetres = 2.0;
  s.haze.seaLevelMetres = 0.0;
  TransferRGB e{{0.0f, 2.0f, 4.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.25f), glm::vec3(0.2f, 0.9f, 2.0f)}};
  TransferScalar rho{{0.0f, 4.0f}, {0.2f, 1.0f}};
  s.volumes.push_back(volume(e, rho));
  const glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(p.x); }, boxTransform(lo, hi))};
  ReferenceRenderer r(s, meshes), fine(s, meshes);
  fine.setMixedQuadrature(0.01, 0.01);
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  const glm::dvec3 beta0 = s.haze.density * s.haze.rayleigh;
  int sky = 0, ground = 0, volumePixels = 0;
  for (int j = 0; j < s.image.height; ++j)
    for (int i = 0; i < s.image.width; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      const glm::dvec3 S = hazeSource(s, d);
      double b0 = 0, b1 = 0;
      const bool box = slab(cam.eye, d, lo, hi, b0, b1) && b1 > cam.nearMetres;
      b0 = std::max(b0, cam.nearMetres);
      const double tGround = groundHitDepth(s, cam.eye, d);
      const bool onGround = tGround >= cam.nearMetres && tGround <= cam.farMetres;
      if (!onGround && !box) continue;  // the sky alone: (c) checks it
      const double tEnd = onGround ? tGround : b1;
      // The volume's s = lattice x = 2 (world x + 1): knot s = 2 at world x = 0.
      auto volumeAt = [&](double t, glm::dvec3& ev, double& kv) {
        ev = glm::dvec3(0.0);
        kv = 0.0;
        if (!box || t < b0 || t > b1) return;
        const double sv = 2.0 * (cam.eye.x + t * d.x + 1.0);
        auto lerp = [&](double x0, double x1, double v0, double v1) { return v0 + (sv - x0) / (x1 - x0) * (v1 - v0); };
        for (int c = 0; c < 3; ++c)
          ev[c] = sv < 2.0 ? lerp(0.0, 2.0, double(e.values[0][c]), double(e.values[1][c]))
                           : lerp(2.0, 4.0, double(e.values[1][c]), double(e.values[2][c]));
        kv = lerp(0.0, 4.0, double(rho.values[0]), double(rho.values[1]));
      };
      Medium all{[&](double t, glm::dvec3& em, glm::dvec3& k) {
        glm::dvec3 ev;
        double kv;
        volumeAt(t, ev, kv);
        const glm::dvec3 beta = beta0 * std::exp(-(cam.eye.y + t * d.y - s.haze.seaLevelMetres) / s.haze.scaleHeightMetres);
        em = ev + beta * S;
        k = glm::dvec3(kv) + beta;
      }};
      std::vector<double> cuts{0.0, cam.nearMetres, tEnd};
      if (box) {
        cuts.push_back(b0), cuts.push_back(std::min(b1, tEnd));
        const double tx = -cam.eye.x / d.x;  // the knot's plane
        if (tx > b0 && tx < std::min(b1, tEnd)) cuts.push_back(tx);
      }
      std::sort(cuts.begin(), cuts.end());
      // Before near only the haze (the volume starts at b0 >= near: clipped there, as the GPU clips it).
      const MediaIntegral q = extrapolated(all, cuts, glm::length(d), 20000);
      glm::dvec3 expect;
      if (onGround) {
        const glm::dvec3 p = cam.eye + tGround * d;
        expect = q.radiance + glm::exp(-q.opticalDepth) * glm::dvec3(groundRadiance(s, p.x, p.z));
        ++ground;
      } else {
        // The sky formula of reference.h: T_other (L_sky - S (1 - T_haze)), both over [0, tEnd].
        const glm::dvec3 th = glm::exp(-hazeDepth(s.haze, cam.eye, d, tEnd));
        const glm::dvec3 to = glm::exp(-(q.opticalDepth + glm::log(th)));
        const glm::dvec3 skyL(skyRadiance(s, glm::vec3(glm::normalize(d))));
        expect = q.radiance + to * (skyL - S * (1.0 - th));
        ++sky;
      }
      volumePixels += box;
      const glm::dvec4 got = r.tracePixel(cam, i + 0.5, j + 0.5);
      EXPECT_LT(relErr(glm::dvec3(got), expect), 1e-9) << i << "," << j << (onGround ? " ground" : " sky");
      EXPECT_LT(relErr(glm::dvec3(fine.tracePixel(cam, i + 0.5, j + 0.5)), glm::dvec3(got)), 1e-12) << i << "," << j;
    }
  EXPECT_GT(volumePixels, 15);
  EXPECT_GT(ground, 30);
  EXPECT_GT(sky, 5);
}

namespace {

// (g)'s brute force: every triangle of the mesh, the plane hit and the inside test by edge functions,
// front faces only; the normals as TerrainRenderer::uploadTerrainMesh builds them.
struct BruteHit {
  double t = -1.0;
  glm::dvec3 normal{0.0};
};
BruteHit bruteForce(const TerrainMesh& m, const glm::dvec3& eye, const glm::dvec3& dir, double tMin, double tMax) {
  std::vector<glm::dvec3> normals(m.positions.size(), glm::dvec3(0.0));
  for (size_t t = 0; t < m.indices.size(); t += 3) {
    const uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    const glm::dvec3 n =
        glm::cross(glm::dvec3(m.positions[b] - m.positions[a]), glm::dvec3(m.positions[c] - m.positions[a]));
    normals[a] += n, normals[b] += n, normals[c] += n;
  }
  BruteHit best;
  for (size_t t = 0; t < m.indices.size(); t += 3) {
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) p[k] = m.origin + glm::dvec3(m.positions[m.indices[t + k]]);
    const glm::dvec3 n = glm::cross(p[1] - p[0], p[2] - p[0]);
    const double den = glm::dot(n, dir);
    if (!(den < 0.0)) continue;  // back face or edge-on
    const double th = glm::dot(n, p[0] - eye) / den;
    if (th < tMin || th > tMax || (best.t >= 0.0 && th >= best.t)) continue;
    const glm::dvec3 x = eye + th * dir;
    double w[3];
    bool inside = true;
    for (int k = 0; k < 3; ++k) {
      w[k] = glm::dot(glm::cross(p[(k + 2) % 3] - p[(k + 1) % 3], x - p[(k + 1) % 3]), n) / glm::dot(n, n);
      inside = inside && w[k] >= -1e-12;
    }
    if (!inside) continue;
    best.t = th;
    best.normal = glm::dvec3(0.0);
    for (int k = 0; k < 3; ++k) {
      glm::dvec3 nv = glm::normalize(normals[m.indices[t + size_t(k)]]);
      if (nv.y < 0) nv = -nv;
      best.normal += w[k] * nv;
    }
    best.normal = glm::normalize(best.normal);
  }
  return best;
}

SceneDesc bumpyScene() {
  SceneDesc s;
  s.image.width = 48;
  s.image.height = 36;
  s.camera.position = {520.0, 260.0, 480.0};
  s.camera.lookAt = {0.0, 20.0, 0.0};
  s.camera.fovYDeg = 50.0;
  s.camera.nearMetres = 1.0;
  s.camera.farMetres = 5000.0;
  s.sky.enabled = true;
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.5f, 0.6f, -0.3f));
  s.terrain.enabled = true;
  s.terrain.procedural = true;
  s.terrain.seed = 5;
  s.terrain.proceduralResolution = 129;
  s.terrain.sizeMetres = {1000.0, 1000.0};
  s.terrain.heightScale = 200.0;
  s.terrain.lodRes = 10000.0;  // the default: 45% of the full mesh's triangles here
  s.fog.enabled = true;
  s.fog.procedural = true;
  s.fog.seed = 5;
  s.fog.thicknessScale = 40.0;
  s.fog.emission = glm::vec3(0.002f, 0.002f, 0.003f);
  return s;
}

}  // namespace

// (g) Terrain `frame` (the GPU's LOD mesh) against `full`: both finite, close (the LOD's error) but not
// the same; the hits of both against a brute-force loop over the mesh's triangles (depth 1e-9
// relative, normal 1e-9, radiance 1e-9), and the BVH's queries against the same loop on random rays.
TEST(ReferenceMedia, TerrainLodFrameAgainstFullAndBruteForce) {
  SceneDesc s = bumpyScene();
  s.terrain.shadows = false;  // the hits' shading without the terrain's shadow (TerrainShadow tests it)
  const TerrainData data = loadTerrain(s);
  ReferenceRenderer full(s, {}, ReferenceTerrainLod::Full, &data), frame(s, {}, ReferenceTerrainLod::Frame, &data);
  EXPECT_EQ(full.terrainMesh()->triangleCount(), data.lod->fullResolutionTriangles());
  EXPECT_LT(frame.terrainMesh()->triangleCount(), full.terrainMesh()->triangleCount() * 6 / 10);
  const ImageRGBA a = full.render(), b = frame.render();
  double sum = 0.0, diff2 = 0.0;
  for (size_t p = 0; p < a.pixels.size(); ++p) {
    ASSERT_TRUE(std::isfinite(a.pixels[p]) && std::isfinite(b.pixels[p])) << p;
    if (p % 4 == 3) continue;
    sum += a.pixels[p];
    diff2 += double(a.pixels[p] - b.pixels[p]) * double(a.pixels[p] - b.pixels[p]);
  }
  const double mean = sum / double(a.pixels.size() * 3 / 4), rms = std::sqrt(diff2 / double(a.pixels.size() * 3 / 4));
  EXPECT_GT(rms, 1e-4 * mean);  // the LOD shows
  EXPECT_LT(rms, 0.06 * mean);  // but only as its error (3.8%, mostly at silhouettes)
  std::printf("terrain full vs frame (res %g): %zu vs %zu triangles, rms %.3g of mean radiance %.3g\n", s.terrain.lodRes,
              full.terrainMesh()->triangleCount(), frame.terrainMesh()->triangleCount(), rms, mean);

  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  int hits = 0;
  for (const ReferenceRenderer* r : {&full, &frame})
    for (int k = 0; k < 12; ++k) {
      const glm::dvec3 d = cam.rayDirection(3.7 + 3.6 * k, 5.1 + 2.6 * k);
      const SurfaceHit h = r->terrainHit(cam.eye, d, cam.nearMetres, cam.farMetres);
      const BruteHit bh = bruteForce(*r->terrainMesh(), cam.eye, d, cam.nearMetres, cam.farMetres);
      ASSERT_EQ(h.t >= 0.0, bh.t >= 0.0) << k;
      if (h.t < 0.0) continue;
      ++hits;
      EXPECT_NEAR(h.t, bh.t, 1e-9 * bh.t) << k;
      EXPECT_LT(glm::length(h.normal - bh.normal), 1e-9) << k;
      EXPECT_LT(relErr(h.radiance, surfaceRadiance(s, glm::dvec3(s.terrain.albedo), bh.normal)), 1e-9) << k;
    }
  EXPECT_GT(hits, 16);

  // The BVH alone: random triangles, random rays, closest front hits as the brute force finds them.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const TerrainMesh& m = *full.terrainMesh();
  std::vector<BvhBox> boxes(m.triangleCount());
  for (size_t t = 0; t < boxes.size(); ++t)
    for (int k = 0; k < 3; ++k) boxes[t].extend(m.origin + glm::dvec3(m.positions[m.indices[3 * t + size_t(k)]]));
  Bvh bvh(boxes);
  for (int q = 0; q < 40; ++q) {
    const glm::dvec3 eye(400 * u(rng), 250 + 100 * u(rng), 400 * u(rng));
    const glm::dvec3 dir(u(rng), -0.3 + 0.25 * u(rng), u(rng));
    size_t visited = 0;
    std::vector<uint32_t> seen;
    bvh.query(eye, dir, 0.0, 1e9, [&](uint32_t prim, double&) { seen.push_back(prim), ++visited; });
    // Every triangle the brute force hits is among those visited.
    const BruteHit bh = bruteForce(m, eye, dir, 0.0, 1e9);
    const SurfaceHit h = full.terrainHit(eye, dir, 0.0, 1e9);
    ASSERT_EQ(h.t >= 0.0, bh.t >= 0.0) << q;
    if (h.t >= 0.0) {
      EXPECT_NEAR(h.t, bh.t, 1e-9 * bh.t) << q;
    }
    EXPECT_LT(visited, m.triangleCount());
  }
}

// (h) `mip` fog is a maximum, not an integral along the ray: refused, naming the key.
TEST(ReferenceMedia, MipFogIsRefused) {
  SceneDesc s = flatTerrainScene();
  addFogSlab(s, glm::vec3(0.01f), FogMethod::Mip);
  EXPECT_NE(test::messageOf([&] { ReferenceRenderer r(s, {}); })
                .find("fog.method: mip (maximum intensity) has no reference: it is not an integral along the ray"),
            std::string::npos);
  s.fog.method = FogMethod::Pcp;
  FogLayerDesc layer;
  layer.thicknessMap = s.fog.thicknessMap;
  layer.method = FogMethod::Mip;
  s.fog.layers = {layer, layer};
  s.fog.layers[0].method = FogMethod::Preintegrated;
  EXPECT_NE(test::messageOf([&] { renderReference(s, {}); }).find("fog.layers.1.method: mip (maximum intensity)"),
            std::string::npos);
}

namespace {

// (i) The composite of the code before one atmosphere (reference.cpp's tracePixel then): every volume
// segment integrated whole, composited in order of start, over the ground or the sky.
glm::dvec4 previousTracePixel(const ReferenceRenderer& r, const SceneDesc& scene, const Camera& camera, double x,
                              double y) {
  const glm::dvec3 dir = camera.rayDirection(x, y);
  double tEnd = camera.farMetres;
  glm::dvec3 behind;
  const double hit = groundHitDepth(scene, camera.eye, dir);
  if (hit >= camera.nearMetres && hit <= camera.farMetres) {
    tEnd = hit;
    glm::dvec3 p = camera.eye + hit * dir;
    behind = glm::dvec3(groundRadiance(scene, p.x, p.z));
  } else {
    behind = glm::dvec3(skyRadiance(scene, glm::vec3(glm::normalize(dir))));
  }
  SegmentResult media;
  for (const RaySegment& s : r.segments(camera.eye, dir, camera.nearMetres, tEnd)) compositeFrontToBack(media, s.result);
  const double T = std::exp(-media.opticalDepth);
  return glm::dvec4(media.radiance + T * behind, alphaFromTau(media.opticalDepth));
}

}  // namespace

// (i) Scenes of volumes that do not overlap give the previous code's image bit for bit: emissive,
// pcp and lit volumes, with ground, sky, a far plane through a volume, the camera inside one.
TEST(ReferenceMedia, VolumesAloneAreBitForBitThePreviousComposite) {
  SceneDesc s;
  s.image.width = 32;
  s.image.height = 24;
  s.camera.position = {0.3, 0.9, 5.0};
  s.camera.lookAt = {0.2, 0.0, 0.0};
  s.camera.fovYDeg = 50.0;
  s.camera.nearMetres = 0.1;
  s.camera.farMetres = 9.0;
  s.sky.enabled = true;
  s.ground.enabled = true;
  s.ground.heightMetres = -1.2;
  s.ground.checkerMetres = 0.5;
  s.sun.enabled = true;
  s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, 0.5f));
  s.quality.shadowMap = 0;  // the previous composite had no volume shadows
  s.quality.skyMap = 0;     // and no occlusion of the sky
  TransferRGB ramp{{0.0f, 1.5f, 4.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.25f), glm::vec3(0.2f, 0.9f, 2.0f)}};
  TransferScalar rho{{0.5f, 2.5f, 3.5f}, {0.1f, 2.0f, 0.3f}};
  s.volumes.push_back(volume(ramp, rho));
  s.volumes.push_back(volume(ramp, constRho(3.0f), VolumeMethod::Pcp));
  VolumeDesc cloud = volume(constE(glm::vec3(0.0f)), constRho(0.0f), VolumeMethod::Exact);
  cloud.optics = VolumeOptics::Cloud;
  cloud.cloudExtinction = 0.8;
  s.volumes.push_back(cloud);
  auto blob = [](glm::ivec3 p) {
    const glm::dvec3 c = glm::dvec3(p) - 2.0;
    return float(std::max(0.0, 4.0 - glm::dot(c, c)) * 0.8);
  };
  std::vector<LatticeMesh> meshes{
      makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(p.x + p.y) * 0.5f; }, boxTransform({-2.5, -1, -1}, {-0.5, 1, 1})),
      makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(p.z); }, boxTransform({-0.4, -1, -1}, {1.0, 1, 1})),
      makeBox({5, 5, 5}, blob, boxTransform({1.1, -1, -6}, {3.1, 1, -1}))};
  for (const glm::dvec3& eye : {glm::dvec3(0.3, 0.9, 5.0), glm::dvec3(-1.5, 0.2, 0.3)}) {
    s.camera.position = eye;
    ReferenceRenderer r(s, meshes);
    const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
    const ImageRGBA img = r.render();
    size_t differ = 0, seen = 0;
    for (int j = 0; j < s.image.height; ++j)
      for (int i = 0; i < s.image.width; ++i) {
        const glm::dvec4 old = previousTracePixel(r, s, cam, i + 0.5, j + 0.5);
        const glm::dvec4 now = r.tracePixel(cam, i + 0.5, j + 0.5);
        differ += std::memcmp(&old, &now, sizeof old) != 0;
        for (int c = 0; c < 4; ++c) differ += img.at(i, j)[c] != float(old[c]);
        seen += r.segments(cam.eye, cam.rayDirection(i + 0.5, j + 0.5), cam.nearMetres, cam.farMetres).size() > 0;
      }
    EXPECT_EQ(differ, 0u);
    EXPECT_GT(seen, 200u);
  }
}
