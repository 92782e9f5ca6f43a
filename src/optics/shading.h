// Surface and sky shading shared by the GPU passes (glsl/shading.glsl mirrors it line by line) and the
// CPU reference, so pixel tests compare like with like.
#pragma once

#include "core/scene.h"

#include <glm/glm.hpp>

namespace nebel {

// Radiance seen along a ray with unit direction `dir` that hits nothing: sky gradient or background.
glm::vec3 skyRadiance(const SceneDesc& scene, const glm::vec3& dir);

// Radiance leaving the ground plane at world point (x, z) towards the camera (Lambertian: albedo x
// (sun radiance x cos + ambient)); `sunVisible` the sun's transmittance to it (the volumes' shadow),
// `skyVisible` the fraction of the sky's light that reaches it (their occlusion of the sky).
glm::vec3 groundRadiance(const SceneDesc& scene, double worldX, double worldZ, double sunVisible = 1.0,
                         double skyVisible = 1.0);

// glsl/shading.glsl surfaceRadiance in double: albedo x (ambient + sun radiance x max(n.l, 0)), the sun's
// radiance color x intensity as the frame uniforms hold it (a float product); `normal` unit;
// `sunVisible` 0 in a shadow, `skyVisible` the fraction of the ambient that reaches it.
glm::dvec3 surfaceRadiance(const SceneDesc& scene, const glm::dvec3& albedo, const glm::dvec3& normal,
                           double sunVisible = 1.0, double skyVisible = 1.0);

// Planar depth t of the ground plane along eye + t * dir (dir as Camera::rayDirection gives it);
// returns a negative value where the ray misses it or the scene has no ground.
double groundHitDepth(const SceneDesc& scene, const glm::dvec3& eye, const glm::dvec3& dir);

}  // namespace nebel
