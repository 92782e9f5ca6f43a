// Camera maths against the pinhole model: pixel centres, row 0 at the top, planar depth, projection.
#include "core/camera.h"
#include "core/error.h"

#include <gtest/gtest.h>

using namespace nebel;

namespace {
CameraDesc desc() {
  CameraDesc d;
  d.position = {0, 0, 10};
  d.lookAt = {0, 0, 0};
  d.fovYDeg = 90;
  d.nearMetres = 1;
  d.farMetres = 100;
  return d;
}
}  // namespace

TEST(Camera, CentreRayIsTheViewAxisAndRowZeroIsTop) {
  Camera c = Camera::fromDesc(desc(), 4, 2);
  glm::dvec3 centre = c.rayDirection(2.0, 1.0);
  EXPECT_NEAR(glm::length(centre - glm::dvec3(0, 0, -1)), 0.0, 1e-15);
  // fov 90: the top edge is at 45 degrees up; pixel (0,0)'s centre is half a pixel inside.
  glm::dvec3 topLeft = c.rayDirection(0.5, 0.5);
  EXPECT_NEAR(topLeft.y, 0.5, 1e-15);   // 1 - 2 * 0.5 / 2
  EXPECT_NEAR(topLeft.x, -1.5, 1e-15);  // (2 * 0.5 / 4 - 1) * aspect 2
  EXPECT_NEAR(glm::dot(topLeft, c.forward), 1.0, 1e-15);  // planar depth parameter
}

TEST(Camera, ProjectionMapsNearToOneAndFarToZero) {
  Camera c = Camera::fromDesc(desc(), 4, 4);
  glm::dmat4 m = c.clipFromView();
  glm::dvec4 pn = m * glm::dvec4(0, 0, -1, 1);
  glm::dvec4 pf = m * glm::dvec4(0, 0, -100, 1);
  EXPECT_NEAR(pn.z / pn.w, 1.0, 1e-12);
  EXPECT_NEAR(pf.z / pf.w, 0.0, 1e-12);
  // A point on the ray through a pixel centre projects to that pixel centre (y down in Vulkan).
  glm::dvec3 dir = c.rayDirection(0.5, 0.5);
  glm::dvec4 clip = m * c.viewFromWorldRelative() * glm::dvec4(dir * 7.0, 1.0);
  EXPECT_NEAR((clip.x / clip.w * 0.5 + 0.5) * 4, 0.5, 1e-12);
  EXPECT_NEAR((clip.y / clip.w * 0.5 + 0.5) * 4, 0.5, 1e-12);
}

TEST(Camera, RejectsDegenerateCameras) {
  CameraDesc d = desc();
  d.up = {0, 0, 1};  // along the view direction
  EXPECT_THROW(Camera::fromDesc(d, 4, 4), UserError);
  d = desc();
  d.fovYDeg = 180;
  EXPECT_THROW(Camera::fromDesc(d, 4, 4), UserError);
  EXPECT_THROW(Camera::fromDesc(desc(), 0, 4), UserError);
}

TEST(Camera, OrbitTurnsAboutLookAtAroundUp) {
  CameraDesc d = desc();
  CameraDesc o = Camera::orbit(d, 90);
  EXPECT_NEAR(o.position.x, 10.0, 1e-12);
  EXPECT_NEAR(o.position.z, 0.0, 1e-12);
  EXPECT_EQ(o.lookAt, d.lookAt);
}

TEST(Camera, FovYDegIsTheDescriptionsAndFrustumPlanesBoundTheImage) {
  CameraDesc d = desc();
  d.fovYDeg = 37.5;
  Camera c = Camera::fromDesc(d, 6, 3);
  EXPECT_NEAR(c.fovYDeg(), 37.5, 1e-12);  // tan then atan: a few ulps
  std::array<glm::dvec4, 6> planes = c.frustumPlanes();
  auto inside = [&](const glm::dvec3& p, double slackMetres) {
    for (const glm::dvec4& pl : planes)
      if (glm::dot(glm::dvec3(pl), p) + pl.w < -slackMetres) return false;
    return true;
  };
  // The image corners' rays, at planar depths just inside near and far: inside (on two side planes, so
  // within rounding: 1e-9 m); a pixel's width beyond each corner, or beyond near or far: outside.
  for (double x : {0.0, 6.0})
    for (double y : {0.0, 3.0}) {
      for (double t : {1.001, 50.0, 99.99}) EXPECT_TRUE(inside(c.eye + c.rayDirection(x, y) * t, 1e-9)) << x << " " << y << " " << t;
      double ox = x == 0.0 ? -1.0 : 7.0, oy = y == 0.0 ? -1.0 : 4.0;
      EXPECT_FALSE(inside(c.eye + c.rayDirection(ox, y) * 50.0, 0.0));
      EXPECT_FALSE(inside(c.eye + c.rayDirection(x, oy) * 50.0, 0.0));
    }
  EXPECT_FALSE(inside(c.eye + c.rayDirection(3.0, 1.5) * 0.999, 0.0));
  EXPECT_FALSE(inside(c.eye + c.rayDirection(3.0, 1.5) * 100.01, 0.0));
  // The same planes as the free function with the camera's own fields.
  EXPECT_EQ(planes, frustumPlanes(c.eye, c.forward, c.up, c.fovYDeg(), c.aspect, c.nearMetres, c.farMetres));
}
