#version 460
// Fog methods `pcp` and `pcp_multipass`, pass 2: colour += emission x the path length accumulated in pass 1.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D fogDepth;
layout(push_constant) uniform Push { FogPush fog; };
layout(location = 0) in vec3 inRay;
layout(location = 0) out vec4 outColor;

void main() {
  vec4 acc = texelFetch(fogDepth, ivec2(gl_FragCoord.xy), 0);
  // The depths were clamped to [near, ...]: the path length is their sum less near x the signs.
  float planar = max(acc.x - acc.y * frame.depthRange.x, 0.0);
  outColor = vec4(fog.emission.rgb * (planar * length(pixelRay())), 0.0);
}
