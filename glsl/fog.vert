#version 460
// PCP fog prisms: 8 triangles (24 vertices) a prism, camera-relative; w = the column's fog thickness.
// Also method pcp's boundary surfaces (triangles, w = 0; outPrism unused).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = NEBEL_FOG_FRAME) uniform Frame { FrameUniforms frame; };
layout(location = 0) in vec4 inPosition;
layout(location = 0) flat out uint outPrism;
layout(location = 1) out float outThickness;  // the fog column's thickness at this vertex (metres)

void main() {
  gl_Position = frame.clipFromWorld * vec4(inPosition.xyz, 1.0);
  outPrism = uint(gl_VertexIndex) / NEBEL_PRISM_VERTICES;
  outThickness = inPosition.w;
}
