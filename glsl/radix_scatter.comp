#version 460
// Pass step 3: each workgroup ranks its block's keys stably (invocation order, then position within
// the invocation's run) and writes key and value to hist[digit][block] + rank among equal digits.
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer KeysIn { uint keysIn[]; };
layout(std430, binding = 2) readonly buffer ValsIn { uint valsIn[]; };
layout(std430, binding = 3) readonly buffer Hist { uint hist[]; };
layout(std430, binding = 4) writeonly buffer KeysOut { uint keysOut[]; };
layout(std430, binding = 5) writeonly buffer ValsOut { uint valsOut[]; };
layout(push_constant) uniform PC { uint shift; uint bits; } pc;

shared uint sRow[RS_ROWS * RS_WG];
shared uint sPart[RS_ROWS * RS_RAKE];

void main() {
  uint n = info[RS_INFO_COUNT];
  uint blocks = info[RS_INFO_BLOCKS];
  uint block = rsBlockIndex(info[RS_INFO_GRID_X]);
  if (block >= blocks) return;  // whole workgroup: uniform
  uint t = gl_LocalInvocationIndex;
  uint begin = block * RS_BLOCK + t * RS_ITEMS;
  uint mask = (1u << pc.bits) - 1u;

  // 1. Per-invocation digit counts (packed 16-bit pairs).
  uint key[RS_ITEMS];
  uint c[RS_ROWS];
  [[unroll]] for (uint k = 0u; k < RS_ROWS; ++k) c[k] = 0u;
  [[unroll]] for (uint j = 0u; j < RS_ITEMS; ++j) {
    uint i = begin + j;
    key[j] = 0u;
    if (i < n) {
      key[j] = keysIn[i];
      uint d = (key[j] >> pc.shift) & mask;
      uint inc = 1u << ((d & 1u) * 16u);
      uint w = d >> 1u;
      [[unroll]] for (uint k = 0u; k < RS_ROWS; ++k) c[k] += w == k ? inc : 0u;
    }
  }
  [[unroll]] for (uint k = 0u; k < RS_ROWS; ++k) sRow[k * RS_WG + t] = c[k];
  barrier();

  // 2. Exclusive scan of each row over invocations (raking): segment-local prefixes in place,
  //    segment prefixes in sPart.
  uint r = t / RS_RAKE, seg = t % RS_RAKE;
  uint s = 0u;
  [[unroll]] for (uint j = 0u; j < RS_SEG; ++j) {
    uint idx = r * RS_WG + seg * RS_SEG + j;
    uint x = sRow[idx];
    sRow[idx] = s;
    s += x;
  }
  sPart[r * RS_RAKE + seg] = s;
  barrier();
  if (t < RS_ROWS) {
    uint run = 0u;
    for (uint j = 0u; j < RS_RAKE; ++j) {
      uint x = sPart[t * RS_RAKE + j];
      sPart[t * RS_RAKE + j] = run;
      run += x;
    }
  }
  barrier();

  // 3. Output position of this invocation's first key of each digit.
  uint pos[RS_RADIX];
  [[unroll]] for (uint k = 0u; k < RS_ROWS; ++k) {
    uint pre = sRow[k * RS_WG + t] + sPart[k * RS_RAKE + t / RS_SEG];
    pos[2u * k] = hist[(2u * k) * blocks + block] + (pre & 0xFFFFu);
    pos[2u * k + 1u] = hist[(2u * k + 1u) * blocks + block] + (pre >> 16u);
  }

  // 4. Scatter, in input order within the run.
  [[unroll]] for (uint j = 0u; j < RS_ITEMS; ++j) {
    uint i = begin + j;
    if (i < n) {
      uint d = (key[j] >> pc.shift) & mask;
      uint p = pos[0] + d + j;
      keysOut[i] = key[j] + p;
      valsOut[i] = valsIn[i];
    }
  }
}
