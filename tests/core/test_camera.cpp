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
