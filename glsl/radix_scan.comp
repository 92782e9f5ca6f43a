#version 460
// Pass step 2: exclusive scan, in place, of the digit-major (digit, block) counts: afterwards
// hist[d * blocks + b] is where block b's keys with digit d start in the output. One workgroup walks
// the table in tiles of RS_WG * RS_ITEMS entries, carrying the running total (any table size).
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) buffer Hist { uint hist[]; };

shared uint sSum[RS_WG];

void main() {
  uint total = info[RS_INFO_BLOCKS] * RS_RADIX;
  uint t = gl_LocalInvocationIndex;
  uint carry = 0u;
  for (uint tile = 0u; tile < total; tile += RS_WG * RS_ITEMS) {
    uint base = tile + t * RS_ITEMS;
    uint v[RS_ITEMS];
    uint sum = 0u;
    [[unroll]] for (uint j = 0u; j < RS_ITEMS; ++j) {
      uint i = base + j;
      v[j] = i < total ? hist[i] : 0u;
      sum += v[j];
    }
    sSum[t] = sum;
    barrier();
    [[unroll]] for (uint off = 1u; off < RS_WG; off <<= 1u) {
      uint x = t >= off ? sSum[t - off] : 0u;
      barrier();
      sSum[t] += x;
      barrier();
    }
    uint run = carry + sSum[t] - sum;
    [[unroll]] for (uint j = 0u; j < RS_ITEMS; ++j) {
      uint i = base + j;
      if (i < total) hist[i] = run;
      run += v[j];
    }
    carry += sSum[RS_WG - 1u];
    barrier();  // sSum is rewritten by the next tile
  }
}
