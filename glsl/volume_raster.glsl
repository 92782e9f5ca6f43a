// The volume fragment stage, shared by the three methods (define NEBEL_RASTER before including):
// obtain the segment of this pixel's ray in the tet (interpolated fan attributes, or exactly from the
// tet's planes), clip it per fragment against the near plane and the opaque depth (terrain and ground
// cut clouds, a camera inside a cloud sees it), then integrate: table, exact, or emission only.
// NEBEL_RASTER is 0 (preintegrated), 1 (exact) or 2 (pcp): plain integers for the preprocessor.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#include "volume_common.glsl"

layout(set = 0, binding = 0) uniform Frame { FrameUniforms frame; };
layout(set = 0, binding = 1) uniform Volume { VolumeUniforms volume; };
layout(std430, set = 0, binding = 2) readonly buffer Vertices { VolumeVertex vertices[]; };
layout(std430, set = 0, binding = 3) readonly buffer Cells { uint cells[]; };
layout(set = 0, binding = 4) uniform sampler2D opaqueDepth;
#define NEBEL_TRANSFER_SET 0
#define NEBEL_TRANSFER_BINDING 5
#include "optics.glsl"
#if NEBEL_RASTER == 0
layout(set = 0, binding = 6) uniform sampler3D preintTable;
#endif

layout(location = 0) in float inFront;
layout(location = 1) in vec2 inBack;
layout(location = 2) flat in uint inId;
layout(location = 0) out vec4 outColor;

// Planar depth from reversed-Z depth: z = n (f - d) / (d (f - n)).
float planarDepth(float z) {
  float n = frame.depthRange.x, f = frame.depthRange.y;
  return n * f / (z * (f - n) + n);
}

// The ray eye + t dir (t = planar depth) through tet `tet`: entry and exit depths and the scalar there.
bool tetSegment(uint tet, vec3 dir, out float tIn, out float tOut, out float sIn, out float sOut) {
  uint cell = tet / 6u, p = tet % 6u;
  vec3 v[4];
  float s[4];
  vec3 origin = volume.relFromLattice[3].xyz;
  for (uint j = 0u; j < 4u; ++j) {
    vec4 pv = vertices[cells[cell * CELL_STRIDE + kKuhnCorners[4u * p + j]]].positionValue;
    v[j] = pv.xyz + origin;
    s[j] = pv.w;
  }
  tIn = -1e30;
  tOut = 1e30;
  vec3 n[4];
  float h[4];  // signed distance scale of each face plane (dot(n, v_i) - dot(n, face))
  float c[4];  // dot(n, point on the face)
  for (int i = 0; i < 4; ++i) {
    vec3 a = v[(i + 1) & 3], b = v[(i + 2) & 3], d = v[(i + 3) & 3];
    vec3 ni = cross(b - a, d - a);
    float hi = dot(ni, v[i] - a);
    if (hi > 0.0) {  // orient outward: away from the opposite vertex
      ni = -ni;
      hi = -hi;
    }
    if (hi == 0.0) return false;  // zero volume: covers nothing
    n[i] = ni;
    h[i] = hi;
    c[i] = dot(ni, a);
    float den = dot(ni, dir);
    if (den < 0.0) tIn = max(tIn, c[i] / den);
    else if (den > 0.0) tOut = min(tOut, c[i] / den);
    else if (c[i] < 0.0) return false;  // parallel to the face and outside it
  }
  if (!(tOut > tIn)) return false;
  // Barycentric weight of vertex i at x: (dot(n_i, x) - c_i) / h_i.
  vec3 xIn = tIn * dir, xOut = tOut * dir;
  sIn = 0.0;
  sOut = 0.0;
  for (int i = 0; i < 4; ++i) {
    sIn += clamp((dot(n[i], xIn) - c[i]) / h[i], 0.0, 1.0) * s[i];
    sOut += clamp((dot(n[i], xOut) - c[i]) / h[i], 0.0, 1.0) * s[i];
  }
  return true;
}

// Mean of e over s from a to b: exact for piecewise-linear e (trapezoids between the knots).
vec3 emissionAt(float s) {
  vec3 e;
  float r;
  nebelTransferAt(nebelUpperBound(s), s, e, r);
  return e;
}

vec3 meanEmission(float a, float b) {
  float lo = min(a, b), hi = max(a, b);
  vec3 eLo = emissionAt(lo), eHi = emissionAt(hi);
  if (!(hi - lo > 1e-7 * max(abs(hi), 1e-30))) return 0.5 * (eLo + eHi);
  int last = nebelLowerBound(hi);  // knots [first, last) lie strictly inside (lo, hi)
  vec3 sum = vec3(0.0);
  float x0 = lo;
  vec3 e0 = eLo;
  for (int k = nebelUpperBound(lo); k < last; ++k) {
    float x1 = nebelTransfer.knots[k].s;
    vec3 e1 = nebelTransfer.knots[k].emission.rgb;
    sum += 0.5 * (e0 + e1) * (x1 - x0);
    x0 = x1;
    e0 = e1;
  }
  sum += 0.5 * (e0 + eHi) * (hi - x0);
  return sum / (hi - lo);
}

void main() {
  vec2 ndc = gl_FragCoord.xy * frame.viewport.zw * 2.0 - 1.0;
  vec3 dir = frame.cameraForward.xyz + ndc.x * frame.cameraRight.w * frame.cameraRight.xyz -
             ndc.y * frame.cameraUp.w * frame.cameraUp.xyz;  // planar depth t: point = t dir
  float metresPerDepth = length(dir);

  float tIn, tOut, sf, sb;
  if ((inId & NEBEL_FAN_EXACT) != 0u) {
    if (!tetSegment(inId & ~NEBEL_FAN_EXACT, dir, tIn, tOut, sf, sb)) discard;
  } else {
    // The fan lies on the tet's front faces (clip w = planar depth); the back values are exact too.
    sf = inFront;
    tIn = 1.0 / gl_FragCoord.w;
    tOut = max(1.0 / (inBack.y * gl_FragCoord.w), tIn);
    sb = inBack.x / inBack.y;
  }
  // Clip to [near, opaque surface]: fractions of the segment, then the scalar there (linear in t).
  float tFar = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float a = max(tIn, frame.depthRange.x), b = min(tOut, tFar);
  if (!(b > a)) discard;
  float span = tOut - tIn;
  float fa = span > 0.0 ? (a - tIn) / span : 0.0, fb = span > 0.0 ? (b - tIn) / span : 1.0;
  float s0 = mix(sf, sb, fa), s1 = mix(sf, sb, fb);
  float len = (b - a) * metresPerDepth;

#if NEBEL_RASTER == 0
  vec3 tc = nebelPreintTexCoord(s0, s1, len, volume.tableRange.x, volume.tableRange.y, volume.tableRange.z,
                                volume.tableRange.w, volume.tableSize.w, volume.tableSize.xyz);
  vec4 seg = texture(preintTable, tc);
  outColor = vec4(seg.rgb, alphaFromTau(max(seg.a, 0.0)));
#elif NEBEL_RASTER == 1
  vec4 seg = segmentIntegralExact(s0, s1, len);
  outColor = vec4(seg.rgb, alphaFromTau(seg.a));
#else
  outColor = vec4(len * meanEmission(s0, s1), 0.0);  // PCP: emission only, added
#endif
}
