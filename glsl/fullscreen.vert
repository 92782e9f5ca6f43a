#version 460
// One triangle covering the viewport; passes the view ray of each pixel.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
layout(location = 0) out vec3 outRay;

void main() {
  vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);  // (0,0) (2,0) (0,2)
  vec2 ndc = uv * 2.0 - 1.0;                                       // y down, as in Vulkan
  gl_Position = vec4(ndc, 0.0, 1.0);
  outRay = frame.cameraForward.xyz + ndc.x * frame.cameraRight.w * frame.cameraRight.xyz -
           ndc.y * frame.cameraUp.w * frame.cameraUp.xyz;
}
