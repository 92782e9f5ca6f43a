#version 460
// Cull + keys: one invocation per cell. Cells entirely outside one frustum plane are dropped; each
// remaining Kuhn tet (skipping all-zero ones when zero is empty) appends (sort key, tet id). Key =
// maxKey - (4 x L1 cell distance from the eye's cell + inversions): ascending is back to front
// (src/volume/kuhn.h proves the order). Append order varies, the image does not: equal keys never
// meet on one ray. Specialization constant 0 = 1 (quality.sort_key "centroid") keys each tet (cell)
// by its centroid's eye distance instead, as VTK's projected tetrahedra do: maxKey - distance x
// eyeLattice.w, quantised to maxKey + 1 steps over the volume's farthest distance. Approximate (wrong
// wherever a larger tet's centroid is nearer than a smaller neighbour's), and ties meet in append order.
// A constant, not a branch: on lavapipe an untaken branch still costs.
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_arithmetic : require
#extension GL_KHR_shader_subgroup_ballot : require
#include "shared.h"
#include "volume_common.glsl"

layout(local_size_x = NEBEL_VOLUME_LOCAL_SIZE) in;
layout(constant_id = 0) const uint kCentroidKey = 0u;
layout(set = 0, binding = NEBEL_VOL_FRAME) uniform Frame { FrameUniforms frame; };
layout(set = 0, binding = NEBEL_VOL_UNIFORMS) uniform Volume { VolumeUniforms volume; };
#include "volume_source.glsl"  // the lattice: vertices and cells
layout(std430, set = 0, binding = NEBEL_VOL_KEYS) writeonly buffer Keys { uint keys[]; };
layout(std430, set = 0, binding = NEBEL_VOL_IDS) writeonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) buffer Count { uint visibleTets; };

// Centroid order: farther is a smaller key (ascending = back to front).
uint centroidKey(vec3 lattice) {
  float d = length((volume.relFromLattice * vec4(lattice, 1.0)).xyz);
  return volume.counts.y - min(uint(d * volume.eyeLattice.w), volume.counts.y);
}

void main() {
  uint cell = gl_GlobalInvocationID.x;
  uint mask = 0u;  // bit p: tet p is drawn
  uint tetKeys[6];
  if (cell < volume.counts.x) {
    uint outside = 0x3Fu;  // frustum planes every corner is outside of
    float values[8];
    for (uint k = 0u; k < 8u; ++k) {
      vec4 v = vertices[cells[cell * NEBEL_CELL_STRIDE + k]].positionValue;
      values[k] = v.w;
      vec4 c = frame.clipFromWorld * vec4(v.xyz + (volume.relFromLattice[3].xyz), 1.0);
      uint code = (c.x < -c.w ? 1u : 0u) | (c.x > c.w ? 2u : 0u) | (c.y < -c.w ? 4u : 0u) | (c.y > c.w ? 8u : 0u) |
                  (c.z > c.w ? 16u : 0u) |  // reversed Z: nearer than the near plane
                  (c.z < 0.0 ? 32u : 0u);   // beyond the far plane
      outside &= code;
    }
    if (outside == 0u) {
      ivec3 c = unpackCell(cells[cell * NEBEL_CELL_STRIDE + 8u]);
      vec3 eye = volume.eyeLattice.xyz;
      ivec3 e = ivec3(clamp(floor(eye), vec3(-1.0), vec3(volume.vertexDims.xyz - 1)));  // clamp before int: far eyes
      ivec3 d = mix(c - e, e - c, lessThan(c, e));
      uint base = 4u * uint(d.x + d.y + d.z);
      vec3 u = eye - vec3(c);
      bool skipZero = (volume.counts.z & NEBEL_ZERO_IS_EMPTY) != 0u;
      bool cellsMode = (volume.counts.z & NEBEL_CELLS) != 0u;
      if (cellsMode) {  // one primitive per cell: its fragments integrate all 6 tets
        tetKeys[0] = kCentroidKey != 0u ? centroidKey(vec3(c) + 0.5) : volume.counts.y - base;
        mask = 1u;
      }
      for (uint p = 0u; p < 6u && !cellsMode; ++p) {
        if (skipZero && values[kKuhnCorners[4u * p + 0u]] == 0.0 && values[kKuhnCorners[4u * p + 1u]] == 0.0 &&
            values[kKuhnCorners[4u * p + 2u]] == 0.0 && values[kKuhnCorners[4u * p + 3u]] == 0.0)
          continue;
        ivec3 a = kKuhnAxes[p];
        uint inversions = uint(u[a.x] < u[a.y]) + uint(u[a.x] < u[a.z]) + uint(u[a.y] < u[a.z]);
        if (kCentroidKey != 0u) {
          vec3 mid = vec3(c);
          for (uint j = 0u; j < 4u; ++j) {
            uint k = kKuhnCorners[4u * p + j];
            mid += 0.25 * vec3(float(k & 1u), float((k >> 1) & 1u), float(k >> 2));
          }
          tetKeys[p] = centroidKey(mid);  // the tet's centroid
        } else {
          tetKeys[p] = volume.counts.y - (base + inversions);
        }
        mask |= 1u << p;
      }
    }
  }
  // One atomic per subgroup: the subgroup's total, then each invocation's exclusive prefix.
  uint mine = bitCount(mask);
  uint total = subgroupAdd(mine);
  uint first = 0u;
  if (subgroupElect() && total > 0u) first = atomicAdd(visibleTets, total);
  first = subgroupBroadcastFirst(first) + subgroupExclusiveAdd(mine);
  for (uint p = 0u; p < 6u; ++p) {
    if ((mask & (1u << p)) == 0u) continue;
    if ((volume.counts.w & NEBEL_METHOD_UNORDERED) == 0u) keys[first] = tetKeys[p];  // pcp: no sort, no keys
    ids[first] = (volume.counts.z & NEBEL_CELLS) != 0u ? cell : cell * 6u + p;
    ++first;
  }
}
