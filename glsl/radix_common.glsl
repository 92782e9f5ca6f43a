// Helpers of the radix sort (its constants and push blocks, shared with C++, are in shared.h).
//
// 4-bit digits. A workgroup of RS_WG invocations owns a contiguous block of RS_BLOCK keys, each
// invocation a contiguous run of RS_ITEMS keys, in the logical invocation order
// gl_SubgroupID * gl_SubgroupSize + gl_SubgroupInvocationID (full subgroups: RS_WG is a multiple of the
// subgroup size; equal to gl_LocalInvocationIndex on lavapipe). Ranking is by that order, then by
// position in the run: exactly stable.
//
// lavapipe notes (Mesa 22.3): every buffer or shared-memory access whose address differs across the 8
// SIMD lanes is a scalar loop over the lanes, with a vec4 load costing about one loop. So keys and
// values are read as uvec4 (a contiguous run per invocation), digit counts live in registers (two
// 16-bit counters per uint), and scans use subgroup arithmetic with one shared-memory level.
#ifndef RADIX_COMMON_GLSL
#define RADIX_COMMON_GLSL

#extension GL_EXT_control_flow_attributes : require
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_arithmetic : require

#extension GL_GOOGLE_include_directive : require
#include "shared.h"

#define RS_QUADS (RS_ITEMS / 4u)
#define RS_BLOCK (RS_WG * RS_ITEMS)
#define RS_MAX_SUBGROUPS RS_WG  // bound for shared arrays (subgroup size >= 1)

// Block index of this workgroup (2D grid when there are more than 65535 blocks).
uint rsBlockIndex(uint gridX) { return gl_WorkGroupID.y * gridX + gl_WorkGroupID.x; }

uint rsThread() { return gl_SubgroupID * gl_SubgroupSize + gl_SubgroupInvocationID; }

// Adds one to the 4-bit digit d's 16-bit counter in c (digit d: word d >> 1, half d & 1) when valid.
#define RS_COUNT(c, d, valid)                                              \
  {                                                                        \
    uint inc_ = (valid) ? (1u << (((d) & 1u) * 16u)) : 0u;                 \
    uint w_ = (d) >> 1u;                                                   \
    c[0] += w_ == 0u ? inc_ : 0u; c[1] += w_ == 1u ? inc_ : 0u;            \
    c[2] += w_ == 2u ? inc_ : 0u; c[3] += w_ == 3u ? inc_ : 0u;            \
    c[4] += w_ == 4u ? inc_ : 0u; c[5] += w_ == 5u ? inc_ : 0u;            \
    c[6] += w_ == 6u ? inc_ : 0u; c[7] += w_ == 7u ? inc_ : 0u;            \
  }

// Loads the run of RS_ITEMS words at element `begin` (a multiple of 4) of `buf` (a uvec4[] member)
// into uvec4 out[RS_QUADS], reading only elements < n (the one partial quad with scalar loads).
#define RS_LOAD_RUN(out, buf, begin, n)                                    \
  {                                                                        \
    uint q0_ = (begin) >> 2u, nfq_ = (n) >> 2u;                            \
    [[unroll]] for (uint q_ = 0u; q_ < RS_QUADS; ++q_) {                   \
      out[q_] = uvec4(0u);                                                 \
      if (q0_ + q_ < nfq_) out[q_] = buf[q0_ + q_];                        \
    }                                                                      \
    uint pq_ = nfq_ - q0_;                                                 \
    if (pq_ < RS_QUADS && nfq_ * 4u < (n)) {                               \
      uvec4 p_ = uvec4(0u);                                                \
      p_.x = buf[nfq_].x;                                                  \
      if (nfq_ * 4u + 1u < (n)) p_.y = buf[nfq_].y;                        \
      if (nfq_ * 4u + 2u < (n)) p_.z = buf[nfq_].z;                        \
      [[unroll]] for (uint q_ = 0u; q_ < RS_QUADS; ++q_)                   \
        if (q_ == pq_) out[q_] = p_;                                       \
    }                                                                      \
  }

#endif
