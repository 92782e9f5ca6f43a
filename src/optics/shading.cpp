// CPU twin of glsl/shading.glsl: sky gradient and the Lambertian ground plane.
#include "optics/shading.h"

#include <algorithm>
#include <cmath>

namespace nebel {

glm::vec3 skyRadiance(const SceneDesc& scene, const glm::vec3& dir) {
  if (!scene.sky.enabled) return scene.image.background;
  float t = std::sqrt(std::clamp(dir.y, 0.0f, 1.0f));  // sqrt: the horizon band stays narrow
  return scene.sky.horizon + t * (scene.sky.zenith - scene.sky.horizon);
}

glm::vec3 groundRadiance(const SceneDesc& scene, double worldX, double worldZ, double sunVisible, double skyVisible) {
  glm::vec3 albedo = scene.ground.albedo;
  if (scene.ground.checkerMetres > 0.0) {
    long long ix = (long long)std::floor(worldX / scene.ground.checkerMetres);
    long long iz = (long long)std::floor(worldZ / scene.ground.checkerMetres);
    if ((ix + iz) & 1) albedo *= 0.6f;
  }
  glm::vec3 irradiance = float(skyVisible) * scene.ambient;
  if (scene.sun.enabled)
    irradiance += float(sunVisible) * (scene.sun.color * scene.sun.intensity) * std::max(0.0f, scene.sun.direction.y);
  return albedo * irradiance;
}

glm::dvec3 surfaceRadiance(const SceneDesc& scene, const glm::dvec3& albedo, const glm::dvec3& normal, double sunVisible,
                           double skyVisible) {
  glm::dvec3 irradiance = skyVisible * glm::dvec3(scene.ambient);
  if (scene.sun.enabled)
    irradiance += sunVisible * glm::dvec3(scene.sun.color * scene.sun.intensity) *
                  std::max(0.0, glm::dot(normal, glm::dvec3(scene.sun.direction)));
  return albedo * irradiance;
}

double groundHitDepth(const SceneDesc& scene, const glm::dvec3& eye, const glm::dvec3& dir) {
  if (!scene.ground.enabled) return -1.0;
  double h = eye.y - scene.ground.heightMetres;
  if (h <= 0.0 || dir.y >= 0.0) return -1.0;  // below the plane (it is one-sided) or looking up
  return h / -dir.y;
}

}  // namespace nebel
