// Camera maths: the pinhole model of docs/scene-format.md and Vulkan's reversed-Z projection.
#include "core/camera.h"

#include "core/error.h"

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>
#include <numbers>

namespace nebel {

Camera Camera::fromDesc(const CameraDesc& desc, int width, int height) {
  if (width <= 0 || height <= 0) fail("image size must be positive, got {}x{}", width, height);
  if (!(desc.fovYDeg > 0.0 && desc.fovYDeg < 180.0)) fail("camera.fov_y_deg: must be in (0, 180), got {}", desc.fovYDeg);
  if (!(desc.nearMetres > 0.0 && desc.nearMetres < desc.farMetres))
    fail("camera.near: must be in (0, camera.far), got near {} far {}", desc.nearMetres, desc.farMetres);
  glm::dvec3 view = desc.lookAt - desc.position;
  if (glm::length(view) == 0.0) fail("camera.look_at: must differ from camera.position");
  Camera c;
  c.eye = desc.position;
  c.forward = glm::normalize(view);
  glm::dvec3 r = glm::cross(c.forward, desc.up);
  if (glm::length(r) < 1e-6 * glm::length(desc.up)) fail("camera.up: must not be parallel to the view direction");
  c.right = glm::normalize(r);
  c.up = glm::cross(c.right, c.forward);
  c.tanHalfFovY = std::tan(glm::radians(desc.fovYDeg) * 0.5);
  c.aspect = double(width) / double(height);
  c.nearMetres = desc.nearMetres;
  c.farMetres = desc.farMetres;
  c.width = width;
  c.height = height;
  return c;
}

glm::dvec3 Camera::rayDirection(double x, double y) const {
  double ndcX = 2.0 * x / width - 1.0;   // -1 at the left edge
  double ndcY = 1.0 - 2.0 * y / height;  // +1 at the top edge (row 0)
  return forward + right * (ndcX * tanHalfFovY * aspect) + up * (ndcY * tanHalfFovY);
}

double Camera::fovYDeg() const { return 2.0 * std::atan(tanHalfFovY) * 180.0 / std::numbers::pi; }

std::array<glm::dvec4, 6> Camera::frustumPlanes() const {
  return nebel::frustumPlanes(eye, forward, up, fovYDeg(), aspect, nearMetres, farMetres);
}

glm::dmat4 Camera::viewFromWorldRelative() const {
  glm::dmat4 m(1.0);  // rows: right, up, -forward
  for (int i = 0; i < 3; ++i) {
    m[i][0] = right[i];
    m[i][1] = up[i];
    m[i][2] = -forward[i];
  }
  return m;
}

glm::dmat4 Camera::clipFromView() const {
  // View looks down -z; planar depth d = -z. Reversed Z: z_ndc = n (f - d) / (d (f - n)), 1 at d = n,
  // 0 at d = f; better float depth precision than forward Z at every distance.
  double n = nearMetres, f = farMetres;
  glm::dmat4 m(0.0);
  m[0][0] = 1.0 / (tanHalfFovY * aspect);
  m[1][1] = -1.0 / tanHalfFovY;  // Vulkan's y points down
  m[2][2] = n / (f - n);
  m[3][2] = n * f / (f - n);
  m[2][3] = -1.0;
  return m;
}

std::array<glm::dvec4, 6> frustumPlanes(const glm::dvec3& eye, const glm::dvec3& dir, const glm::dvec3& up,
                                        double fovYDeg, double aspect, double nearM, double farM) {
  const glm::dvec3 f = glm::normalize(dir);
  const glm::dvec3 r = glm::normalize(glm::cross(f, up));
  const glm::dvec3 u = glm::cross(r, f);
  const double ty = std::tan(glm::radians(fovYDeg) * 0.5), tx = ty * aspect;
  auto plane = [&](glm::dvec3 n) {
    n = glm::normalize(n);
    return glm::dvec4(n, -glm::dot(n, eye));
  };
  std::array<glm::dvec4, 6> p;
  p[0] = glm::dvec4(f, -glm::dot(f, eye) - nearM);
  p[1] = glm::dvec4(-f, glm::dot(f, eye) + farM);
  p[2] = plane(tx * f - r);
  p[3] = plane(tx * f + r);
  p[4] = plane(ty * f - u);
  p[5] = plane(ty * f + u);
  return p;
}

CameraDesc Camera::orbit(const CameraDesc& desc, double degrees) {
  CameraDesc out = desc;
  glm::dmat4 rot = glm::rotate(glm::dmat4(1.0), glm::radians(degrees), glm::normalize(desc.up));
  out.position = desc.lookAt + glm::dvec3(rot * glm::dvec4(desc.position - desc.lookAt, 0.0));
  return out;
}

}  // namespace nebel
