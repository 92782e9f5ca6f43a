#version 460
// Opaque surfaces (ground plane, terrain): camera-relative positions straight to clip space.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
layout(location = 0) in vec4 inPosition;
layout(location = 1) in vec4 inNormal;
layout(location = 2) in vec4 inAlbedo;
layout(location = 0) out vec3 outRelative;
layout(location = 1) out vec3 outNormal;
layout(location = 2) out vec4 outAlbedo;

void main() {
  gl_Position = frame.clipFromWorld * vec4(inPosition.xyz, 1.0);
  outRelative = inPosition.xyz;
  outNormal = inNormal.xyz;
  outAlbedo = inAlbedo;
}
