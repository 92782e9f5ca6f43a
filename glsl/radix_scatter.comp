#version 460
// Pass step 3: each workgroup ranks its block's keys stably (logical invocation order, then position
// in the invocation's run) and writes key and value to offsets[block][digit] + rank among equal digits.
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer KeysIn { uvec4 keysIn4[]; };
layout(std430, binding = 2) readonly buffer ValsIn { uvec4 valsIn4[]; };
layout(std430, binding = 3) readonly buffer Offsets { uvec4 offsets4[]; };  // [block][16 digits]
layout(std430, binding = 4) writeonly buffer KeysOut { uint keysOut[]; };
layout(std430, binding = 5) writeonly buffer ValsOut { uint valsOut[]; };
layout(push_constant) uniform PC { RadixDigitPush pc; };

shared uvec4 sSub[RS_MAX_SUBGROUPS * 2u];

void main() {
  uint n = info[RS_INFO_COUNT];
  uint blocks = info[RS_INFO_BLOCKS];
  uint block = rsBlockIndex(info[RS_INFO_GRID_X]);
  if (block >= blocks) return;  // whole workgroup: uniform
  uint begin = block * RS_BLOCK + rsThread() * RS_ITEMS;
  uint mask = (1u << pc.bits) - 1u;

  // 1. Digit counts of this invocation's run (packed 16-bit pairs).
  uvec4 k4[RS_QUADS];
  RS_LOAD_RUN(k4, keysIn4, begin, n)
  uint c[8];
  [[unroll]] for (uint k = 0u; k < 8u; ++k) c[k] = 0u;
  [[unroll]] for (uint q = 0u; q < RS_QUADS; ++q)
    [[unroll]] for (uint j = 0u; j < 4u; ++j) {
      uint d = (k4[q][j] >> pc.shift) & mask;
      RS_COUNT(c, d, begin + 4u * q + j < n)
    }

  // 2. Exclusive scan over invocations: within the subgroup in registers, across subgroups through
  //    shared memory (subgroup 0 scans the subgroup totals).
  uvec4 cLo = uvec4(c[0], c[1], c[2], c[3]), cHi = uvec4(c[4], c[5], c[6], c[7]);
  uvec4 exLo = subgroupExclusiveAdd(cLo), exHi = subgroupExclusiveAdd(cHi);
  uvec4 totLo = subgroupAdd(cLo), totHi = subgroupAdd(cHi);
  if (subgroupElect()) {
    sSub[gl_SubgroupID * 2u] = totLo;
    sSub[gl_SubgroupID * 2u + 1u] = totHi;
  }
  barrier();
  if (gl_SubgroupID == 0u) {
    uvec4 runLo = uvec4(0u), runHi = uvec4(0u);
    for (uint s0 = 0u; s0 < gl_NumSubgroups; s0 += gl_SubgroupSize) {
      uint s = s0 + gl_SubgroupInvocationID;
      bool in_ = s < gl_NumSubgroups;
      uvec4 a = uvec4(0u), b = uvec4(0u);
      if (in_) {
        a = sSub[s * 2u];
        b = sSub[s * 2u + 1u];
      }
      uvec4 ea = subgroupExclusiveAdd(a) + runLo, eb = subgroupExclusiveAdd(b) + runHi;
      if (in_) {
        sSub[s * 2u] = ea;
        sSub[s * 2u + 1u] = eb;
      }
      runLo += subgroupAdd(a);
      runHi += subgroupAdd(b);
    }
  }
  barrier();
  uvec4 preLo = sSub[gl_SubgroupID * 2u] + exLo, preHi = sSub[gl_SubgroupID * 2u + 1u] + exHi;

  // 3. Output position of this invocation's first key of each digit.
  uint pos[RS_RADIX];
  [[unroll]] for (uint q = 0u; q < 4u; ++q) {
    uvec4 o = offsets4[block * 4u + q];
    uvec2 pre = q < 2u ? (q == 0u ? preLo.xy : preLo.zw) : (q == 2u ? preHi.xy : preHi.zw);
    pos[4u * q + 0u] = o.x + (pre.x & 0xFFFFu);
    pos[4u * q + 1u] = o.y + (pre.x >> 16u);
    pos[4u * q + 2u] = o.z + (pre.y & 0xFFFFu);
    pos[4u * q + 3u] = o.w + (pre.y >> 16u);
  }

  // 4. Scatter in run order.
  uvec4 v4[RS_QUADS];
  RS_LOAD_RUN(v4, valsIn4, begin, n)
  [[unroll]] for (uint q = 0u; q < RS_QUADS; ++q)
    [[unroll]] for (uint j = 0u; j < 4u; ++j) {
      uint key = k4[q][j];
      uint d = (key >> pc.shift) & mask;
      uint p = 0u;
      [[unroll]] for (uint k = 0u; k < RS_RADIX; ++k) {
        bool m = d == k;
        p = m ? pos[k] : p;
        pos[k] += m ? 1u : 0u;
      }
      if (begin + 4u * q + j < n) {
        keysOut[p] = key;
        valsOut[p] = v4[q][j];
      }
    }
}
