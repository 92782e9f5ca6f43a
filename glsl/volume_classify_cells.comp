#version 460
// Primitive "cells": per sorted lattice cell, its screen silhouette (the convex hull of its 8
// projected corners, at most 6 points for a parallelepiped; 8 slots, a fan of 6 triangles). Fragments
// integrate the ray through all of the cell's Kuhn tets themselves (volume_raster.glsl), so a ray
// costs one fragment per cell instead of one per tet, and a cell 6 triangles instead of ~21.
// Cells with a corner nearer than the near plane get a screen box at the near plane.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#include "volume_common.glsl"

layout(local_size_x = NEBEL_VOLUME_LOCAL_SIZE) in;
layout(set = 0, binding = NEBEL_VOL_FRAME) uniform Frame { FrameUniforms frame; };
layout(set = 0, binding = NEBEL_VOL_UNIFORMS) uniform Volume { VolumeUniforms volume; };
#include "volume_source.glsl"  // cells are the lattice's: vertices and cells
#include "silhouette.glsl"
layout(std430, set = 0, binding = NEBEL_VOL_IDS) readonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) readonly buffer Count { uint visibleTets; };
layout(std430, set = 0, binding = NEBEL_VOL_FANS) writeonly buffer Fans { CellVertex fans[]; };
layout(push_constant) uniform Push { VolumeClassifyPush push; };

void main() {
  uint local = gl_GlobalInvocationID.x;
  uint index = push.chunkFirst + local;
  if (local >= push.chunkTets || index >= visibleTets) return;
  uint cell = ids[index];
  uint base = local * 8u;
  vec3 origin = volume.relFromLattice[3].xyz;
  vec3 v[8];
  float s[8];
  for (uint k = 0u; k < 8u; ++k) {
    vec4 pv = vertices[cells[cell * NEBEL_CELL_STRIDE + k]].positionValue;
    v[k] = pv.xyz + origin;
    s[k] = pv.w;
  }
  vec4 lo4 = vec4(s[0], s[1], s[2], s[3]), hi4 = vec4(s[4], s[5], s[6], s[7]);
  uint coord = cells[cell * NEBEL_CELL_STRIDE + 8u];
  // No dilation: neighbouring cells' hulls share their edges bitwise, so the rasteriser gives a pixel
  // on a shared edge to exactly one of them (volume_raster.glsl relies on that for faces seen edge-on).
  vec2 q[8];
  float depth;
  int n = boxSilhouette(v, 0.0, q, depth);
  for (uint k = 0u; k < 8u; ++k)
    fans[base + k] = CellVertex(vec4(q[k], n > 0 ? depth : 0.0, 1.0), lo4, hi4, coord, cell, 0u, 0u);
}
