#version 460
// The terrain: its colour texture (or a 1x1 texture of its albedo) under sun (but in its own shadow:
// shading.glsl sunPastTerrain, and the volumes': volumeShadowDepth) and ambient light, seen
// through the haze (glsl/haze.glsl) where the scene has one: L = L_surface T + S (1 - T), and
// A = 1 - mean(T) (the haze is a medium in front of the surface).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#include "shading.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "haze.glsl"
layout(set = 0, binding = 1) uniform sampler2D albedoTexture;
layout(set = 0, binding = 2) uniform sampler2D sunHorizon;  // the terrain's shadow (shading.glsl sunPastTerrain)
layout(set = 0, binding = 3) uniform sampler3D volumeShadow;  // the volumes' (shading.glsl volumeShadowDepth)
layout(location = 0) in vec3 inRelative;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec4 inAlbedo;  // xy: texture coordinates
layout(location = 0) out vec4 outColor;

void main() {
  vec3 albedo = texture(albedoTexture, inAlbedo.xy).rgb;
  const float sun = sunPastTerrain(frame, sunHorizon, inRelative) * exp(-volumeShadowDepth(frame, volumeShadow, inRelative));
  outColor = hazedSurface(surfaceRadiance(frame, albedo, normalize(inNormal), sun), inRelative);
}
