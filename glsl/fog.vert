#version 460
// PCP fog prisms: their back faces (8 triangles, 24 vertices a prism), camera-relative.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
layout(location = 0) in vec4 inPosition;
layout(location = 0) flat out uint outPrism;

void main() {
  gl_Position = frame.clipFromWorld * vec4(inPosition.xyz, 1.0);
  outPrism = uint(gl_VertexIndex) / 24u;
}
