// The CPU reference renderer against closed forms and 1D quadrature, with hand-built lattice meshes.
#include "box_mesh.h"
#include "optics/reference.h"
#include "optics/shading.h"

#include <glm/gtc/matrix_transform.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

using namespace nebel;

namespace {

using test::boxTransform;
using test::constE;
using test::constRho;
using test::makeBox;
using test::slab;

SceneDesc baseScene() {
  SceneDesc s;
  s.image.width = 24;
  s.image.height = 16;
  s.image.background = glm::vec3(0.1f, 0.2f, 0.3f);
  s.camera.position = {0.3, 0.2, 5.0};
  s.camera.lookAt = {0.0, 0.0, 0.0};
  s.camera.fovYDeg = 40.0;
  s.camera.nearMetres = 0.1;
  s.camera.farMetres = 1000.0;
  return s;
}

VolumeDesc volume(TransferRGB e, TransferScalar rho, VolumeMethod m = VolumeMethod::Preintegrated) {
  VolumeDesc v;
  v.emission = std::move(e);
  v.absorption = std::move(rho);
  v.method = m;
  return v;
}

template <typename T, typename D>
D evalD(const PiecewiseLinear<T>& f, double s) {
  if (s <= f.knots.front()) return D(f.values.front());
  if (s >= f.knots.back()) return D(f.values.back());
  size_t i = 1;
  while (double(f.knots[i]) < s) ++i;
  double t = (s - f.knots[i - 1]) / (double(f.knots[i]) - f.knots[i - 1]);
  return D(f.values[i - 1]) + t * (D(f.values[i]) - D(f.values[i - 1]));
}

// 1D trapezoid of the optical model along a path where s goes linearly from s0 to s1 over L metres
// (O(h^2) even across kinks: 2e5 steps -> ~1e-10 relative).
SegmentResult quad1d(const TransferRGB& e, const TransferScalar& rho, double s0, double s1, double L) {
  const int N = 200000;
  double h = L / N, tau = 0, rPrev = evalD<float, double>(rho, s0);
  glm::dvec3 fPrev = evalD<glm::vec3, glm::dvec3>(e, s0), rad(0.0);
  for (int i = 1; i <= N; ++i) {
    double s = s0 + (s1 - s0) * double(i) / N;
    double r = evalD<float, double>(rho, s);
    tau += 0.5 * h * (r + rPrev);
    glm::dvec3 f = evalD<glm::vec3, glm::dvec3>(e, s) * std::exp(-tau);
    rad += 0.5 * h * (f + fPrev);
    rPrev = r;
    fPrev = f;
  }
  return {rad, tau};
}

double relErr(glm::dvec3 a, glm::dvec3 b) {
  double m = std::max({std::abs(b.x), std::abs(b.y), std::abs(b.z), 1e-300});
  glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z}) / m;
}

}  // namespace

// Uniform dense box: per pixel e / rho (1 - exp(-rho L)) + exp(-rho L) background, L from the
// analytic slab. Tolerance 2e-6 absolute: the image is float32 (values ~0.5: 3e-8 rounding); the
// margin covers grazing pixels, where L is ill-conditioned in the direction.
TEST(Reference, UniformSlabClosedForm) {
  SceneDesc s = baseScene();
  const glm::vec3 e(0.2f, 0.4f, 0.6f);
  const double rho = 0.7;
  s.volumes.push_back(volume(constE(e), constRho(float(rho))));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ImageRGBA img = renderReference(s, meshes);
  ASSERT_EQ(img.width, 24);
  Camera cam = Camera::fromDesc(s.camera, 24, 16);
  int inside = 0;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 24; ++i) {
      glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      double t0, t1, L = 0.0;
      if (slab(cam.eye, d, lo, hi, t0, t1)) L = (std::min(t1, 1000.0) - std::max(t0, 0.1)) * glm::length(d);
      inside += L > 0;
      double T = std::exp(-rho * L);
      glm::dvec3 expect = glm::dvec3(e) / rho * (1.0 - T) + T * glm::dvec3(s.image.background);
      const float* px = img.at(i, j);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(px[c], expect[c], 2e-6) << i << "," << j;
      EXPECT_NEAR(px[3], 1.0 - T, 2e-6);
    }
  EXPECT_GT(inside, 50);
}

// s = lattice x (linear, so the Kuhn interpolation is exact); piecewise transfer functions with knots
// inside; oblique ray. Against the 1D trapezoid: 1e-8 relative.
TEST(Reference, LinearRampAgainst1DQuadrature) {
  SceneDesc s = baseScene();
  TransferRGB e{{0.0f, 1.5f, 4.0f}, {glm::vec3(0.0f), glm::vec3(1.0f, 0.5f, 0.25f), glm::vec3(0.2f, 0.9f, 2.0f)}};
  TransferScalar rho{{0.5f, 2.5f, 3.5f}, {0.1f, 2.0f, 0.3f}};
  s.volumes.push_back(volume(e, rho));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(p.x); }, boxTransform(lo, hi))};
  ReferenceRenderer r(s, meshes);
  for (glm::dvec3 dir : {glm::dvec3(1.0, 0.13, -0.07), glm::dvec3(1.0, -0.4, 0.3), glm::dvec3(-1.0, 0.2, 0.1)}) {
    glm::dvec3 eye = glm::dvec3(dir.x > 0 ? -3.0 : 3.0, 0.05, 0.1);
    double t0, t1;
    ASSERT_TRUE(slab(eye, dir, lo, hi, t0, t1));
    auto sx = [&](double t) { return (eye.x + t * dir.x + 1.0) * 2.0; };  // lattice x = s
    SegmentResult expect = quad1d(e, rho, sx(t0), sx(t1), (t1 - t0) * glm::length(dir));
    SegmentResult got = r.traceMedia(eye, dir, 0.0, 100.0);
    EXPECT_LT(relErr(got.radiance, expect.radiance), 1e-8);
    EXPECT_NEAR(got.opticalDepth, expect.opticalDepth, 1e-8 * expect.opticalDepth);
  }
}

// Camera inside the volume: the media start at the near plane. Same closed form as the slab.
TEST(Reference, CameraInsideVolume) {
  SceneDesc s = baseScene();
  s.camera.position = {0.2, -0.1, 0.3};
  s.camera.lookAt = {0.0, 0.0, -5.0};
  s.camera.nearMetres = 0.05;
  const double rho = 1.3;
  s.volumes.push_back(volume(constE(glm::vec3(0.5f)), constRho(float(rho))));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ImageRGBA img = renderReference(s, meshes);
  Camera cam = Camera::fromDesc(s.camera, 24, 16);
  for (int j = 0; j < 16; j += 3)
    for (int i = 0; i < 24; i += 5) {
      glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      double t0, t1;
      ASSERT_TRUE(slab(cam.eye, d, lo, hi, t0, t1));
      ASSERT_LT(t0, 0.0);
      double L = (t1 - 0.05) * glm::length(d), T = std::exp(-rho * L);
      EXPECT_NEAR(img.at(i, j)[0], 0.5 / rho * (1 - T) + T * 0.1, 2e-6);
      EXPECT_NEAR(img.at(i, j)[3], 1 - T, 2e-6);
    }
}

// Rays exactly along a lattice edge, along the cells' main diagonal (through vertices, on the edge all
// 6 Kuhn tets share), through a vertex obliquely, and axis-parallel inside a plane u_y = u_z: finite,
// equal to the 1D quadrature (1e-8; s = linear field, exact in every tet), and continuous with rays
// 1e-7 lattice units away (1e-5 relative: the change is O(offset)).
TEST(Reference, DegenerateRaysThroughEdgesAndVertices) {
  SceneDesc s = baseScene();
  TransferRGB e{{0.0f, 3.0f, 12.0f}, {glm::vec3(0.1f), glm::vec3(1.0f, 0.4f, 0.2f), glm::vec3(0.3f, 1.0f, 2.0f)}};
  TransferScalar rho{{0.0f, 5.0f, 12.0f}, {0.2f, 1.5f, 0.5f}};
  s.volumes.push_back(volume(e, rho));
  glm::dmat4 W = boxTransform(glm::dvec3(-1.0), glm::dvec3(1.0));
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(0.5 * p.x + p.y + 1.5 * p.z); }, W)};
  ReferenceRenderer r(s, meshes);
  auto field = [](glm::dvec3 u) { return 0.5 * u.x + u.y + 1.5 * u.z; };
  struct RayL { glm::dvec3 o, d; };  // lattice-space origin and direction
  for (RayL ray : {RayL{{-2.0, 1.0, 2.0}, {1.0, 0.0, 0.0}}, RayL{{-1.0, -1.0, -1.0}, {1.0, 1.0, 1.0}},
                   RayL{{2.0 - 3.0, 2.0 - 1.5, 2.0 - 0.6}, {3.0, 1.5, 0.6}}, RayL{{-1.0, 1.5, 1.5}, {1.0, 0.0, 0.0}},
                   RayL{{4.0, 4.0, 7.0}, {0.0, 0.0, -1.0}}}) {
    glm::dvec3 eye = glm::dvec3(W * glm::dvec4(ray.o, 1.0)), dir = glm::dvec3(W * glm::dvec4(ray.d, 0.0));
    double t0, t1;
    ASSERT_TRUE(slab(ray.o, ray.d, glm::dvec3(0.0), glm::dvec3(4.0), t0, t1));
    SegmentResult expect =
        quad1d(e, rho, field(ray.o + t0 * ray.d), field(ray.o + t1 * ray.d), (t1 - t0) * glm::length(dir));
    SegmentResult got = r.traceMedia(eye, dir, 0.0, 1e3);
    ASSERT_TRUE(std::isfinite(got.radiance.x) && std::isfinite(got.opticalDepth));
    EXPECT_LT(relErr(got.radiance, expect.radiance), 1e-8) << ray.o.x << " " << ray.d.x;
    EXPECT_NEAR(got.opticalDepth, expect.opticalDepth, 1e-8 * expect.opticalDepth);
    for (glm::dvec3 mask : {glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1), glm::dvec3(1, 1, 1)}) {
      // towards the box centre, so rays along the outer edge stay inside
      glm::dvec3 off = 1e-7 * mask * glm::dvec3(ray.o.x < 2 ? 1 : -1, ray.o.y < 2 ? 1 : -1, ray.o.z < 2 ? 1 : -1);
      glm::dvec3 eye2 = glm::dvec3(W * glm::dvec4(ray.o + off, 1.0));
      SegmentResult n = r.traceMedia(eye2, dir, 0.0, 1e3);
      EXPECT_LT(relErr(n.radiance, got.radiance), 1e-5);
    }
  }
}

// Ground plane y = 0 through the middle of the box: media end at the ground hit, the ground behind.
TEST(Reference, GroundCutsVolume) {
  SceneDesc s = baseScene();
  s.camera.position = {0.4, 3.0, 4.0};
  s.ground.enabled = true;
  s.ground.heightMetres = 0.0;
  s.ground.albedo = glm::vec3(0.5f, 0.4f, 0.3f);
  s.ground.checkerMetres = 0.5;
  s.ambient = glm::vec3(0.8f);
  s.quality.skyMap = 0;  // the closed form below: the ground under the volume sees the whole sky
  const double rho = 0.9;
  const glm::vec3 e(0.3f, 0.2f, 0.1f);
  s.volumes.push_back(volume(constE(e), constRho(float(rho))));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ImageRGBA img = renderReference(s, meshes);
  Camera cam = Camera::fromDesc(s.camera, 24, 16);
  int cut = 0;
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 24; ++i) {
      glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      double hit = groundHitDepth(s, cam.eye, d);
      double tEnd = hit >= 0 ? hit : 1000.0;
      glm::dvec3 behind = hit >= 0 ? glm::dvec3(groundRadiance(s, cam.eye.x + hit * d.x, cam.eye.z + hit * d.z))
                                   : glm::dvec3(skyRadiance(s, glm::vec3(glm::normalize(d))));
      double t0, t1, L = 0;
      if (slab(cam.eye, d, lo, hi, t0, t1) && std::min(t1, tEnd) > t0) {
        L = (std::min(t1, tEnd) - t0) * glm::length(d);
        cut += t1 > tEnd;
      }
      double T = std::exp(-rho * L);
      glm::dvec3 expect = glm::dvec3(e) / rho * (1 - T) + T * behind;
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(i, j)[c], expect[c], 2e-6) << i << "," << j;
    }
  EXPECT_GT(cut, 10);  // the ground really cuts the box in many pixels
}

// The near plane clips the ground as `nebel render` does: with the eye 1 m above the ground looking
// 45 degrees down, every ground hit lies within 2 m (planar), so with near 8 the image is the one
// without ground (exactly: the same sky radiance per pixel), and with near 0.1 every pixel is ground.
TEST(Reference, NearPlaneClipsTheGroundAsTheGpuDoes) {
  SceneDesc s = baseScene();
  s.sky.enabled = true;
  s.camera.position = {0.0, 1.0, 0.0};
  s.camera.lookAt = {0.0, 0.0, -1.0};
  s.camera.fovYDeg = 30.0;
  s.image.width = 16;
  s.image.height = 12;
  SceneDesc noGround = s;
  s.ground.enabled = true;
  s.ground.albedo = glm::vec3(0.5f);
  s.camera.nearMetres = 8.0;
  noGround.camera.nearMetres = 8.0;
  ImageRGBA clipped = renderReference(s, {}), sky = renderReference(noGround, {});
  EXPECT_EQ(clipped.pixels, sky.pixels);
  s.camera.nearMetres = 0.1;
  Camera cam = Camera::fromDesc(s.camera, 16, 12);
  ImageRGBA ground = renderReference(s, {});
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 16; ++i) {
      const glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      const glm::dvec3 p = cam.eye + groundHitDepth(s, cam.eye, d) * d;
      EXPECT_EQ(ground.at(i, j)[0], float(groundRadiance(s, p.x, p.z).x)) << i << "," << j;
    }
}

// PCP (emission only): uniform box -> e x L + background, alpha 0; a linear ramp with linear e ->
// L x mean of e at both ends (1e-12: the exact trapezoid).
TEST(Reference, PcpEmissiveOnly) {
  SceneDesc s = baseScene();
  const glm::vec3 e(0.05f, 0.1f, 0.2f);
  s.volumes.push_back(volume(constE(e), constRho(50.0f), VolumeMethod::Pcp));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ImageRGBA img = renderReference(s, meshes);
  Camera cam = Camera::fromDesc(s.camera, 24, 16);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 24; ++i) {
      glm::dvec3 d = cam.rayDirection(i + 0.5, j + 0.5);
      double t0, t1, L = 0;
      if (slab(cam.eye, d, lo, hi, t0, t1)) L = (t1 - t0) * glm::length(d);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(i, j)[c], e[c] * L + s.image.background[c], 2e-6);
      EXPECT_EQ(img.at(i, j)[3], 0.0f);
    }
  SceneDesc s2 = baseScene();
  TransferRGB ramp{{0.0f, 4.0f}, {glm::vec3(0.0f), glm::vec3(4.0f, 2.0f, 1.0f)}};
  s2.volumes.push_back(volume(ramp, constRho(50.0f), VolumeMethod::Pcp));
  std::vector<LatticeMesh> m2{makeBox({5, 5, 5}, [](glm::ivec3 p) { return float(p.x); }, boxTransform(lo, hi))};
  ReferenceRenderer r(s2, m2);
  SegmentResult got = r.traceMedia({-5.0, 0.1, 0.2}, {1.0, 0.0, 0.0}, 0.0, 100.0);
  // s from 0 to 4 over 2 m: mean e = (2, 1, 0.5): radiance (4, 2, 1).
  EXPECT_LT(relErr(got.radiance, glm::dvec3(4.0, 2.0, 1.0)), 1e-12);
  EXPECT_EQ(got.opticalDepth, 0.0);
}

// Two volumes along the ray: front composited over back (1e-12 relative).
TEST(Reference, TwoVolumesComposite) {
  SceneDesc s = baseScene();
  s.volumes.push_back(volume(constE(glm::vec3(1.0f)), constRho(0.5f)));
  s.volumes.push_back(volume(constE(glm::vec3(0.5f, 2.0f, 1.0f)), constRho(2.0f)));
  std::vector<LatticeMesh> meshes{
      makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform({-1, -1, -3}, {1, 1, -1})),  // back
      makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform({-1, -1, 1}, {1, 1, 3}))};   // front
  ReferenceRenderer r(s, meshes);
  SegmentResult got = r.traceMedia({0.1, 0.2, 10.0}, {0.0, 0.0, -1.0}, 0.0, 100.0);
  SegmentResult front{glm::dvec3(0.5, 2.0, 1.0) / 2.0 * (1 - std::exp(-4.0)), 4.0};
  SegmentResult back{glm::dvec3(1.0) / 0.5 * (1 - std::exp(-1.0)), 1.0};
  SegmentResult expect = composite(front, back);
  EXPECT_LT(relErr(got.radiance, expect.radiance), 1e-12);
  EXPECT_NEAR(got.opticalDepth, 5.0, 1e-12);
  std::vector<RaySegment> segs = r.segments({0.1, 0.2, 10.0}, {0.0, 0.0, -1.0}, 0.0, 100.0);
  for (size_t k = 1; k < segs.size(); ++k) EXPECT_LE(segs[k - 1].t0, segs[k].t0);
  EXPECT_EQ(segs.front().volume, 1);
}

// Threads do not change the image; a far plane inside the box cuts the media.
TEST(Reference, DeterministicAndFarPlane) {
  SceneDesc s = baseScene();
  s.camera.farMetres = 4.8;
  s.volumes.push_back(volume(constE(glm::vec3(1.0f)), constRho(1.0f)));
  glm::dvec3 lo(-1.0), hi(1.0);
  std::vector<LatticeMesh> meshes{makeBox({5, 5, 5}, [](glm::ivec3) { return 1.0f; }, boxTransform(lo, hi))};
  ImageRGBA a = renderReference(s, meshes), b = renderReference(s, meshes);
  EXPECT_EQ(a.pixels, b.pixels);
  Camera cam = Camera::fromDesc(s.camera, 24, 16);
  glm::dvec3 d = cam.rayDirection(12.0 + 0.5, 8.0 + 0.5);
  double t0, t1;
  ASSERT_TRUE(slab(cam.eye, d, lo, hi, t0, t1));
  double L = (std::min(t1, 4.8) - t0) * glm::length(d), T = std::exp(-L);
  EXPECT_NEAR(a.at(12, 8)[0], (1 - T) + T * 0.1, 2e-6);
}
