// Shared constants of the radix sort (src/render/radix_sort.cpp mirrors them; keep in sync).
// 4-bit digits; a workgroup of RS_WG invocations owns a contiguous block of RS_BLOCK keys, each
// invocation a contiguous run of RS_ITEMS keys (sequential per-lane loops suit lavapipe).
#ifndef RADIX_COMMON_GLSL
#define RADIX_COMMON_GLSL

#extension GL_EXT_control_flow_attributes : require

#define RS_WG 256u
#define RS_ITEMS 16u
#define RS_BLOCK (RS_WG * RS_ITEMS)
#define RS_RADIX 16u
// Per-invocation digit counts are packed two per uint (16-bit fields; a block has < 65536 keys):
// RS_ROWS words per invocation.
#define RS_ROWS 8u
// Raking reduction/scan over the RS_WG invocations of each row: RS_RAKE threads per row, each summing
// RS_SEG consecutive invocations' words. RS_ROWS * RS_RAKE == RS_WG.
#define RS_RAKE (RS_WG / RS_ROWS)
#define RS_SEG (RS_WG / RS_RAKE)

// Info buffer (written by radix_args.comp), in uints.
#define RS_INFO_COUNT 0
#define RS_INFO_BLOCKS 1
#define RS_INFO_GRID_X 2
#define RS_INFO_BLOCK_DISPATCH 4  // VkDispatchIndirectCommand: blocks as (x, y, 1)
#define RS_INFO_SCAN_DISPATCH 8   // (1, 1, 1), or (0, 1, 1) when count == 0

// Block index of this workgroup (2D grid when there are more than 65535 blocks).
uint rsBlockIndex(uint gridX) { return gl_WorkGroupID.y * gridX + gl_WorkGroupID.x; }

#endif
