#version 460
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
// nebel view's present pass: the renderer's RGBA32F linear target -> the swapchain image, through the
// display mapping of PNG output (src/core/tonemap.cpp, line by line: x * 2^ev, clamp to 65504, the
// tone curve), so the window shows what `nebel render -o out.png` writes. The swapchain's sRGB format
// encodes the result; with a UNORM swapchain the shader applies the sRGB curve itself.
// Same size: each pixel is its own texel (texelFetch, no filtering); else the target is stretched.
layout(set = 0, binding = 0) uniform sampler2D colorTarget;
layout(push_constant) uniform Present { PresentPush pc; };
layout(location = 0) out vec4 outColor;

const float kMaxRadiance = 65504.0;

// `precise`: no fused multiply-adds, as on the CPU (which compiles without contraction).
float aces(float x) {
  precise float num = x * (2.51 * x + 0.03);
  precise float den = x * (2.43 * x + 0.59) + 0.14;
  return clamp(num / den, 0.0, 1.0);
}

float mapChannel(float v) {
  precise float x = v * pc.scale;
  if (!(x > 0.0)) return 0.0;  // NaN and negatives
  x = min(x, kMaxRadiance);
  if (pc.tonemap == 1u) return aces(x);
  if (pc.tonemap == 2u) {
    precise float r = x / (1.0 + x);
    return r;
  }
  return min(x, 1.0);
}

float linearToSrgb(float v) {
  float x = clamp(v, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}

void main() {
  vec3 c;
  if (pc.targetSize == pc.outputSize) c = texelFetch(colorTarget, ivec2(gl_FragCoord.xy), 0).rgb;
  else c = texture(colorTarget, gl_FragCoord.xy / pc.outputSize).rgb;
  vec3 m = vec3(mapChannel(c.r), mapChannel(c.g), mapChannel(c.b));
  if (pc.encodeSrgb == 1u) m = vec3(linearToSrgb(m.r), linearToSrgb(m.g), linearToSrgb(m.b));
  outColor = vec4(m, 1.0);
}
