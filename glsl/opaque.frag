#version 460
// Lambertian shading of opaque surfaces; the ground's checker pattern in world coordinates.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "shading.glsl"

layout(location = 0) in vec3 inRelative;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec4 inAlbedo;
layout(location = 0) out vec4 outColor;

void main() {
  vec3 albedo = inAlbedo.rgb;
  float checker = frame.ground.y;
  if (inAlbedo.w != 0.0 && checker > 0.0) {
    vec2 world = inRelative.xz + frame.eyeWorld.xz;
    vec2 cell = floor(world / checker);
    if ((int(cell.x + cell.y) & 1) != 0) albedo *= 0.6;
  }
  const int layer = int(frame.layer.x);
  if (layer == NEBEL_LAYER_DISTANCE) outColor = vec4(length(inRelative), 0.0, 0.0, 0.0);
  else if (layer != NEBEL_LAYER_FRAME) outColor = vec4(0.0);
  else outColor = vec4(surfaceRadiance(albedo, normalize(inNormal)), 0.0);
}
