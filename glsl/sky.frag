#version 460
// The sky gradient (or the background colour) behind everything; alpha 0: no media yet.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
#include "shading.glsl"

layout(location = 0) in vec3 inRay;
layout(location = 0) out vec4 outColor;

void main() {
  const int layer = int(frame.layer.x);
  if (layer == NEBEL_LAYER_DISTANCE) outColor = vec4(NEBEL_NO_SURFACE, 0.0, 0.0, 0.0);
  else if (layer != NEBEL_LAYER_FRAME) outColor = vec4(0.0);  // no haze in front of the sky
  else outColor = vec4(skyRadiance(normalize(inRay)), 0.0);
}
