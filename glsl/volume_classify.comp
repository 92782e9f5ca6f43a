#version 460
// Projection classes (Shirley & Tuchman 1990) of the sorted tets of one chunk: per tet 5 fan
// vertices in sorted order (a thick vertex and 4 silhouette slots; 12 indices of a static index buffer
// make 4 triangles). Everything is in camera-relative 3D (eye at the origin), so the thick vertex is
// exact: class 1 = ray eye->interior vertex against the opposite face, class 2 = the eye ray through
// the crossing of two edges (planes through the eye and each edge).
// Interpolation (after Kraus, Qiao & Ebert 2004): the thick vertex sits at the FRONT point, so each fan
// triangle lies in one front face, and its back counterpart (the back points of its vertices) in one
// back face. Sf and the front depth (1 / gl_FragCoord.w) interpolate perspective-correctly with the
// front w. On the back face the perspective-correct values are screen-linear interpolations of
// Sb / w_back and 1 / w_back (w = planar depth); they are sent as Sb w_front / w_back and
// w_front / w_back through ordinary perspective-correct interpolation, whose result times
// gl_FragCoord.w (= the screen-linear 1 / w_front) is exactly that. (Not `noperspective`: clipped
// triangles would interpolate it in clip space.) So (Sf, Sb, l) are exact per fragment, not the
// linear-in-screen approximation of the thick vertex's l that the classic method draws.
// Tets that cross the near plane, or have a face seen edge-on (its plane through the eye), get a
// screen-space box at the near plane instead (one pixel wider than their part beyond it), and their
// fragments compute the segment from the tet's planes.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#include "volume_common.glsl"

layout(local_size_x = NEBEL_VOLUME_LOCAL_SIZE) in;
layout(set = 0, binding = NEBEL_VOL_FRAME) uniform Frame { FrameUniforms frame; };
layout(set = 0, binding = NEBEL_VOL_UNIFORMS) uniform Volume { VolumeUniforms volume; };
#include "volume_source.glsl"  // NEBEL_TET_SOURCE: this variant's primitives
#if NEBEL_TET_SOURCE == NEBEL_SOURCE_LATTICE
layout(std430, set = 0, binding = NEBEL_VOL_IDS) readonly buffer Ids { uint ids[]; };
#endif
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) readonly buffer Count { uint visibleTets; };
layout(std430, set = 0, binding = NEBEL_VOL_FANS) writeonly buffer Fans { FanVertex fans[]; };
layout(push_constant) uniform Push { VolumeClassifyPush push; };

vec4 toClip(vec3 p) { return frame.clipFromWorld * vec4(p, 1.0); }
float cross2(vec2 a, vec2 b) { return a.x * b.y - a.y * b.x; }
float orient(vec2 a, vec2 b, vec2 c) { return cross2(b - a, c - a); }

void emit(uint slot, vec4 clip, vec3 attr, uint id) { fans[slot] = FanVertex(clip, attr, id); }

// Attributes of a fan vertex whose ray enters at `front` with value sf and leaves at `back` with sb.
// The scalars in the unit tableLimits.w (a power of two: exact): the rasteriser's plane setup
// multiplies an attribute's differences by pixel distances, which overflowed for values near 1e38
// (lavapipe: pcp and preintegrated fans off by 100x).
vec3 fanAttr(float sf, float sb, vec3 front, vec3 back) {
  float ratio = dot(front, frame.cameraForward.xyz) / dot(back, frame.cameraForward.xyz);
  return vec3(sf * volume.tableLimits.z, sb * ratio * volume.tableLimits.z, ratio);
}
vec3 silhouetteAttr(float s) { return vec3(s * volume.tableLimits.z, s * volume.tableLimits.z, 1.0); }

void emitNothing(uint base) {
  for (uint k = 0u; k < 5u; ++k) emit(base + k, vec4(0.0, 0.0, 0.0, 1.0), vec3(0.0), 0u);
}

// A screen box at the near plane around the part of the tet beyond it (the vertices there and the
// edges' crossings; an edge-on tet lies beyond it: its box bounds its 4 vertices): its fragments take
// the segment from the tet's planes.
void emitNearBox(uint base, uint tet, vec3 v[4], float depth[4], float near) {
  vec2 lo = vec2(1e30), hi = vec2(-1e30);
  for (uint j = 0u; j < 4u; ++j) {
    if (depth[j] >= near) {
      vec4 c = toClip(v[j]);
      lo = min(lo, c.xy / c.w);
      hi = max(hi, c.xy / c.w);
    }
    for (uint k = j + 1u; k < 4u; ++k) {
      if ((depth[j] < near) == (depth[k] < near)) continue;
      vec3 x = mix(v[j], v[k], (near - depth[j]) / (depth[k] - depth[j]));
      vec4 c = toClip(x);
      lo = min(lo, c.xy / c.w);
      hi = max(hi, c.xy / c.w);
    }
  }
  // One pixel wider: the box only bounds where its fragments look (their planes decide), and a box
  // edge exactly on the image of a face through the eye (an eye on a lattice plane) must not leave
  // that row of pixels to the neighbour's box alone, whose planes reject it (a crack).
  lo = max(lo - 2.0 * frame.viewport.zw, vec2(-1.0));
  hi = min(hi + 2.0 * frame.viewport.zw, vec2(1.0));
  if (!(lo.x < hi.x && lo.y < hi.y)) {
    emitNothing(base);
    return;
  }
  uint id = tet | NEBEL_FAN_EXACT;
  vec2 mid = 0.5 * (lo + hi);
  emit(base + 0u, vec4(mid, 1.0, 1.0), vec3(0.0), id);  // z = w: the near plane in reversed Z
  emit(base + 1u, vec4(lo.x, lo.y, 1.0, 1.0), vec3(0.0), id);
  emit(base + 2u, vec4(hi.x, lo.y, 1.0, 1.0), vec3(0.0), id);
  emit(base + 3u, vec4(hi.x, hi.y, 1.0, 1.0), vec3(0.0), id);
  emit(base + 4u, vec4(lo.x, hi.y, 1.0, 1.0), vec3(0.0), id);
}

void main() {
  uint local = gl_GlobalInvocationID.x;
  uint index = push.chunkFirst + local;
  if (local >= push.chunkTets || index >= visibleTets) return;
#if NEBEL_TET_SOURCE == NEBEL_SOURCE_LATTICE
  uint tet = ids[index];
#else
  uint tet = index;  // the CPU's list is already in drawing order
#endif
  vec3 v[4];
  vec4 sv;
  uint key[4];
  uvec4 vertexIndex;
  loadTet(tet, v, sv, key, vertexIndex);
  float s[4] = float[4](sv.x, sv.y, sv.z, sv.w);
  uint base = local * 5u;
  // Cloud fragments need the barycentrics (for g): every cloud fan is exact.
  bool exactMethod = (volume.counts.w & NEBEL_METHOD_EXACT_SEGMENTS) != 0u || (volume.counts.z & NEBEL_CLOUD) != 0u;
  float near = frame.depthRange.x;
  vec3 forward = frame.cameraForward.xyz;
  float depth[4];
  bool crossesNear = false;
  for (uint j = 0u; j < 4u; ++j) {
    depth[j] = dot(v[j], forward);
    crossesNear = crossesNear || depth[j] < near;
  }
  // A face whose plane passes through the eye is seen edge-on: the fans of its two tets would not share
  // bitwise the same silhouette vertices along its image (each computes its own thick vertex), so pixels
  // there would be covered twice or not at all. Such tets are drawn as boxes too; their fragments decide
  // from the planes which of the two takes a ray in the face (volume_raster.glsl takesEdgeOnRay).
  bool edgeOn = false;
  for (int i = 0; i < 4; ++i) {
    vec3 a = v[(i + 1) & 3], n = cross(v[(i + 2) & 3] - a, v[(i + 3) & 3] - a);
    edgeOn = edgeOn || (dot(n, n) > 0.0 && abs(dot(n, a)) <= kEdgeOnPlane * length(n) * length(a));
  }

  if (crossesNear || edgeOn) {
    emitNearBox(base, tet, v, depth, near);
    return;
  }

  vec4 clip[4];
  vec2 q[4];
  for (uint j = 0u; j < 4u; ++j) {
    clip[j] = toClip(v[j]);
    q[j] = clip[j].xy / clip[j].w;
  }
  uint id = exactMethod ? (tet | NEBEL_FAN_EXACT) : tet;

  // Class 1: the vertex deepest inside the triangle of the other three (largest smallest barycentric).
  const uvec3 others[4] = uvec3[4](uvec3(1, 2, 3), uvec3(0, 3, 2), uvec3(0, 1, 3), uvec3(0, 2, 1));
  int interior = -1;
  float best = -1e30;
  for (int i = 0; i < 4; ++i) {
    uvec3 o = others[i];
    float area = orient(q[o.x], q[o.y], q[o.z]);
    if (abs(area) < 1e-20) continue;
    float b0 = orient(q[o.y], q[o.z], q[i]) / area;
    float b1 = orient(q[o.z], q[o.x], q[i]) / area;
    float b2 = 1.0 - b0 - b1;
    float m = min(b0, min(b1, b2));
    if (m > best) {
      best = m;
      interior = i;
    }
  }
  if (interior < 0) {  // the tet projects to a line or a point: it covers no pixel
    emitNothing(base);
    return;
  }
  if (best >= 0.0) {
    uvec3 o = others[interior];
    vec3 vi = v[interior], vj = v[o.x], vk = v[o.y], vl = v[o.z];
    vec3 n = cross(vk - vj, vl - vj);
    float den = dot(n, vi);
    float t = abs(den) > 0.0 ? dot(n, vj) / den : 1.0;  // P = t vi lies on the opposite face
    vec3 P = t * vi;
    float nn = dot(n, n);
    float lj = dot(cross(vk - P, vl - P), n) / nn;
    float lk = dot(cross(vl - P, vj - P), n) / nn;
    float ll = 1.0 - lj - lk;
    float sP = lj * s[o.x] + lk * s[o.y] + ll * s[o.z];
    bool vertexInFront = t >= 1.0;
    vec3 front = vertexInFront ? vi : P;
    vec3 attr = vertexInFront ? fanAttr(s[interior], sP, vi, P) : fanAttr(sP, s[interior], P, vi);
    emit(base + 0u, toClip(front), attr, id);
    emit(base + 1u, clip[o.x], silhouetteAttr(s[o.x]), id);
    emit(base + 2u, clip[o.y], silhouetteAttr(s[o.y]), id);
    emit(base + 3u, clip[o.z], silhouetteAttr(s[o.z]), id);
    emit(base + 4u, clip[o.z], silhouetteAttr(s[o.z]), id);  // repeats: the 3rd triangle is empty
    return;
  }

  // Class 2: the pair of opposite edges whose screen projections cross most clearly.
  const uvec4 pairs[3] = uvec4[3](uvec4(0, 1, 2, 3), uvec4(0, 2, 1, 3), uvec4(0, 3, 1, 2));
  uvec4 e = pairs[0];
  float bestCross = 1e30;
  for (int k = 0; k < 3; ++k) {
    uvec4 c = pairs[k];
    float o1 = orient(q[c.x], q[c.y], q[c.z]) * orient(q[c.x], q[c.y], q[c.w]);
    float o2 = orient(q[c.z], q[c.w], q[c.x]) * orient(q[c.z], q[c.w], q[c.y]);
    float m = max(o1, o2);  // both negative when the segments cross
    if (m < bestCross) {
      bestCross = m;
      e = c;
    }
  }
  vec3 a = v[e.x], b = v[e.y], c = v[e.z], d = v[e.w];
  vec3 ncd = cross(c, d), nab = cross(a, b);
  float da = dot(ncd, a - b), dc = dot(nab, c - d);
  float alpha = abs(da) > 0.0 ? clamp(dot(ncd, a) / da, 0.0, 1.0) : 0.5;
  float beta = abs(dc) > 0.0 ? clamp(dot(nab, c) / dc, 0.0, 1.0) : 0.5;
  vec3 X = mix(a, b, alpha), Y = mix(c, d, beta);
  float sX = mix(s[e.x], s[e.y], alpha), sY = mix(s[e.z], s[e.w], beta);
  bool xInFront = dot(X, X) <= dot(Y, Y);
  emit(base + 0u, toClip(xInFront ? X : Y), xInFront ? fanAttr(sX, sY, X, Y) : fanAttr(sY, sX, Y, X), id);
  emit(base + 1u, clip[e.x], silhouetteAttr(s[e.x]), id);
  emit(base + 2u, clip[e.z], silhouetteAttr(s[e.z]), id);
  emit(base + 3u, clip[e.y], silhouetteAttr(s[e.y]), id);
  emit(base + 4u, clip[e.w], silhouetteAttr(s[e.w]), id);
}
