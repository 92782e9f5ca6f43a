#version 460
// Copies the sorted pairs back from scratch into the caller's buffers (odd number of digit passes).
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer KeysIn { uint keysIn[]; };
layout(std430, binding = 2) readonly buffer ValsIn { uint valsIn[]; };
layout(std430, binding = 3) writeonly buffer KeysOut { uint keysOut[]; };
layout(std430, binding = 4) writeonly buffer ValsOut { uint valsOut[]; };

void main() {
  uint n = info[RS_INFO_COUNT];
  uint block = rsBlockIndex(info[RS_INFO_GRID_X]);
  if (block >= info[RS_INFO_BLOCKS]) return;
  uint base = block * RS_BLOCK + gl_LocalInvocationIndex;
  [[unroll]] for (uint j = 0u; j < RS_ITEMS; ++j) {
    uint i = base + j * RS_WG;
    if (i < n) {
      keysOut[i] = keysIn[i];
      valsOut[i] = valsIn[i];
    }
  }
}
