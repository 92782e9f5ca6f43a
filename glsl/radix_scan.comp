#version 460
// Pass step 2: exclusive scan of the digit-major (digit, block) counts hist[d * blocks + b], written
// block-major: offsets[b * 16 + d] is where block b's keys with digit d start in the output. One
// workgroup walks the table in tiles of RS_WG * RS_ITEMS entries, carrying the running total, so any
// table size works (10 M keys: 1221 blocks, 19.5 k entries, 3 tiles).
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer Hist { uvec4 hist4[]; };  // padded to whole tiles
layout(std430, binding = 2) writeonly buffer Offsets { uint offsets[]; };

shared uint sSub[RS_MAX_SUBGROUPS];
shared uint sTotal;

void main() {
  uint blocks = info[RS_INFO_BLOCKS];
  uint total = blocks * RS_RADIX;
  uint t = rsThread();
  uint carry = 0u;
  for (uint tile = 0u; tile < total; tile += RS_WG * RS_ITEMS) {
    uint base = tile + t * RS_ITEMS;
    uvec4 v[RS_QUADS];
    uint sum = 0u;
    [[unroll]] for (uint q = 0u; q < RS_QUADS; ++q) {
      v[q] = uvec4(0u);
      if (base + 4u * q < total) v[q] = hist4[(base >> 2u) + q];  // total is a multiple of 16
      sum += v[q].x + v[q].y + v[q].z + v[q].w;
    }
    uint ex = subgroupExclusiveAdd(sum);
    uint subTotal = subgroupAdd(sum);
    if (subgroupElect()) sSub[gl_SubgroupID] = subTotal;
    barrier();
    if (gl_SubgroupID == 0u) {
      uint run = 0u;
      for (uint s0 = 0u; s0 < gl_NumSubgroups; s0 += gl_SubgroupSize) {
        uint s = s0 + gl_SubgroupInvocationID;
        uint x = s < gl_NumSubgroups ? sSub[s] : 0u;
        uint e = subgroupExclusiveAdd(x) + run;
        if (s < gl_NumSubgroups) sSub[s] = e;
        run += subgroupAdd(x);
      }
      if (subgroupElect()) sTotal = run;
    }
    barrier();
    uint r = carry + sSub[gl_SubgroupID] + ex;
    [[unroll]] for (uint q = 0u; q < RS_QUADS; ++q)
      [[unroll]] for (uint j = 0u; j < 4u; ++j) {
        uint e = base + 4u * q + j;
        if (e < total) offsets[(e % blocks) * RS_RADIX + e / blocks] = r;
        r += v[q][j];
      }
    carry += sTotal;
    barrier();  // sSub and sTotal are rewritten by the next tile
  }
}
