// The viewer's camera controller against closed forms: orbit on the sphere about look_at (0.3 degrees
// a pixel, 2 degrees from the poles), pan in the image plane, zoom by 15% a step, fly, frame a box.
// Tolerances: 1e-12 relative (a few double roundings of O(1) trigonometry on a 10 m lever); exact (0)
// where the controller must not touch a value at all.
#include "viewer/camera_control.h"

#include "core/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace nebel;

namespace {

constexpr double kTol = 1e-12;

CameraControl control() {
  CameraControl c;
  c.cam.position = {0, 0, 10};
  c.cam.lookAt = {0, 0, 0};
  c.cam.up = {0, 1, 0};
  c.cam.fovYDeg = 90;
  c.cam.nearMetres = 0.1;
  c.cam.farMetres = 1000;
  return c;
}

double degreesBetween(const glm::dvec3& a, const glm::dvec3& b) {
  return glm::degrees(std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0, 1.0)));
}

void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

}  // namespace

TEST(CameraControl, HorizontalOrbitTurnsAboutTheUpAxisAndKeepsTheDistance) {
  CameraControl c = control();
  c.orbit(100.0, 0.0);  // 100 px x 0.3 degrees: the eye goes 30 degrees towards -x (the scene turns right)
  const double s = std::sin(glm::radians(30.0)), k = std::cos(glm::radians(30.0));
  expectNear(c.cam.position, glm::dvec3(-10 * s, 0, 10 * k), 10 * kTol);
  EXPECT_NEAR(c.distance(), 10.0, 10 * kTol);
  EXPECT_EQ(c.cam.lookAt, glm::dvec3(0.0));
  EXPECT_EQ(c.cam.up, glm::dvec3(0, 1, 0));  // orbit never tilts the camera
}

TEST(CameraControl, VerticalOrbitTiltsTowardsTheUpAxis) {
  CameraControl c = control();
  c.orbit(0.0, 100.0);  // 30 degrees up: 60 degrees from the up axis
  expectNear(c.cam.position, glm::dvec3(0, 10 * std::cos(glm::radians(60.0)), 10 * std::sin(glm::radians(60.0))), 10 * kTol);
  EXPECT_NEAR(degreesBetween(c.cam.position - c.cam.lookAt, c.cam.up), 60.0, 1e-9);
}

TEST(CameraControl, OrbitIsUndoneByTheOppositeDrag) {
  CameraControl c = control();
  c.cam.position = {3, 4, 12};
  c.cam.lookAt = {1, 1, 1};
  CameraDesc start = c.cam;
  c.orbit(37.0, 0.0);
  c.orbit(-37.0, 0.0);
  c.orbit(0.0, 21.0);
  c.orbit(0.0, -21.0);
  expectNear(c.cam.position, start.position, 12 * kTol);
}

TEST(CameraControl, OrbitOverThePoleStopsTwoDegreesShort) {
  for (double dy : {1e4, -1e4}) {
    CameraControl c = control();
    c.orbit(0.0, dy);
    double fromUp = degreesBetween(c.cam.position - c.cam.lookAt, c.cam.up);
    EXPECT_NEAR(fromUp, dy > 0 ? 2.0 : 178.0, 1e-9) << dy;
    EXPECT_NEAR(c.distance(), 10.0, 10 * kTol);
    // The view basis stays defined: forward is never parallel to up.
    EXPECT_GE(glm::length(glm::cross(c.forward(), c.upAxis())), std::sin(glm::radians(2.0)) - 1e-12);
    EXPECT_NO_THROW(Camera::fromDesc(c.cam, 64, 48));
  }
}

TEST(CameraControl, OrbitStartingOnThePoleMovesOffIt) {
  // Eye exactly above look_at (no horizontal direction to keep), also with up along x, where the
  // first fallback direction (x) is parallel to up.
  for (glm::dvec3 up : {glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0), glm::dvec3(0, 0, 2)}) {
    CameraControl c = control();
    c.cam.up = up;
    c.cam.position = 10.0 * glm::normalize(up);
    c.orbit(5.0, 0.0);
    ASSERT_TRUE(std::isfinite(c.cam.position.x) && std::isfinite(c.cam.position.y) && std::isfinite(c.cam.position.z));
    EXPECT_NEAR(c.distance(), 10.0, 10 * kTol);
    EXPECT_NEAR(degreesBetween(c.cam.position - c.cam.lookAt, up), 2.0, 1e-9);
  }
}

TEST(CameraControl, PanMovesEyeAndLookAtTogetherInTheImagePlane) {
  CameraControl c = control();
  // fov 90 at distance 10 over 100 px: the view is 20 m high at look_at, 0.2 m a pixel.
  c.pan(10.0, 0.0, 100);  // cursor right: the camera goes left, so the scene follows the cursor
  expectNear(c.cam.position, glm::dvec3(-2, 0, 10), kTol);
  expectNear(c.cam.lookAt, glm::dvec3(-2, 0, 0), kTol);
  c.pan(0.0, 10.0, 100);  // cursor down (+y): the camera goes up
  expectNear(c.cam.position, glm::dvec3(-2, 2, 10), kTol);
  expectNear(c.cam.lookAt, glm::dvec3(-2, 2, 0), kTol);
  EXPECT_NEAR(c.distance(), 10.0, 10 * kTol);
  c.pan(5.0, 5.0, 0);  // a zero-height viewport counts as one pixel, never a division by zero
  EXPECT_TRUE(std::isfinite(c.cam.position.x));
}

TEST(CameraControl, ZoomScalesTheDistanceAndStopsAtTwoNearPlanes) {
  CameraControl c = control();
  c.zoom(1.0);
  EXPECT_NEAR(c.distance(), 8.5, 10 * kTol);
  c.zoom(-3.0);
  EXPECT_NEAR(c.distance(), 8.5 / std::pow(0.85, 3.0), 10 * kTol);
  expectNear(glm::normalize(c.cam.position - c.cam.lookAt), glm::dvec3(0, 0, 1), kTol);  // direction kept
  c.zoom(1000.0);
  EXPECT_NEAR(c.distance(), 2.0 * c.cam.nearMetres, kTol);
}

TEST(CameraControl, FlyMovesAtHalfTheDistanceASecond) {
  CameraControl c = control();
  c.fly({1, 0, 0}, 0.5, false);  // forward (-z), 5 m/s for 0.5 s
  expectNear(c.cam.position, glm::dvec3(0, 0, 7.5), kTol);
  expectNear(c.cam.lookAt, glm::dvec3(0, 0, -2.5), kTol);
  c.fly({0, 1, 0}, 0.5, true);  // right (+x), 4x faster
  expectNear(c.cam.position, glm::dvec3(10, 0, 7.5), kTol);
  c.fly({0, 0, -1}, 0.1, false);  // down the up axis
  expectNear(c.cam.position, glm::dvec3(10, -0.5, 7.5), kTol);
  CameraDesc before = c.cam;
  c.fly({0, 0, 0}, 1.0, true);
  EXPECT_EQ(c.cam.position, before.position);
  // Close to look_at the speed does not vanish: at least 5 near planes a second.
  c.cam.position = c.cam.lookAt + glm::dvec3(0, 0, 0.2);
  glm::dvec3 p = c.cam.position;
  c.fly({1, 0, 0}, 1.0, false);
  EXPECT_NEAR(glm::length(c.cam.position - p), 0.5, kTol);
}

TEST(CameraControl, FrameFitsTheBoxInTheNarrowerFieldOfView) {
  const glm::dvec3 lo(-1, -2, -3), hi(3, 2, 1);  // centre (1, 0, -1), radius sqrt(4 + 4 + 4) = sqrt(12)
  for (double aspect : {2.0, 0.5}) {
    CameraControl c = control();
    c.cam.position = {10, 5, 10};
    c.cam.farMetres = 1.0;
    glm::dvec3 dir = c.forward();
    c.frame(lo, hi, aspect);
    const double r = std::sqrt(12.0);
    double halfNarrow = aspect >= 1.0 ? glm::radians(45.0) : std::atan(std::tan(glm::radians(45.0)) * aspect);
    EXPECT_NEAR(c.distance(), r / std::sin(halfNarrow), 10 * kTol) << aspect;  // the sphere touches the frustum
    expectNear(c.cam.lookAt, glm::dvec3(1, 0, -1), kTol);
    expectNear(c.forward(), dir, kTol);  // the direction is kept
    EXPECT_GE(c.cam.farMetres, c.distance() + r);
    // Every corner inside the frustum (planar depth within near..far, and the image's x and y range).
    int width = aspect >= 1.0 ? 200 : 100, height = aspect >= 1.0 ? 100 : 200;
    Camera cam = Camera::fromDesc(c.cam, width, height);
    for (int i = 0; i < 8; ++i) {
      glm::dvec3 p((i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z);
      glm::dvec3 v = p - cam.eye;
      double depth = glm::dot(v, cam.forward);
      EXPECT_GT(depth, cam.nearMetres);
      EXPECT_LT(depth, cam.farMetres);
      EXPECT_LE(std::abs(glm::dot(v, cam.right)) / depth, cam.tanHalfFovY * cam.aspect + 1e-12);
      EXPECT_LE(std::abs(glm::dot(v, cam.up)) / depth, cam.tanHalfFovY + 1e-12);
    }
  }
}

TEST(CameraControl, FrameOfAPointKeepsAPositiveDistance) {
  CameraControl c = control();
  c.frame({2, 2, 2}, {2, 2, 2}, 1.0);  // radius floored at 1 mm
  EXPECT_NEAR(c.distance(), 1e-3 / std::sin(glm::radians(45.0)), kTol);
  expectNear(c.cam.lookAt, glm::dvec3(2, 2, 2), 0.0);
}
