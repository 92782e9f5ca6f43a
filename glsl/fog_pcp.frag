#version 460
// PCP ground fog (Röttger 2004), in one pass: each prism's back face finds the pixel ray's entry and
// exit from the prism's 5 planes, clips them to [near, opaque depth], and adds length x emission
// (purely emissive: prisms blend additively in any order). A camera inside the layer and fog behind
// hills come out right, with float targets and no 8-bit depth normalisation. With haze, the fog's
// light is attenuated by the haze's transmittance from the eye to the segment's midpoint.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "haze.glsl"
#include "media_box.glsl"

layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D opaqueDepth;
layout(push_constant) uniform Push { FogPush fog; };
// The depth range drawn (NEBEL_FOG_SLICE_*): the frame's, or a slice for the volumes (media_box.glsl);
// a specialization constant, so that the frame's pipelines carry none of the slices' code.
layout(constant_id = 0) const int kSlice = NEBEL_FOG_SLICE_ALL;
// The prism's planes (fog_pcp.vert): outward, inside where dot(xyz, p) + w <= 0 (camera-relative p).
layout(location = 0) flat in vec4 inPlanes[5];
layout(location = 0) out vec4 outColor;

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
  if (!(tOut > tIn)) discard;
  const int slice = kSlice;
  float moment = 0.0;
  if (slice != NEBEL_FOG_SLICE_ALL) {
    // A slice of the depth (media_box.glsl): the segment's part in it, and in alpha its depth moment
    // inside the box's range [a, b], u = t - a (the first for the middle slice, the second for the
    // front one), weighted like the radiance.
    vec2 box = mediaBoxRange(dir);
    float u0 = clamp(tIn, box.x, max(box.y, box.x)) - box.x, u1 = clamp(tOut, box.x, max(box.y, box.x)) - box.x;
    moment = slice == NEBEL_FOG_SLICE_FRONT ? (u1 * u1 * u1 - u0 * u0 * u0) / 3.0 : (u1 * u1 - u0 * u0) / 2.0;
    vec2 range = fogSlice(slice, dir);
    float a = max(tIn, range.x), b = min(tOut, range.y);
    if (!(b > a) && moment == 0.0) discard;
    tIn = a;
    tOut = max(b, a);
  }
  vec3 perDepth = fog.emission.rgb * length(dir);
  // The moments weigh the fog as it is (the volumes find where it lies from them), and the middle
  // slice holds it unhazed: the volumes apply the haze across its span (volume_raster.glsl fogBehind).
  const float weight = perDepth.r + perDepth.g + perDepth.b;
  // Haze between the eye and the fog: its transmittance at the segment's midpoint.
  if (hazeOn() && slice != NEBEL_FOG_SLICE_MID) perDepth *= 1.0 - oneMinusExp(hazeOpticalDepth(dir * (0.5 * (tIn + tOut))));
  outColor = vec4(perDepth * (tOut - tIn), weight * moment);
}
