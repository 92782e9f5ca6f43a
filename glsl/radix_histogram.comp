#version 460
// Pass step 1: the digit histogram of each workgroup's block, written digit-major:
// hist[digit * blocks + block].
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = RS_WG) in;
layout(std430, binding = 0) readonly buffer Info { uint info[]; };
layout(std430, binding = 1) readonly buffer Keys { uint keys[]; };
layout(std430, binding = 2) writeonly buffer Hist { uint hist[]; };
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

  uint c0 = 0u, c1 = 0u, c2 = 0u, c3 = 0u, c4 = 0u, c5 = 0u, c6 = 0u, c7 = 0u;
  uint base = block * RS_BLOCK + t;
#define COUNT(J) { uint i = base + (J) * RS_WG; if (i < n) { uint d = (keys[i] >> pc.shift) & mask; \
    uint inc = 1u << ((d & 1u) * 16u); uint w = d >> 1u; \
    c0 += w == 0u ? inc : 0u; c1 += w == 1u ? inc : 0u; c2 += w == 2u ? inc : 0u; c3 += w == 3u ? inc : 0u; \
    c4 += w == 4u ? inc : 0u; c5 += w == 5u ? inc : 0u; c6 += w == 6u ? inc : 0u; c7 += w == 7u ? inc : 0u; } }
  COUNT(0) COUNT(1) COUNT(2) COUNT(3) COUNT(4) COUNT(5) COUNT(6) COUNT(7)
  COUNT(8) COUNT(9) COUNT(10) COUNT(11) COUNT(12) COUNT(13) COUNT(14) COUNT(15)
  sRow[0 * RS_WG + t] = c0; sRow[1 * RS_WG + t] = c1; sRow[2 * RS_WG + t] = c2; sRow[3 * RS_WG + t] = c3;
  sRow[4 * RS_WG + t] = c4; sRow[5 * RS_WG + t] = c5; sRow[6 * RS_WG + t] = c6; sRow[7 * RS_WG + t] = c7;
  barrier();
  // Raking: thread t sums RS_SEG words of row r.
  uint r = t / RS_RAKE, seg = t % RS_RAKE;
  uint s = 0u;
  [[unroll]] for (uint j = 0u; j < RS_SEG; ++j) s += sRow[r * RS_WG + seg * RS_SEG + j];
  sPart[r * RS_RAKE + seg] = s;
  barrier();
  if (t < RS_RADIX) {
    uint row = t >> 1u;
    uint total = 0u;
    for (uint j = 0u; j < RS_RAKE; ++j) total += sPart[row * RS_RAKE + j];
    hist[t * blocks + block] = (total >> ((t & 1u) * 16u)) & 0xFFFFu;
  }
}
