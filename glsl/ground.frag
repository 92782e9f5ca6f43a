#version 460
// The ground plane: shaded like any opaque surface, but its depth is the exact ray-plane hit of the
// pixel centre (the quad reaching the far plane is huge, and interpolating depth across it loses the
// precision that clipping volumes against it needs). In the volumes' shadow, its sky light occluded by
// them; seen through the haze, as the terrain is.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "shading.glsl"

#include "view_ray.glsl"
#include "haze.glsl"
layout(set = 0, binding = 1) uniform sampler3D volumeShadow;  // the volumes' shadow (shading.glsl volumeShadowDepth)
layout(set = 0, binding = 2) uniform sampler2D skyVisibilityGrid;  // the sky's visibility past the volumes (shading.glsl skyVisibility)
layout(location = 0) in vec3 inRelative;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec4 inAlbedo;
layout(location = 0) out vec4 outColor;

void main() {
  vec3 dir = pixelRay();  // planar depth t: point = t dir
  float t = dir.y < 0.0 ? frame.ground.x / dir.y : frame.depthRange.y;
  float n = frame.depthRange.x, f = frame.depthRange.y;
  gl_FragDepth = clamp(n * (f - t) / (t * (f - n)), 0.0, 1.0);  // reversed Z, as Camera::clipFromView
  vec3 albedo = inAlbedo.rgb;
  float checker = frame.ground.y;
  if (checker > 0.0) {
    vec2 world = t * dir.xz + frame.eyeWorld.xz;
    vec2 cell = floor(world / checker);
    if ((int(cell.x + cell.y) & 1) != 0) albedo *= 0.6;
  }
  const float sun = exp(-volumeShadowDepth(volumeShadow, t * dir));
  const float sky = skyVisibility(skyVisibilityGrid, t * dir);
  outColor = hazedSurface(surfaceRadiance(albedo, normalize(inNormal), sun, sky), t * dir);
}
