#version 460
// Pass step 1: the digit histogram of each workgroup's block, written digit-major:
// hist[digit * blocks + block].
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer Keys { uvec4 keys4[]; };
layout(std430, binding = 2) writeonly buffer Hist { uint hist[]; };
layout(push_constant) uniform PC { RadixDigitPush pc; };

shared uvec4 sSub[RS_MAX_SUBGROUPS * 2u];  // per subgroup: 8 words of packed counts

void main() {
  uint n = info[RS_INFO_COUNT];
  uint blocks = info[RS_INFO_BLOCKS];
  uint block = rsBlockIndex(info[RS_INFO_GRID_X]);
  if (block >= blocks) return;  // whole workgroup: uniform
  uint begin = block * RS_BLOCK + rsThread() * RS_ITEMS;
  uint mask = (1u << pc.bits) - 1u;

  uvec4 k4[RS_QUADS];
  RS_LOAD_RUN(k4, keys4, begin, n)
  uint c[8];
  [[unroll]] for (uint k = 0u; k < 8u; ++k) c[k] = 0u;
  [[unroll]] for (uint q = 0u; q < RS_QUADS; ++q)
    [[unroll]] for (uint j = 0u; j < 4u; ++j) {
      uint d = (k4[q][j] >> pc.shift) & mask;
      RS_COUNT(c, d, begin + 4u * q + j < n)
    }
  uvec4 lo = subgroupAdd(uvec4(c[0], c[1], c[2], c[3]));
  uvec4 hi = subgroupAdd(uvec4(c[4], c[5], c[6], c[7]));
  if (subgroupElect()) {
    sSub[gl_SubgroupID * 2u] = lo;
    sSub[gl_SubgroupID * 2u + 1u] = hi;
  }
  barrier();
  if (gl_SubgroupID == 0u) {
    uvec4 a = uvec4(0u), b = uvec4(0u);
    for (uint s = gl_SubgroupInvocationID; s < gl_NumSubgroups; s += gl_SubgroupSize) {
      a += sSub[s * 2u];
      b += sSub[s * 2u + 1u];
    }
    a = subgroupAdd(a);
    b = subgroupAdd(b);
    uint w[8] = uint[8](a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w);
    for (uint d = gl_SubgroupInvocationID; d < RS_RADIX; d += gl_SubgroupSize)
      hist[d * blocks + block] = (w[d >> 1u] >> ((d & 1u) * 16u)) & 0xFFFFu;
  }
}
