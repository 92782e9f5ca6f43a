#version 460
// PCP ground fog (Röttger 2004), in one pass: each prism's back face finds the pixel ray's entry and
// exit from the prism's 5 planes, clips them to [near, opaque depth], and adds length x emission
// (purely emissive: prisms blend additively in any order). A camera inside the layer and fog behind
// hills come out right, with float targets and no 8-bit depth normalisation.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"

layout(set = 0, binding = 1) uniform sampler2D opaqueDepth;
struct Prism { vec4 planes[5]; };  // outward: inside where dot(xyz, p) + w <= 0 (camera-relative p)
layout(std430, set = 0, binding = 2) readonly buffer Prisms { Prism prisms[]; };
layout(push_constant) uniform Push { vec4 emission; };
layout(location = 0) flat in uint inPrism;
layout(location = 0) out vec4 outColor;

void main() {
  vec3 dir = pixelRay();
  float tIn = frame.depthRange.x;
  float tOut = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  for (int k = 0; k < 5; ++k) {
    vec4 p = prisms[inPrism].planes[k];
    float den = dot(p.xyz, dir);
    if (den > 0.0) tOut = min(tOut, -p.w / den);
    else if (den < 0.0) tIn = max(tIn, -p.w / den);
    else if (p.w > 0.0) discard;  // parallel and outside
  }
  if (!(tOut > tIn)) discard;
  outColor = vec4(emission.rgb * ((tOut - tIn) * length(dir)), 0.0);
}
