// Pinhole camera: pixel (i, j) samples the ray through its centre (i + 0.5, j + 0.5), row 0 at the top;
// planar near/far (distance along the view axis). Rendering is camera-relative: the GPU sees positions
// minus the eye, so a scene far from the origin keeps its float precision.
#pragma once

#include "core/scene.h"

#include <glm/glm.hpp>

#include <array>

namespace nebel {

// Frustum planes of a perspective camera looking along `dir` (world space, inside where
// dot(n, p) + d >= 0, n = xyz, d = w): near, far, then the four sides.
std::array<glm::dvec4, 6> frustumPlanes(const glm::dvec3& eye, const glm::dvec3& dir, const glm::dvec3& up,
                                        double fovYDeg, double aspect, double nearM, double farM);

struct Camera {
  glm::dvec3 eye{0.0};
  glm::dvec3 forward{0.0, 0.0, -1.0};  // unit view axis
  glm::dvec3 right{1.0, 0.0, 0.0};     // unit, image +x
  glm::dvec3 up{0.0, 1.0, 0.0};        // unit, image -y (row 0 is at the top)
  double tanHalfFovY = 0.0;
  double aspect = 1.0;  // width / height
  double nearMetres = 0.1;
  double farMetres = 1e5;
  int width = 1;
  int height = 1;

  // Validates the description (throws UserError naming the key) and builds the camera for an image.
  static Camera fromDesc(const CameraDesc& desc, int width, int height);

  // Direction of the ray through image point (x, y) in pixels (pixel centres at i + 0.5), scaled so
  // that its component along `forward` is 1: eye + t * dir is at planar depth t.
  glm::dvec3 rayDirection(double x, double y) const;

  double fovYDeg() const;  // the vertical field of view, degrees (from tanHalfFovY)
  std::array<glm::dvec4, 6> frustumPlanes() const;  // this camera's (the free function's convention)

  // View space: camera-relative world rotated so the camera looks down -z, y up (right-handed).
  glm::dmat4 viewFromWorldRelative() const;  // rotation only: apply to (p - eye)
  // Vulkan clip space with reversed Z: depth 1 at the near plane, 0 at the far plane; y down.
  glm::dmat4 clipFromView() const;

  // Turns the camera by `degrees` about the axis `up` through `pivot` (for --orbit).
  static CameraDesc orbit(const CameraDesc& desc, double degrees);
};

}  // namespace nebel
