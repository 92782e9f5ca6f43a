// The viewer's camera controller: orbit about look_at, pan, zoom, fly and framing a box, all on the
// scene's CameraDesc in double. No Vulkan, no window: the viewer's input handlers call it, and
// tests/viewer/test_camera_control.cpp checks it against closed forms.
#pragma once

#include "core/scene.h"

#include <glm/glm.hpp>

namespace nebel {

struct CameraControl {
  CameraDesc cam;

  glm::dvec3 upAxis() const { return glm::normalize(cam.up); }
  double distance() const { return glm::length(cam.position - cam.lookAt); }
  glm::dvec3 forward() const { return glm::normalize(cam.lookAt - cam.position); }
  glm::dvec3 right() const { return glm::normalize(glm::cross(forward(), upAxis())); }

  // Turns the eye about look_at: dx (pixels) about the up axis, dy towards or away from it; 0.3 degrees
  // a pixel. The distance to look_at is kept, and the eye stays 2 degrees away from the up axis, so
  // forward and up never become parallel (the view basis would be undefined).
  void orbit(double dx, double dy);
  // Moves eye and look_at in the image plane so the point at look_at's depth follows the cursor
  // (dx, dy in pixels of a viewport `viewportHeight` pixels high; +dy is down).
  void pan(double dx, double dy, int viewportHeight);
  // steps > 0: closer (15% a step), never nearer to look_at than twice the near plane.
  void zoom(double steps);
  // Moves eye and look_at by `dir` (components along forward, right and the up axis) for `seconds`, at
  // half the distance to look_at a second (4x with `fast`), at least 5 near planes a second.
  void fly(glm::dvec3 dir, double seconds, bool fast);
  // Looks at the box from the current direction, near enough that its bounding sphere fills the
  // narrower field of view; the far plane grows to keep the whole sphere.
  void frame(const glm::dvec3& lo, const glm::dvec3& hi, double aspect);
};

}  // namespace nebel
