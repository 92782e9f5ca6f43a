#version 460
// Fog method `pcp_multipass`, pass 1 (Röttger's scheme, in float): every prism face adds its signed
// planar depth, clamped to the opaque surface: + for back faces (exits), - for front faces (entries),
// and the sign itself. Summed over a pixel's ray this is the path length in fog, minus `near` for each
// prism whose entry the near plane clipped away (their count is the second channel).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
layout(set = 0, binding = 1) uniform sampler2D opaqueDepth;
layout(location = 0) flat in uint inPrism;
layout(location = 1) in float inThickness;
layout(location = 0) out vec2 outDepth;

void main() {
  float tOpaque = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float sign = gl_FrontFacing ? -1.0 : 1.0;  // front faces (outward, counter-clockwise) are entries
  outDepth = vec2(sign * min(1.0 / gl_FragCoord.w, tOpaque), sign);
}
