#version 460
// Fog methods `pcp` and `pcp_multipass`, pass 1 (Röttger's scheme, in float): every face of a closed
// solid (pcp: the boundary of the union of a layer's prisms; pcp_multipass: each prism) adds its signed
// planar depth, clamped to the opaque surface: + for back faces (exits), - for front faces (entries),
// and the sign itself. Summed over a pixel's ray this is the path length in fog between `near` and the
// opaque depth, plus `near` if the eye lies inside (one exit more than entries: the second channel).
// Without depth clamping (a device feature), entries before `near` are clipped away and counted in the
// second channel instead: the same result.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "media_box.glsl"
// The depth range drawn (NEBEL_FOG_SLICE_*): the frame's, or the fog slices' first (in front of the
// media box); a specialization constant, so that the frame's pipelines carry none of the slices' code.
layout(constant_id = 0) const int kSlice = NEBEL_FOG_SLICE_ALL;
layout(set = 0, binding = NEBEL_FOG_DEPTH) uniform sampler2D opaqueDepth;
layout(location = 0) flat in uint inPrism;
layout(location = 1) in float inThickness;
layout(location = 0) out vec4 outDepth;

void main() {
  float tOpaque = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float sign = gl_FrontFacing ? -1.0 : 1.0;  // front faces (outward, counter-clockwise) are entries
  // With depth clamping faces before the near plane and beyond the far plane are drawn too: clamped to
  // [near, opaque] they add what lies in between (an entry before `near` counts as one at `near`);
  // the fog in front of the media box is clamped to its entry as well (the resolve is the same).
  if (kSlice != NEBEL_FOG_SLICE_ALL) tOpaque = min(tOpaque, fogFrontEnd(kSlice, pixelRay()));
  float d = clamp(1.0 / gl_FragCoord.w, frame.depthRange.x, tOpaque);
  outDepth = vec4(sign * d, sign, 0.0, 0.0);
}
