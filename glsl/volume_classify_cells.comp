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
layout(std430, set = 0, binding = NEBEL_VOL_IDS) readonly buffer Ids { uint ids[]; };
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) readonly buffer Count { uint visibleTets; };
layout(std430, set = 0, binding = NEBEL_VOL_FANS) writeonly buffer Fans { CellVertex fans[]; };
layout(push_constant) uniform Push { VolumeClassifyPush push; };

float orient(vec2 a, vec2 b, vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

void main() {
  uint local = gl_GlobalInvocationID.x;
  uint index = push.chunkFirst + local;
  if (local >= push.chunkTets || index >= visibleTets) return;
  uint cell = ids[index];
  uint base = local * 8u;
  vec3 origin = volume.relFromLattice[3].xyz;
  float near = frame.depthRange.x;
  vec3 v[8];
  float s[8];
  bool crossesNear = false;
  for (uint k = 0u; k < 8u; ++k) {
    vec4 pv = vertices[cells[cell * NEBEL_CELL_STRIDE + k]].positionValue;
    v[k] = pv.xyz + origin;
    s[k] = pv.w;
    crossesNear = crossesNear || dot(v[k], frame.cameraForward.xyz) < near;
  }
  vec4 lo4 = vec4(s[0], s[1], s[2], s[3]), hi4 = vec4(s[4], s[5], s[6], s[7]);
  uint coord = cells[cell * NEBEL_CELL_STRIDE + 8u];
  vec2 q[8];
  int n = 0;
  if (crossesNear) {
    // Screen box of the part beyond the near plane: corners there and the crossings of the 12 edges.
    vec2 lo = vec2(1e30), hi = vec2(-1e30);
    for (uint k = 0u; k < 8u; ++k) {
      float dk = dot(v[k], frame.cameraForward.xyz);
      if (dk >= near) {
        vec4 c = frame.clipFromWorld * vec4(v[k], 1.0);
        lo = min(lo, c.xy / c.w);
        hi = max(hi, c.xy / c.w);
      }
      for (uint axis = 0u; axis < 3u; ++axis) {
        uint m = k | (1u << axis);
        if (m == k) continue;
        float dm = dot(v[m], frame.cameraForward.xyz);
        if ((dk < near) == (dm < near)) continue;
        vec4 c = frame.clipFromWorld * vec4(mix(v[k], v[m], (near - dk) / (dm - dk)), 1.0);
        lo = min(lo, c.xy / c.w);
        hi = max(hi, c.xy / c.w);
      }
    }
    // One pixel wider: the box only bounds where its fragments look (their planes decide), and a box
    // edge exactly on the image of a face through the eye (an eye on a lattice plane) must not leave
    // that row of pixels to the neighbour's box alone, whose planes reject it (a crack).
    lo = max(lo - 2.0 * frame.viewport.zw, vec2(-1.0));
    hi = min(hi + 2.0 * frame.viewport.zw, vec2(1.0));
    if (lo.x < hi.x && lo.y < hi.y) {
      q[0] = lo;
      q[1] = vec2(hi.x, lo.y);
      q[2] = hi;
      q[3] = vec2(lo.x, hi.y);
      n = 4;
    }
    for (uint k = 0u; k < 8u; ++k) {
      vec2 p = q[min(int(k), max(n - 1, 0))];
      fans[base + k] = CellVertex(vec4(n > 0 ? p : vec2(0.0), 1.0, 1.0), lo4, hi4, coord, cell, 0u, 0u);
    }
    return;
  }
  vec2 p[8];
  for (uint k = 0u; k < 8u; ++k) {
    vec4 c = frame.clipFromWorld * vec4(v[k], 1.0);
    p[k] = c.xy / c.w;
  }
  // Convex hull (Andrew's monotone chain) of the 8 projected corners.
  for (int i = 1; i < 8; ++i) {  // insertion sort by (x, y)
    vec2 key = p[i];
    int j = i - 1;
    while (j >= 0 && (p[j].x > key.x || (p[j].x == key.x && p[j].y > key.y))) {
      p[j + 1] = p[j];
      --j;
    }
    p[j + 1] = key;
  }
  vec2 hull[16];
  int h = 0;
  for (int i = 0; i < 8; ++i) {  // lower hull
    while (h >= 2 && orient(hull[h - 2], hull[h - 1], p[i]) <= 0.0) --h;
    hull[h++] = p[i];
  }
  for (int i = 6, lower = h + 1; i >= 0; --i) {  // upper hull
    while (h >= lower && orient(hull[h - 2], hull[h - 1], p[i]) <= 0.0) --h;
    hull[h++] = p[i];
  }
  n = min(h - 1, 8);  // the last point repeats the first
  // The depth of the fan does not matter (fragments compute their own segment): use the nearest corner's.
  float zMax = 0.0;
  for (uint k = 0u; k < 8u; ++k) {
    vec4 c = frame.clipFromWorld * vec4(v[k], 1.0);
    zMax = max(zMax, c.z / c.w);
  }
  for (int k = 0; k < 8; ++k) {
    vec2 pt = n >= 3 ? hull[min(k, n - 1)] : vec2(0.0);
    fans[base + uint(k)] = CellVertex(vec4(pt, n >= 3 ? zMax : 0.0, 1.0), lo4, hi4, coord, cell, 0u, 0u);
  }
}
