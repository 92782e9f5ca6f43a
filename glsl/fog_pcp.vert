#version 460
// PCP fog prisms for `fog_pcp.frag`: as fog.vert, plus the prism's 5 planes read once per vertex and
// passed flat, so fragments read no buffer (llvmpipe gathers storage-buffer loads lane by lane).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
layout(std430, set = 0, binding = NEBEL_FOG_PRISMS) readonly buffer Prisms { FogPrism prisms[]; };  // camera-relative
layout(location = 0) in vec4 inPosition;
layout(location = 0) flat out vec4 outPlanes[5];

void main() {
  gl_Position = frame.clipFromWorld * vec4(inPosition.xyz, 1.0);
  uint prism = uint(gl_VertexIndex) / NEBEL_PRISM_VERTICES;  // firstVertex included: the prism's index in the whole buffer
  for (int k = 0; k < 5; ++k) outPlanes[k] = prisms[prism].planes[k];
}
