#version 460
// The terrain: its colour texture (or a 1x1 texture of its albedo) under sun (but in its own shadow:
// shading.glsl sunPastTerrain, and the volumes': volumeShadowDepth) and ambient light (occluded by the
// volumes: skyVisibility), seen
// through the haze (glsl/haze.glsl) where the scene has one: L = L_surface T + S (1 - T), and
// A = 1 - mean(T) (the haze is a medium in front of the surface).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "shading.glsl"

#include "haze.glsl"
layout(set = 0, binding = 1) uniform sampler2D albedoTexture;
layout(set = 0, binding = 2) uniform sampler2D sunHorizon;  // the terrain's shadow (shading.glsl sunPastTerrain)
layout(set = 0, binding = 3) uniform sampler3D volumeShadow;  // the volumes' (shading.glsl volumeShadowDepth)
layout(set = 0, binding = 4) uniform sampler2D skyVisibilityGrid;  // the sky's visibility past the volumes (shading.glsl skyVisibility)
layout(location = 0) in vec3 inRelative;
layout(location = 1) in vec3 inNormal;
layout(location = 2) in vec4 inAlbedo;  // xy: texture coordinates
layout(location = 0) out vec4 outColor;

void main() {
  vec3 albedo = texture(albedoTexture, inAlbedo.xy).rgb;
  const float sun = sunPastTerrain(sunHorizon, inRelative) * exp(-volumeShadowDepth(volumeShadow, inRelative));
  const float sky = skyVisibility(skyVisibilityGrid, inRelative);
  outColor = hazedSurface(surfaceRadiance(albedo, normalize(inNormal), sun, sky), inRelative);
}
