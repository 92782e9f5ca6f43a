#version 460
// Reads the element count written earlier on the GPU and writes the sort's dispatch sizes.
#extension GL_GOOGLE_include_directive : require
#include "radix_common.glsl"

layout(local_size_x = 1) in;
layout(std430, binding = 0) readonly buffer CountBuf { uint countData[]; };
layout(std430, binding = 1) writeonly buffer Info { uint info[]; };
layout(push_constant) uniform PC { RadixArgsPush pc; };

void main() {
  uint n = min(countData[pc.countIndex], pc.maxCount);
  uint blocks = (n + RS_BLOCK - 1u) / RS_BLOCK;
  uint gx = min(blocks, 65535u);
  uint gy = gx == 0u ? 1u : (blocks + gx - 1u) / gx;
  info[RS_INFO_COUNT] = n;
  info[RS_INFO_BLOCKS] = blocks;
  info[RS_INFO_GRID_X] = max(gx, 1u);
  info[3] = 0u;
  info[RS_INFO_BLOCK_DISPATCH + 0] = gx;
  info[RS_INFO_BLOCK_DISPATCH + 1] = gy;
  info[RS_INFO_BLOCK_DISPATCH + 2] = 1u;
  info[RS_INFO_BLOCK_DISPATCH + 3] = 0u;
  info[RS_INFO_SCAN_DISPATCH + 0] = blocks > 0u ? 1u : 0u;
  info[RS_INFO_SCAN_DISPATCH + 1] = 1u;
  info[RS_INFO_SCAN_DISPATCH + 2] = 1u;
  info[RS_INFO_SCAN_DISPATCH + 3] = 0u;
}
