#version 460
// PCP ground fog (Röttger 2004), in one pass: each prism's back face finds the pixel ray's entry and
// exit from the prism's 5 planes, clips them to [near, opaque depth], and adds length x emission
// (purely emissive: prisms blend additively in any order). A camera inside the layer and fog behind
// hills come out right, with float targets and no 8-bit depth normalisation. With haze, the fog's
// light is attenuated by the haze's transmittance from the eye to the segment's midpoint.
// Compiled also as fog_pcp_slices.frag (NEBEL_FOG_SLICES_PASS): the fog slices inside the media box's
// depth range for the volumes, every fog-pass layer drawn by its prisms into the NEBEL_FOG_MID_SLICES
// parts' targets and their moments' (media_box.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "haze.glsl"
#include "media_box.glsl"

layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D opaqueDepth;
layout(push_constant) uniform Push { FogPush fog; };
// The depth range drawn (NEBEL_FOG_SLICE_*): the frame's, or the fog slices' first (in front of the
// media box); a specialization constant, so that the frame's pipelines carry none of the slices' code.
layout(constant_id = 0) const int kSlice = NEBEL_FOG_SLICE_ALL;
// The prism's planes (fog_pcp.vert): outward, inside where dot(xyz, p) + w <= 0 (camera-relative p).
layout(location = 0) flat in vec4 inPlanes[5];
#ifdef NEBEL_FOG_SLICES_PASS
#if NEBEL_FOG_MID_SLICES != 4
#error "the second moments of the parts are one vec4"
#endif
layout(location = 0) out vec4 outMid[NEBEL_FOG_MID_SLICES];
layout(location = NEBEL_FOG_MID_SLICES) out vec4 outMoments;
#else
layout(location = 0) out vec4 outColor;
#endif

void main() {
  vec3 dir = pixelRay();
  float tIn = frame.depthRange.x;
  float tOut = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  for (int k = 0; k < 5; ++k) {
    vec4 p = inPlanes[k];
    float den = dot(p.xyz, dir);
    if (den > 0.0) tOut = min(tOut, -p.w / den);
    else if (den < 0.0) tIn = max(tIn, -p.w / den);
    else if (p.w > 0.0) discard;  // parallel and outside
  }
  vec3 perDepth = fog.emission.rgb * length(dir);
#ifdef NEBEL_FOG_SLICES_PASS
  // Inside the box's range, per part: the fog unhazed (the volumes apply the haze across its span:
  // volume_raster.glsl fogBehind) and its depth moments, u = t - the part's start, weighted by the
  // radiance summed over R, G, B.
  vec2 box = mediaBoxRange(dir);
  tIn = max(tIn, box.x);
  tOut = min(tOut, box.y);
  if (!(tOut > tIn)) discard;
  const float weight = perDepth.r + perDepth.g + perDepth.b;
  vec4 moments = vec4(0.0);
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    vec2 part = fogMidSlice(box, k);
    float u0 = clamp(tIn, part.x, part.y) - part.x, u1 = clamp(tOut, part.x, part.y) - part.x;
    outMid[k] = vec4(perDepth * (u1 - u0), weight * (u1 * u1 - u0 * u0) / 2.0);
    moments[k] = weight * (u1 * u1 * u1 - u0 * u0 * u0) / 3.0;
  }
  outMoments = moments;
#else
  tOut = min(tOut, fogFrontEnd(kSlice, dir));
  if (!(tOut > tIn)) discard;
  // Haze between the eye and the fog: its transmittance at the segment's midpoint.
  if (hazeOn()) perDepth *= 1.0 - oneMinusExp(hazeOpticalDepth(dir * (0.5 * (tIn + tOut))));
  outColor = vec4(perDepth * (tOut - tIn), 0.0);
#endif
}
