#version 460
// Fog method `mip` (libMini's maximum-intensity mode): each prism's back face shows emission x the fog
// column's thickness there, and MAX blending keeps the largest along the pixel's ray: a map of the
// thickest fog in view, independent of how the LOD cuts it into prisms. Hidden behind opaque surfaces.
// A maximum mixes with nothing: the fog slices for the volumes leave it out.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "haze.glsl"
layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D opaqueDepth;
layout(push_constant) uniform Push { FogPush fog; };
layout(location = 0) flat in uint inPrism;
layout(location = 1) in float inThickness;
layout(location = 0) out vec4 outColor;

void main() {
  float tOpaque = planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r);
  if (1.0 / gl_FragCoord.w > tOpaque * (1.0 + 1e-5)) discard;  // this exit point lies behind the surface
  vec3 value = fog.emission.rgb * max(inThickness, 0.0);
  if (hazeOn()) value *= 1.0 - oneMinusExp(hazeOpticalDepth(pixelRay() / gl_FragCoord.w));  // haze to this face
  outColor = vec4(value, 0.0);
}
