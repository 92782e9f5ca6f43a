#version 460
// Fog methods `pcp` and `pcp_multipass`, pass 2: colour += emission x the path length accumulated in pass 1.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "media_box.glsl"
layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D fogDepth;
layout(push_constant) uniform Push { FogPush fog; };
// The depth range drawn (NEBEL_FOG_SLICE_*): the frame's, or a slice for the volumes (media_box.glsl);
// a specialization constant, so that the frame's pipelines carry none of the slices' code.
layout(constant_id = 0) const int kSlice = NEBEL_FOG_SLICE_ALL;
layout(location = 0) in vec3 inRay;
layout(location = 0) out vec4 outColor;

void main() {
  vec4 acc = texelFetch(fogDepth, ivec2(gl_FragCoord.xy), 0);
  // The depths were clamped to [start, ...]: the path length is their sum less start x the signs.
  const int slice = kSlice;
  float start = slice == NEBEL_FOG_SLICE_ALL ? frame.depthRange.x : fogSlice(slice, pixelRay()).x;
  float planar = max(acc.x - acc.y * start, 0.0);
  vec3 added = fog.emission.rgb * (planar * length(pixelRay()));
  // A slice pass's alpha: the fog's depth moment inside the media box (fog_depth.frag), weighted by its
  // radiance per unit of depth summed over R, G, B (media_box.glsl fogSpan).
  float moment = slice == NEBEL_FOG_SLICE_FRONT ? acc.w : (slice == NEBEL_FOG_SLICE_MID ? acc.z : 0.0);
  float weight = (fog.emission.r + fog.emission.g + fog.emission.b) * length(pixelRay());
  outColor = vec4(added, weight * moment);
}
