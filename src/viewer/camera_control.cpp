// Orbit, pan, zoom, fly and frame on a CameraDesc (see camera_control.h).
#include "viewer/camera_control.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace nebel {

void CameraControl::orbit(double dx, double dy) {
  const double k = glm::radians(0.3);
  glm::dvec3 up = upAxis();
  glm::dvec3 offset = cam.position - cam.lookAt;
  double r = glm::length(offset);
  glm::dvec3 dir = offset / r;
  double theta = std::acos(std::clamp(glm::dot(dir, up), -1.0, 1.0));  // from the up axis
  glm::dvec3 horiz = dir - up * glm::dot(dir, up);
  if (glm::length(horiz) < 1e-12) {  // on the up axis: any horizontal direction will do
    horiz = glm::cross(up, glm::dvec3(1.0, 0.0, 0.0));
    if (glm::length(horiz) < 1e-6) horiz = glm::cross(up, glm::dvec3(0.0, 0.0, 1.0));  // up is along x
  }
  horiz = glm::normalize(horiz);
  double yaw = -dx * k;
  glm::dvec3 side = glm::cross(up, horiz);
  horiz = glm::normalize(horiz * std::cos(yaw) + side * std::sin(yaw));
  const double minAngle = glm::radians(2.0);
  theta = std::clamp(theta - dy * k, minAngle, std::numbers::pi - minAngle);
  cam.position = cam.lookAt + r * (up * std::cos(theta) + horiz * std::sin(theta));
}

void CameraControl::pan(double dx, double dy, int viewportHeight) {
  double metresPerPixel = 2.0 * distance() * std::tan(glm::radians(cam.fovYDeg) * 0.5) / std::max(1, viewportHeight);
  glm::dvec3 r = right();
  glm::dvec3 u = glm::cross(r, forward());
  glm::dvec3 move = (-dx * r + dy * u) * metresPerPixel;
  cam.position += move;
  cam.lookAt += move;
}

void CameraControl::zoom(double steps) {
  glm::dvec3 offset = cam.position - cam.lookAt;
  double r = glm::length(offset);
  double target = std::max(r * std::pow(0.85, steps), 2.0 * cam.nearMetres);
  cam.position = cam.lookAt + offset * (target / r);
}

void CameraControl::fly(glm::dvec3 dir, double seconds, bool fast) {
  if (dir == glm::dvec3(0.0)) return;
  double speed = std::max(distance(), 10.0 * cam.nearMetres) * 0.5 * (fast ? 4.0 : 1.0);
  glm::dvec3 move = (dir.x * forward() + dir.y * right() + dir.z * upAxis()) * speed * seconds;
  cam.position += move;
  cam.lookAt += move;
}

void CameraControl::frame(const glm::dvec3& lo, const glm::dvec3& hi, double aspect) {
  glm::dvec3 centre = 0.5 * (lo + hi);
  double radius = std::max(0.5 * glm::length(hi - lo), 1e-3);
  double halfY = glm::radians(cam.fovYDeg) * 0.5;
  double halfX = std::atan(std::tan(halfY) * aspect);
  double dist = radius / std::sin(std::min(halfX, halfY));
  glm::dvec3 f = forward();
  cam.lookAt = centre;
  cam.position = centre - f * dist;
  if (cam.farMetres < dist + 2.0 * radius) cam.farMetres = (dist + 2.0 * radius) * 1.5;
}

}  // namespace nebel
