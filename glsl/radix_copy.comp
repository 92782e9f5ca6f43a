#version 460
// Copies the sorted pairs back from scratch into the caller's buffers (odd number of digit passes).
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer KeysIn { uvec4 keysIn4[]; };  // scratch: padded
layout(std430, binding = 2) readonly buffer ValsIn { uvec4 valsIn4[]; };
layout(std430, binding = 3) writeonly buffer KeysOut { uvec4 keysOut4[]; };
layout(std430, binding = 4) writeonly buffer ValsOut { uvec4 valsOut4[]; };

void main() {
  uint n = info[RS_INFO_COUNT];
  uint block = rsBlockIndex(info[RS_INFO_GRID_X]);
  if (block >= info[RS_INFO_BLOCKS]) return;
  uint nfq = n >> 2u;
  [[unroll]] for (uint j = 0u; j < RS_QUADS; ++j) {
    uint q = block * (RS_BLOCK / 4u) + j * RS_WG + gl_LocalInvocationIndex;
    if (q < nfq) {
      keysOut4[q] = keysIn4[q];
      valsOut4[q] = valsIn4[q];
    } else if (q == nfq && q * 4u < n) {  // the partial quad: element by element
      uvec4 k = keysIn4[q], v = valsIn4[q];
      keysOut4[q].x = k.x;
      valsOut4[q].x = v.x;
      if (q * 4u + 1u < n) { keysOut4[q].y = k.y; valsOut4[q].y = v.y; }
      if (q * 4u + 2u < n) { keysOut4[q].z = k.z; valsOut4[q].z = v.z; }
    }
  }
}
