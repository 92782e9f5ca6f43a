// The volume fragment stage, shared by every method: obtain the segment of this pixel's ray in the tet
// (interpolated fan attributes, or exactly from the tet's planes), clip it per fragment against the near
// plane and the opaque depth (terrain and ground cut clouds, a camera inside a cloud sees it), then
// integrate it with the method.
// A method is one file, glsl/volume_methods/<name>.glsl, included after this one (glsl/CMakeLists.txt
// generates the fragment shader of each method for every tet source and primitive). It defines the
// three functions declared below and whatever bindings it reads (preint: the table).
// NEBEL_PRIMITIVE is 0 (one fragment per tet: Shirley-Tuchman fans), 1 (one fragment per lattice
// cell: the fragment splits its ray at the cell's Kuhn planes and integrates each tet's piece) or 2 (one
// fragment per brick of cells: the fragment walks its ray through the brick's cells and integrates each
// as 1 does; src/render/brick_source.h).
// NEBEL_TET_SOURCE picks where the tets come from (volume_source.glsl; cells are the lattice's).
#extension GL_GOOGLE_include_directive : require
#ifndef NEBEL_PRIMITIVE
#define NEBEL_PRIMITIVE 0
#endif
#include "shared.h"
#include "volume_common.glsl"

layout(set = 0, binding = NEBEL_VOL_FRAME) uniform Frame { FrameUniforms frame; };
#include "view_ray.glsl"
#include "haze.glsl"
#include "media_box.glsl"
layout(set = 0, binding = NEBEL_VOL_UNIFORMS) uniform Volume { VolumeUniforms volume; };
#include "volume_source.glsl"
layout(set = 0, binding = NEBEL_VOL_DEPTH) uniform sampler2D opaqueDepth;
// The depth slice this draw integrates (the whole ray but where volumes overlap: shared.h).
layout(push_constant) uniform RasterPush { VolumeRasterPush rasterPush; };
// The PCP fog in front of the media box and in the parts of its depth range (media_box.glsl, shared.h
// NEBEL_FOG_SLICE_TARGETS; 1x1 black without).
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 0) uniform sampler2D fogSliceFront;
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 1) uniform sampler2D fogSliceMid0;
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 2) uniform sampler2D fogSliceMid1;
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 3) uniform sampler2D fogSliceMid2;
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 4) uniform sampler2D fogSliceMid3;
layout(set = 0, binding = NEBEL_VOL_FOG_SLICES + 5) uniform sampler2D fogSliceMoments;
#if NEBEL_FOG_MID_SLICES != 4
#error "one sampler per fog slice target above"
#endif
#define NEBEL_TRANSFER_SET 0
#define NEBEL_TRANSFER_BINDING NEBEL_VOL_TRANSFER
#include "optics.glsl"
// Optics cloud: g per mesh vertex (rgb) from the radiance pass (for other volumes the source's
// primitive buffer is bound here, never read: kCloud is off).
layout(std430, set = 0, binding = NEBEL_VOL_RADIANCE) readonly buffer Radiance { vec4 radiance[]; };

// Specialization constant 0: the volume's media can exceed NEBEL_TABLE_MAX_TEXEL_DEPTH (the host
// knows from rho's steepest slope and the longest tet edge); off, the exact fallback is compiled out,
// since even untaken it costs ~25% of the fragment time on lavapipe.
layout(constant_id = 0) const bool kTableFallback = false;
// Specialization constant 1: optics cloud (NEBEL_CLOUD): emission albedo x g x rho(f), rho = k f.
layout(constant_id = 1) const bool kCloud = false;
// Specialization constant 2: the scene has haze or PCP fog for the volume to mix with (mixedPiece);
// off, none of it is compiled in (on lavapipe even the untaken branches in the walk's loop cost).
layout(constant_id = 2) const bool kMixing = false;
// Specialization constant 3 (primitive bricks): quality.brick_step, the spacing of a sampled march in
// cells of the brick's level; 0: the exact walk (every Kuhn piece of every cell).
layout(constant_id = 3) const float kMarchStep = 0.0;

#if NEBEL_PRIMITIVE == 2
layout(location = 0) flat in uvec4 inBrick;  // its cells [lo, hi) at its level, the level, its z in the grid
layout(set = 0, binding = NEBEL_VOL_GRID) uniform sampler3D grid;
layout(set = 0, binding = NEBEL_VOL_RADIANCE_GRID) uniform sampler3D radianceGrid;  // optics cloud: g
#elif NEBEL_PRIMITIVE == 1
layout(location = 0) flat in vec4 inValuesLo;  // the cell's corner values 0..3
layout(location = 1) flat in vec4 inValuesHi;  // 4..7
layout(location = 2) flat in uint inCell;      // its packed lattice coordinate
layout(location = 3) flat in uint inCellIndex; // its index in the cells buffer
#else
layout(location = 0) in float inFront;
layout(location = 1) in vec2 inBack;
layout(location = 2) flat in uint inId;
#endif
layout(location = 0) out vec4 outColor;

#if NEBEL_PRIMITIVE == 0

// Orders a face's vertices by their keys, so that both tets sharing the face compute its plane from
// the same numbers in the same order: bitwise the same normal (up to the exact negation that orients
// it), offset and crossing with a ray, so a ray leaves one tet exactly where it enters the next (each
// tet's own vertex order would round differently, an error that grows as 1 / the grazing angle), and
// takesEdgeOnRay decides alike in both.
void sortByKey(inout vec3 pa, inout uint ka, inout vec3 pb, inout uint kb, inout vec3 pc, inout uint kc) {
  if (ka > kb) { vec3 t = pa; pa = pb; pb = t; uint k = ka; ka = kb; kb = k; }
  if (kb > kc) { vec3 t = pb; pb = pc; pc = t; uint k = kb; kb = kc; kc = k; }
  if (ka > kb) { vec3 t = pa; pa = pb; pb = t; uint k = ka; ka = kb; kb = k; }
}

// Whether this tet takes a pixel ray lying (to rounding) in a face whose plane passes through the
// eye, from the face's normal in key order `nc` (bitwise the same in both its tets) and the side of it
// the tet lies on: exactly one of the two takes the ray, the one on the side it leans to. A ray inside
// the plane (its lean is rounding noise) is tilted by a fixed generic direction instead (a symbolic
// perturbation, the same for every face): then a ray along an edge that several tets share, e.g. the
// main diagonal of the Kuhn cells, goes to exactly one of them.
const vec3 kGenericTilt = vec3(0.5773503, 0.3141593, 0.7536199);
bool takesEdgeOnRay(vec3 nc, bool tetOnPositiveSide, vec3 dir) {
  float lean = dot(nc, dir);
  if (abs(lean) <= kEdgeOnPlane * length(nc) * length(dir)) lean = dot(nc, kGenericTilt);
  return lean == 0.0 ? tetOnPositiveSide : (lean > 0.0) == tetOnPositiveSide;
}

// The ray eye + t dir (t = planar depth) through tet `tet`: entry and exit depths, the barycentric
// weights of its 4 vertices there, their values and their indices into the radiance buffer (loadTet).
bool tetSegmentWeights(uint tet, vec3 dir, out float tIn, out float tOut, out vec4 wIn, out vec4 wOut,
                       out uvec4 index, out vec4 sv) {
  vec3 v[4];
  uint key[4];
  loadTet(tet, v, sv, key, index);
  tIn = -1e30;
  tOut = 1e30;
  // A face whose plane passes through the eye is seen edge-on: a ray inside it runs along the boundary
  // of this tet and its neighbour, and there c and dot(n, dir) are rounding noise, so the plane test
  // would cut the segment at t = 0 (a crack) or keep it in both tets, at random. Such tets are drawn
  // as boxes (volume_classify.comp), so both see the pixel, and takesEdgeOnRay decides for one of them.
  // Tets crossing the near plane keep the plain test (measured exact with the eye inside the volume on
  // lattice planes, where the tie-break was not: rays there leave the eye on the face, not along it).
  bool crossesNear = false;
  for (int j = 0; j < 4; ++j) crossesNear = crossesNear || dot(v[j], frame.cameraForward.xyz) < frame.depthRange.x;
  vec3 n[4];
  float h[4];  // signed distance scale of each face plane (dot(n, v_i) - dot(n, face))
  float c[4];  // dot(n, point on the face)
  for (int i = 0; i < 4; ++i) {
    vec3 a = v[(i + 1) & 3], b = v[(i + 2) & 3], d = v[(i + 3) & 3];
    uint ka = key[(i + 1) & 3], kb = key[(i + 2) & 3], kd = key[(i + 3) & 3];
    sortByKey(a, ka, b, kb, d, kd);
    vec3 ni = cross(b - a, d - a);
    float hi = dot(ni, v[i] - a);
    bool positiveSide = hi > 0.0;
    vec3 nc = ni;
    if (positiveSide) {  // orient outward: away from the opposite vertex
      ni = -ni;
      hi = -hi;
    }
    if (hi == 0.0) return false;  // zero volume: covers nothing
    n[i] = ni;
    h[i] = hi;
    c[i] = dot(ni, a);
    if (!crossesNear && abs(c[i]) <= kEdgeOnPlane * length(ni) * length(a)) {
      if (!takesEdgeOnRay(nc, positiveSide, dir)) return false;
      continue;
    }
    float den = dot(ni, dir);
    if (den < 0.0) tIn = max(tIn, c[i] / den);
    else if (den > 0.0) tOut = min(tOut, c[i] / den);
    else if (c[i] < 0.0) return false;  // parallel to the face and outside it
  }
  if (!(tOut > tIn)) return false;
  // Barycentric weight of vertex i at x: (dot(n_i, x) - c_i) / h_i.
  vec3 xIn = tIn * dir, xOut = tOut * dir;
  for (int i = 0; i < 4; ++i) {
    wIn[i] = clamp((dot(n[i], xIn) - c[i]) / h[i], 0.0, 1.0);
    wOut[i] = clamp((dot(n[i], xOut) - c[i]) / h[i], 0.0, 1.0);
  }
  return true;
}

// The same with the scalar at both ends.
bool tetSegment(uint tet, vec3 dir, out float tIn, out float tOut, out float sIn, out float sOut) {
  vec4 wIn, wOut, s;
  uvec4 index;
  if (!tetSegmentWeights(tet, dir, tIn, tOut, wIn, wOut, index, s)) return false;
  sIn = dot(wIn, s);
  sOut = dot(wOut, s);
  return true;
}

#endif  // NEBEL_PRIMITIVE == 0

// The method (glsl/volume_methods/<name>.glsl):
// One piece of a ray with s from s0 to s1 over len metres: (premultiplied radiance, optical depth).
vec4 integratePiece(float s0, float s1, float len);
// One piece of a cloud ray (optics cloud): density f0 -> f1 and radiance g0 -> g1 over len metres.
vec4 integrateCloud(float f0, float f1, vec3 g0, vec3 g1, float len);
// The fragment's output from the radiance and optical depth of its pieces (the method's blend).
vec4 fragmentColor(vec3 radiance, float tau);

// The render layer of the media's depth (Renderer::renderLayers): a piece from planar depth ta to tb of
// optical depth tau emits its distance from the eye (at its middle) x its opacity, so the blended
// "radiance" is the transmittance-weighted depth's numerator, sum of d_i alpha_i T_i.
vec3 mediaDepthWeight(float ta, float tb, float metresPerDepth, float tau) {
  return vec3(0.5 * (ta + tb) * metresPerDepth * (1.0 - exp(-tau)));
}

// What lies in front of a piece and mixes with it (docs/architecture.md, "One atmosphere"): the haze
// (haze.glsl hazedPiece) and the PCP fog (media_box.glsl), in the frame itself and in its layers of
// radiance, not in the distance layers.
struct InFront {
  bool haze, fog;
  vec3 hazeLight;  // hazeSource of the ray
  vec2 box;        // the media box's depth range on the ray
  vec3 fogFront;   // the fog in front of the box (hazed)
  // Per part of the box's range (media_box.glsl fogMidSlice): the fog in it (with haze: unhazed) and
  // where it lies (fogSpan).
  vec3 fogMid[NEBEL_FOG_MID_SLICES];
  vec2 span[NEBEL_FOG_MID_SLICES];
  vec3 fogMidSeen[NEBEL_FOG_MID_SLICES];  // its fog seen through the haze (fogMid without haze)
  vec3 dir;        // the pixel ray (planar depth t: point = t dir)
};

// The haze's transmittance from the eye to planar depth t on the ray (1 without haze).
vec3 hazeTransmittance(InFront f, float t) { return f.haze ? exp(-hazeOpticalDepth(t * f.dir)) : vec3(1.0); }

// The fog of part k of the box's range in front of depth t: uniform along its span [c, d] (fogSpan),
// and with haze seen through it: mid / (d - c) x the integral of the haze's transmittance over
// [c, min(t, d)] (8-point Gauss-Legendre: it is smooth), where the parts hold the fog unhazed
// (fog_pcp.frag).
vec3 fogMidBefore(InFront f, int k, float t) {
  const vec2 cd = f.span[k];
  if (!(cd.y > cd.x)) return t >= cd.x ? f.fogMid[k] * hazeTransmittance(f, cd.x) : vec3(0.0);
  const float x = clamp(t, cd.x, cd.y);
  if (!f.haze) return f.fogMid[k] * ((x - cd.x) / (cd.y - cd.x));
  const float m = 0.5 * (cd.x + x), h = 0.5 * (x - cd.x);
  vec3 sum = vec3(0.0);
  for (int i = 0; i < 4; ++i)
    sum += kNebelGlW[i] * (hazeTransmittance(f, m - h * kNebelGlX[i]) + hazeTransmittance(f, m + h * kNebelGlX[i]));
  return f.fogMid[k] * (h * sum / (cd.y - cd.x));
}

InFront inFrontOf(vec3 dir) {
  InFront f;
  const bool radiance = kMixing && int(frame.layer.x) != NEBEL_LAYER_MEDIA_DEPTH;
  f.haze = radiance && hazeOn();
  f.fog = radiance && fogMixOn();
  f.hazeLight = f.haze ? hazeSource(normalize(dir)) : vec3(0.0);
  f.box = f.fog ? mediaBoxRange(dir) : vec2(0.0);
  const ivec2 px = ivec2(gl_FragCoord.xy);
  f.fogFront = f.fog ? texelFetch(fogSliceFront, px, 0).rgb : vec3(0.0);
  vec4 mid[NEBEL_FOG_MID_SLICES];
  mid[0] = f.fog ? texelFetch(fogSliceMid0, px, 0) : vec4(0.0);
  mid[1] = f.fog ? texelFetch(fogSliceMid1, px, 0) : vec4(0.0);
  mid[2] = f.fog ? texelFetch(fogSliceMid2, px, 0) : vec4(0.0);
  mid[3] = f.fog ? texelFetch(fogSliceMid3, px, 0) : vec4(0.0);
  vec4 moments = f.fog ? texelFetch(fogSliceMoments, px, 0) : vec4(0.0);
  f.dir = dir;
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    f.fogMid[k] = mid[k].rgb;
    f.span[k] = fogSpan(fogMidSlice(f.box, k), mid[k].rgb, mid[k].a, moments[k]);
  }
  // Each part's fog seen through the haze: by 2-point Gauss-Legendre over its span (relative error
  // (sigma (d - c))^4 / 4320 for haze extinction sigma: below 1e-6 for spans up to 0.1 / sigma), once
  // per fragment (fogMidBefore's 8 points stay for the part a piece is inside).
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    const float m = 0.5 * (f.span[k].x + f.span[k].y), h = 0.2886751346 * (f.span[k].y - f.span[k].x);  // (d - c) / (2 sqrt 3)
    f.fogMidSeen[k] = f.haze ? f.fogMid[k] * 0.5 * (hazeTransmittance(f, m - h) + hazeTransmittance(f, m + h)) : f.fogMid[k];
  }
  return f;
}

// F(t), the fog's radiance from the eye to planar depth t: 0 at near, `fogFront` at the box's entry
// (linear between), then each part's fog in front of t: all of it for the parts before t, and of the
// one whose span holds t, fogMidBefore.
vec3 fogBehind(InFront f, float t) {
  const float n = frame.depthRange.x;
  if (t <= f.box.x) return f.box.x > n ? f.fogFront * clamp((t - n) / (f.box.x - n), 0.0, 1.0) : vec3(0.0);
  vec3 F = f.fogFront;
  int inside = -1;
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    if (t >= f.span[k].y) F += f.fogMidSeen[k];
    else if (t > f.span[k].x) inside = k;
  }
  if (inside >= 0) F += fogMidBefore(f, inside, t);
  return F;
}

bool mixes(InFront f) { return kMixing && (f.haze || f.fog); }

// Whether F is constant over the fragment's depths [a, b] (the usual case: a cloud above the fog or
// behind it); then the fog it gives back is F(a) x its opacity, added once after the walk instead of
// per piece (sum over pieces of T alpha_i F = (1 - T) F).
bool fogConstantOver(InFront f, float a, float b) {
  const float n = frame.depthRange.x;
  // A volume's fragment starts at the box's entry at the earliest, to rounding (its outermost bricks
  // and cells have the box's faces): only a part before it by more meets the front slice's ramp.
  bool front = f.box.x > n && a < f.box.x * (1.0 - 1e-5) && b > n;
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    const vec2 cd = f.span[k];
    if (any(greaterThan(f.fogMid[k], vec3(0.0))) && (cd.y > cd.x ? (a < cd.y && b > cd.x) : (a < cd.x && cd.x <= b)))
      return false;
  }
  return !front;
}

// The extinction at a piece's two ends, s0 and s1 (any common unit: only their ratio is used): the
// shape of its optical depth along it, for the fog it gives back (fogWeight). A cloud's is k f; an
// emissive volume's its transfer function's, linear between the ends (exact without a knot inside).
vec2 pieceExtinction(float s0, float s1) {
  if (kCloud) return max(vec2(s0, s1), vec2(0.0));
  vec3 e;
  float r0, r1;
  nebelTransferAt(nebelUpperBound(s0), s0, e, r0);
  nebelTransferAt(nebelUpperBound(s1), s1, e, r1);
  return max(vec2(r0, r1), vec2(0.0));
}

// The optical depth from a piece's start to the fraction x of it: tau x (a x + b x^2), its extinction
// linear from rho.x to rho.y along it.
float pieceDepthAt(float tau, vec2 rho, float x) {
  float sum = rho.x + rho.y;
  float a = sum > 0.0 ? 2.0 * rho.x / sum : 1.0, b = sum > 0.0 ? (rho.y - rho.x) / sum : 0.0;
  return tau * x * (a + b * x);
}

// The fog a piece from ta to tb of optical depth tau gives back, G = F(ta) + f H for each stretch
// [p, q] of the piece where the fog has the uniform density f (F's parts: fogBehind), seen through the
// haze's transmittance w(t) where `hazed` (the middle slice; 1 otherwise): the piece's own fog is
// exactly f int_p^q w T(ta, t) dt, and the blending makes of it alpha (G - F(ta)) + T f int_p^q w dt
// (given back, and behind the piece in the fog drawn first), so
//     H = [int_p^q w T(ta, t) dt - e^-tau int_p^q w dt] / (1 - e^-tau),
// T(ta, t) from the piece's extinction, linear along it (pieceDepthAt: a ramp cell across the fog's top
// is not uniform), integrated by 8-point Gauss-Legendre (smooth: ~1e-7 relative for tau up to 10).
// Below tau = 1e-2 the first order in tau (T = 1 - tau shape), where alpha x the rest is negligible.
vec3 fogWeight(InFront f, bool hazed, float ta, float tb, float tau, vec2 rho, float p, float q) {
  float l = tb - ta;
  if (!(q > p) || !(l > 0.0)) return vec3(0.0);
  if (tau < 1e-2 && !hazed) return vec3((q - p) * (1.0 - (0.5 * (p + q) - ta) / l));
  float m = 0.5 * (p + q), h = 0.5 * (q - p);
  // int_p^q w T(ta, t) dt, int_p^q w dt and, for the series, int_p^q w (1 - shape) dt (w: the haze's T).
  vec3 integral = vec3(0.0), fog = vec3(0.0), series = vec3(0.0);
  for (int i = 0; i < 4; ++i)
    for (int side = 0; side < 2; ++side) {
      float t = side == 0 ? m - h * kNebelGlX[i] : m + h * kNebelGlX[i];
      vec3 w = kNebelGlW[i] * (hazed ? hazeTransmittance(f, t) : vec3(1.0));
      float shape = pieceDepthAt(1.0, rho, (t - ta) / l);
      integral += w * exp(-tau * shape);
      fog += w;
      series += w * (1.0 - shape);
    }
  if (tau < 1e-2) return h * series;  // T ~ 1 - tau shape: the first order
  return h * (integral - exp(-tau) * fog) / (1.0 - exp(-tau));
}

// The fog a piece gives back per unit of its opacity: F(ta), then the fog inside the piece, on F's
// linear stretches, [near, a] and the parts' spans [c, d] (fogWeight). A piece (a cell, a tet) meets
// one span, or two where the fog runs on across a part's end: the spans it meets are taken as one
// uniform stretch of their fog (exact for fog uniform across the parts). `rho`: pieceExtinction at its
// ends.
vec3 fogGiven(InFront f, float ta, float tb, float tau, vec2 rho) {
  vec3 given = fogBehind(f, ta);
  const float n = frame.depthRange.x;
  if (f.box.x > n)
    given += f.fogFront / (f.box.x - n) * fogWeight(f, false, ta, tb, tau, rho, max(ta, n), min(tb, f.box.x));
  float p = 1e30, q = -1e30;
  vec3 fog = vec3(0.0);  // the fog of the spans met, inside the piece
  for (int k = 0; k < NEBEL_FOG_MID_SLICES; ++k) {
    const vec2 cd = f.span[k];
    if (!any(greaterThan(f.fogMid[k], vec3(0.0)))) continue;  // a part without fog (its span: all of it)
    if (cd.y > cd.x) {
      const float pk = max(ta, cd.x), qk = min(tb, cd.y);
      if (qk > pk) {
        p = min(p, pk), q = max(q, qk);
        fog += f.fogMid[k] * ((qk - pk) / (cd.y - cd.x));
      }
    } else if (ta < cd.x && cd.x <= tb && tau >= 1e-2) {  // all of it at one depth in the piece
      given += f.fogMid[k] * hazeTransmittance(f, cd.x) *
               (exp(-pieceDepthAt(tau, rho, (cd.x - ta) / (tb - ta))) - exp(-tau)) / (1.0 - exp(-tau));
    }
  }
  if (q > p) given += fog / (q - p) * fogWeight(f, f.haze, ta, tb, tau, rho, p, q);
  return given;
}

// A piece of premultiplied radiance C and optical depth tau from planar depth ta to tb as drawn: seen
// through the haze in front of it (at its middle), and given back the fog in front of it that its
// opacity would hide (C + alpha G: the fog is drawn first, whole, and the over operator attenuates
// all of it).
vec3 mixedPiece(InFront f, vec3 radiance, float tau, float ta, float tb, vec3 dir, vec2 rho) {
  if (f.haze) radiance = hazedPiece(radiance, tau, (0.5 * (ta + tb)) * dir, f.hazeLight);
  return f.fog ? radiance + (1.0 - exp(-tau)) * fogGiven(f, ta, tb, tau, rho) : radiance;
}

#if NEBEL_PRIMITIVE >= 1
// A cell's 8 corners, corner k at cell + (k & 1, (k >> 1) & 1, (k >> 2) & 1): x the scalar (or the
// density f), yzw a lit cloud's g (unused otherwise: the compiler drops it with kCloud off).
struct CellCorners {
  vec4 c0, c1, c2, c3, c4, c5, c6, c7;
};

// The field at cell-local u (clamped to the cell), inside the Kuhn tet that holds it (axes by decreasing
// coordinate, a0 >= a1 >= a2): linear along the tet's path 0 -> e_a0 -> e_a0 + e_a1 -> 7 (Freudenthal).
// On a Kuhn plane both tets give the same value (the field is continuous), so a point needs no piece
// to say which tet it belongs to. Written with selects, not array indexing: llvmpipe emulates a
// dynamically indexed local array lane by lane. kuhnTet picks the tet, kuhnInterpolate evaluates it
// (fieldAt shares both with the march).
struct KuhnTet {
  int a0, a2;          // the largest coordinate's axis and the smallest's (ties alike everywhere: >=)
  float u0, u1, u2;    // the coordinates sorted, u0 >= u1 >= u2
};
KuhnTet kuhnTet(vec3 u) {
  bool xy = u.x >= u.y, xz = u.x >= u.z, yz = u.y >= u.z;
  KuhnTet t;
  t.a0 = xy ? (xz ? 0 : 2) : (yz ? 1 : 2);
  t.a2 = xy ? (yz ? 2 : 1) : (xz ? 2 : 0);
  t.u0 = max(max(u.x, u.y), u.z);
  t.u2 = min(min(u.x, u.y), u.z);
  t.u1 = u.x + u.y + u.z - t.u0 - t.u2;
  return t;
}
// The field from the tet's path corners 0, e_a0, 7 - e_a2 and 7.
vec4 kuhnInterpolate(KuhnTet t, vec4 c0, vec4 cA0, vec4 cNotA2, vec4 c7) {
  return c0 + (cA0 - c0) * t.u0 + (cNotA2 - cA0) * t.u1 + (c7 - cNotA2) * t.u2;
}
vec4 kuhnValue(CellCorners k, vec3 u) {
  KuhnTet t = kuhnTet(clamp(u, 0.0, 1.0));
  vec4 sc1 = t.a0 == 0 ? k.c1 : (t.a0 == 1 ? k.c2 : k.c4);  // corner e_a0
  vec4 sc2 = t.a2 == 0 ? k.c6 : (t.a2 == 1 ? k.c5 : k.c3);  // corner 7 - e_a2
  return kuhnInterpolate(t, k.c0, sc1, sc2, k.c7);
}

// The ray o + t d in one cell's local lattice coordinates (affine: t is the planar depth) from t = a to
// t = b, cut at the Kuhn planes u_i = u_j and each tet's piece integrated, front to back onto
// (radiance, tau); with `fog` (a literal false where nothing mixes, so that it compiles out) each
// piece's fog given back (fogGiven x its opacity, composited alike) onto `given`, apart: the haze is applied to the cell's radiance, not to
// the fog, which the fog pass hazed already. `va` is the field at t = a (kuhnValue there); returns the
// field at t = b, the next cell's entry value (the field is continuous across cells).
vec4 integrateCell(CellCorners k, vec3 o, vec3 d, float a, float b, vec4 va, float metresPerDepth, inout vec3 radiance,
                   inout float tau, inout vec3 given, bool fog, InFront inFront) {
  // Crossings of the planes o_i + t d_i = o_j + t d_j; those outside (a, b) move to b. (Divided per cell:
  // a product with the ray's inverse differences moved cuts by an ulp and cost 2e-3 relative on a pixel
  // of ExtremePixels.ScalarsNearTheBound, for no measurable speed.)
  vec3 dd = vec3(d.x - d.y, d.x - d.z, d.y - d.z), od = vec3(o.y - o.x, o.z - o.x, o.z - o.y);
  vec3 tc = od / mix(dd, vec3(1e-30), equal(dd, vec3(0.0)));
  tc = mix(vec3(b), tc, bvec3(uvec3(greaterThan(tc, vec3(a))) & uvec3(lessThan(tc, vec3(b)))));
  float c0 = min(min(tc.x, tc.y), tc.z), c2 = max(max(tc.x, tc.y), tc.z);
  float c1 = max(min(tc.x, tc.y), min(max(tc.x, tc.y), tc.z));  // the median
  float cuts[5] = float[5](a, c0, c1, c2, b);
  // Front to back through the pieces; the transmittance from the summed optical depth.
  vec4 v0 = va;
  for (int i = 0; i < 4; ++i) {
    float ta = cuts[i], tb = cuts[i + 1];
    if (!(tb > ta)) continue;
    vec4 v1 = kuhnValue(k, o + tb * d);
    vec4 piece = kCloud ? integrateCloud(v0.x, v1.x, v0.yzw, v1.yzw, (tb - ta) * metresPerDepth)
                        : integratePiece(v0.x, v1.x, (tb - ta) * metresPerDepth);
    if (int(frame.layer.x) == NEBEL_LAYER_MEDIA_DEPTH) piece.rgb = mediaDepthWeight(ta, tb, metresPerDepth, piece.a);
    if (fog) given += exp(-tau) * (1.0 - exp(-piece.a)) * fogGiven(inFront, ta, tb, piece.a, pieceExtinction(v0.x, v1.x));
    radiance += exp(-tau) * piece.rgb;
    tau += piece.a;
    v0 = v1;
  }
  return v0;
}
#endif

// optics/lighting.h phase4pi: 4 pi p(mu), mu = cos of the angle between the sun's direction and the
// view ray's (1: looking into the sun). The radiance buffer holds the isotropic g and the sun's
// transmittance T per vertex; a phase adds (4 pi p(mu) - 1) x E/(4 pi) x T to a vertex's g for this
// pixel's ray (the single-scattering term, per pixel: exact for the ray; the octaves stay isotropic).
float phase4pi(float mu) {
  const vec4 ph = volume.phase;
  const float g0 = ph.x, g1 = ph.y;
  const float d0 = 1.0 + g0 * g0 - 2.0 * g0 * mu, d1 = 1.0 + g1 * g1 - 2.0 * g1 * mu;
  const float hg0 = (1.0 - g0 * g0) / (d0 * sqrt(d0)), hg1 = (1.0 - g1 * g1) / (d1 * sqrt(d1));
  return ph.w == 1.0 ? hg0 : ph.z * hg0 + (1.0 - ph.z) * hg1;
}
// The sun's single-scattering gain of this ray: g_vertex += gain x T_vertex (0 for the isotropic phase).
vec3 phaseGain(vec3 dir) {
  if (volume.phase.w == 0.0 || frame.sunDirection.w == 0.0) return vec3(0.0);
  return (phase4pi(dot(frame.sunDirection.xyz, normalize(dir))) - 1.0) * 0.25 * frame.sunRadiance.rgb;
}

#if NEBEL_PRIMITIVE == 1
void main() {
  vec3 dir = pixelRay();  // planar depth t: point = t dir
  float metresPerDepth = length(dir);
  CellCorners k;
  k.c0.x = inValuesLo.x, k.c1.x = inValuesLo.y, k.c2.x = inValuesLo.z, k.c3.x = inValuesLo.w;
  k.c4.x = inValuesHi.x, k.c5.x = inValuesHi.y, k.c6.x = inValuesHi.z, k.c7.x = inValuesHi.w;
  if (kCloud) {  // the corners' radiance (with the phase of this ray)
    uint at = inCellIndex * NEBEL_CELL_STRIDE;
    const vec3 gain = phaseGain(dir);
    vec4 r0 = radiance[cells[at]], r1 = radiance[cells[at + 1u]], r2 = radiance[cells[at + 2u]], r3 = radiance[cells[at + 3u]];
    vec4 r4 = radiance[cells[at + 4u]], r5 = radiance[cells[at + 5u]], r6 = radiance[cells[at + 6u]], r7 = radiance[cells[at + 7u]];
    k.c0.yzw = max(r0.rgb + gain * r0.a, 0.0), k.c1.yzw = max(r1.rgb + gain * r1.a, 0.0);
    k.c2.yzw = max(r2.rgb + gain * r2.a, 0.0), k.c3.yzw = max(r3.rgb + gain * r3.a, 0.0);
    k.c4.yzw = max(r4.rgb + gain * r4.a, 0.0), k.c5.yzw = max(r5.rgb + gain * r5.a, 0.0);
    k.c6.yzw = max(r6.rgb + gain * r6.a, 0.0), k.c7.yzw = max(r7.rgb + gain * r7.a, 0.0);
  } else {
    k.c0.yzw = k.c1.yzw = k.c2.yzw = k.c3.yzw = k.c4.yzw = k.c5.yzw = k.c6.yzw = k.c7.yzw = vec3(0.0);
  }
  // The ray in the cell's local lattice coordinates (affine: the parameter t is the same).
  vec3 o = volume.eyeLattice.xyz - vec3(unpackCell(inCell));
  vec3 d = mat3(volume.latticeFromRel) * dir;
  vec3 safe = mix(d, vec3(1e-30), equal(d, vec3(0.0)));
  vec3 t0 = -o / safe, t1 = (1.0 - o) / safe;  // crossings of the faces u_i = 0 and u_i = 1
  // A face whose plane passes through the eye (o_i = 0 or 1) is seen edge-on, and its crossing is
  // rounding noise. A cell's fan is the hull of its true corners, bitwise the same as its neighbour's
  // along their shared face, so the rasteriser gives a pixel on the face's image to exactly one of the
  // two: that coverage decides and the face bounds nothing (its crossing becomes -inf where it would be
  // the entry, +inf for the exit). Near-plane boxes (depth 1) cover more than their cell: there the
  // crossings decide, alike in both cells (o and d are the same numbers).
  if (gl_FragCoord.z < 1.0) {
    float eps = kEdgeOnPlane * max(length(o), 1.0);
    bvec3 rising = greaterThan(safe, vec3(0.0));
    t0 = mix(t0, mix(vec3(1e30), vec3(-1e30), rising), lessThanEqual(abs(o), vec3(eps)));
    t1 = mix(t1, mix(vec3(-1e30), vec3(1e30), rising), lessThanEqual(abs(1.0 - o), vec3(eps)));
  }
  vec3 lo3 = min(t0, t1), hi3 = max(t0, t1);
  float tFar = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float a = max(max(max(max(lo3.x, lo3.y), lo3.z), frame.depthRange.x), rasterPush.depthClip.x);
  float b = min(min(min(min(hi3.x, hi3.y), hi3.z), tFar), rasterPush.depthClip.y);
  if (!(b > a)) discard;
  vec3 radiance = vec3(0.0);
  float tau = 0.0;
  InFront inFront = inFrontOf(dir);
  vec3 given = vec3(0.0);  // the fog the cell gives back
  if (mixes(inFront)) {
    if (inFront.fog)  // literals: the fog's code only where it is given back
      integrateCell(k, o, d, a, b, kuhnValue(k, o + a * d), metresPerDepth, radiance, tau, given, true, inFront);
    else
      integrateCell(k, o, d, a, b, kuhnValue(k, o + a * d), metresPerDepth, radiance, tau, given, false, inFront);
    if (inFront.haze) radiance = hazedPiece(radiance, tau, (0.5 * (a + b)) * dir, inFront.hazeLight);
    radiance += given;
  } else {
    integrateCell(k, o, d, a, b, kuhnValue(k, o + a * d), metresPerDepth, radiance, tau, given, false, inFront);
  }
  outColor = fragmentColor(radiance, tau);
}
#elif NEBEL_PRIMITIVE == 2
// A walk stops once the optical depth in front exceeds this: the rest of the brick's segment would add
// at most exp(-10) = 4.5e-5 of its radiance (within the exact method's 1e-3 for radiance up to ~20; what
// lies behind the brick is attenuated by its alpha as ever).
const float kStopDepth = 10.0;

// Lattice point p of the brick's level: its value from the grid image (the level's slice starts at z0)
// and, for a lit cloud, g at the full-resolution point p << shift (the radiance pass lights every point;
// its buffer copied into an image: on lavapipe a texel fetch costs much less than a buffer load, 31 against
// 47 ms for the default scene's cumulus).
vec3 rayPhaseGain = vec3(0.0);  // phaseGain of this fragment's ray (main)
vec4 brickCorner(ivec3 p, int z0, int shift) {
  float f = texelFetch(grid, ivec3(p.x, p.y, p.z + z0), 0).r;
  if (!kCloud) return vec4(f, 0.0, 0.0, 0.0);
  ivec3 q = min(p << shift, volume.vertexDims.xyz - 1);
  const vec4 r = texelFetch(radianceGrid, q, 0);  // g, T
  return vec4(f, max(r.rgb + rayPhaseGain * r.a, 0.0));
}

// The brick walk from the ray's entry at t (field v there, corners k of cell c) to b, onto (light, tau):
// called with `mixing` and `fog` (the fog given back per piece) literals, so that each call is compiled
// for them (the mixing's code in the loop costs
// on lavapipe even where it is not taken: 15 of 30 ms on the default scene's cumulus).
void walkBrick(ivec3 c, CellCorners k, vec4 v, float t, float b, vec3 o, vec3 d, vec3 safe, ivec3 lo, ivec3 hi, int z0,
               int shift, float metresPerDepth, bool mixing, bool fog, InFront inFront, vec3 dir, inout vec3 light,
               inout float tau) {
  ivec3 stepDir = ivec3(greaterThan(safe, vec3(0.0))) * 2 - 1;
  ivec3 ahead = max(stepDir, ivec3(0));  // the face a cell is left through: c + ahead along each axis
  vec3 tNext = (vec3(c + ahead) - o) / safe;
  ivec3 extent = hi - lo;
  int maxCells = extent.x + extent.y + extent.z;  // a ray meets at most this many cells of the box
  for (int n = 0; n < maxCells; ++n) {
    float tExit = min(min(tNext.x, tNext.y), tNext.z);
    float tb = min(tExit, b);
    if (tb > t) {
      vec3 oc = o - vec3(c);
      // A cell whose 8 corners are 0 is not in the mesh (lattice_mesh.h): nothing to integrate.
      bool empty = all(equal(vec4(k.c0.x, k.c1.x, k.c2.x, k.c3.x), vec4(0.0))) &&
                   all(equal(vec4(k.c4.x, k.c5.x, k.c6.x, k.c7.x), vec4(0.0)));
      if (empty) {
        v = kuhnValue(k, oc + tb * d);
      } else if (mixing) {  // the cell composited, then seen through the haze at its middle, and its fog
        vec3 cellLight = vec3(0.0), cellFog = vec3(0.0);
        float cellTau = 0.0;
        v = integrateCell(k, oc, d, t, tb, v, metresPerDepth, cellLight, cellTau, cellFog, fog, inFront);
        if (inFront.haze) cellLight = hazedPiece(cellLight, cellTau, (0.5 * (t + tb)) * dir, inFront.hazeLight);
        light += exp(-tau) * (cellLight + cellFog);
        tau += cellTau;
      } else {
        vec3 unused = vec3(0.0);
        v = integrateCell(k, oc, d, t, tb, v, metresPerDepth, light, tau, unused, false, inFront);
      }
      t = tb;
    }
    if (tExit >= b || tau > kStopDepth) break;
    // Into the next cell along the axis crossed first; it shares 4 corners with this one (the face
    // between them) and fetches the 4 of its far face.
    int axis = tNext.x == tExit ? 0 : (tNext.y == tExit ? 1 : 2);
    ivec3 eA = ivec3(equal(ivec3(axis), ivec3(0, 1, 2)));
    c += eA * stepDir;
    tNext = mix(tNext, (vec3(c + ahead) - o) / safe, bvec3(eA));
    if (any(lessThan(c, lo)) || any(greaterThanEqual(c, hi))) break;
    bool far = (axis == 0 ? stepDir.x : (axis == 1 ? stepDir.y : stepDir.z)) > 0;
    ivec3 eB = axis == 0 ? ivec3(0, 1, 0) : ivec3(1, 0, 0), eC = axis == 2 ? ivec3(0, 1, 0) : ivec3(0, 0, 1);
    ivec3 base = c + (far ? eA : ivec3(0));
    vec4 f0 = brickCorner(base, z0, shift), f1 = brickCorner(base + eB, z0, shift);
    vec4 f2 = brickCorner(base + eC, z0, shift), f3 = brickCorner(base + eB + eC, z0, shift);
    CellCorners m;  // corner k of the new cell: fetched where k's bit `axis` is the far side, else the old k ^ e_axis
    if (axis == 0) {
      m.c0 = far ? k.c1 : f0; m.c1 = far ? f0 : k.c0; m.c2 = far ? k.c3 : f1; m.c3 = far ? f1 : k.c2;
      m.c4 = far ? k.c5 : f2; m.c5 = far ? f2 : k.c4; m.c6 = far ? k.c7 : f3; m.c7 = far ? f3 : k.c6;
    } else if (axis == 1) {
      m.c0 = far ? k.c2 : f0; m.c1 = far ? k.c3 : f1; m.c2 = far ? f0 : k.c0; m.c3 = far ? f1 : k.c1;
      m.c4 = far ? k.c6 : f2; m.c5 = far ? k.c7 : f3; m.c6 = far ? f2 : k.c4; m.c7 = far ? f3 : k.c5;
    } else {
      m.c0 = far ? k.c4 : f0; m.c1 = far ? k.c5 : f1; m.c2 = far ? k.c6 : f2; m.c3 = far ? k.c7 : f3;
      m.c4 = far ? f0 : k.c0; m.c5 = far ? f1 : k.c1; m.c6 = far ? f2 : k.c2; m.c7 = far ? f3 : k.c3;
    }
    k = m;
  }
}

// The field at p in the level's lattice coordinates (kuhnValue in the cell of [lo, hi) that holds it):
// four fetches, the corners of the Kuhn tet on p's path 0 -> e_a0 -> 7 - e_a2 -> 7.
vec4 fieldAt(vec3 p, ivec3 lo, ivec3 hi, int z0, int shift) {
  ivec3 c = clamp(ivec3(floor(p)), lo, hi - 1);
  KuhnTet t = kuhnTet(clamp(p - vec3(c), 0.0, 1.0));
  ivec3 e0 = ivec3(equal(ivec3(t.a0), ivec3(0, 1, 2))), e2 = ivec3(equal(ivec3(t.a2), ivec3(0, 1, 2)));
  return kuhnInterpolate(t, brickCorner(c, z0, shift), brickCorner(c + e0, z0, shift),
                         brickCorner(c + ivec3(1) - e2, z0, shift), brickCorner(c + ivec3(1), z0, shift));
}

// quality.brick_step: the ray from a to b sampled every kMarchStep cells of the level (at multiples of
// the step's planar depth from the eye, so neighbouring bricks sample one sequence), the field taken as
// linear between samples, each piece integrated by the method as the exact walk integrates a Kuhn
// piece (pre-integrated ray casting, Engel et al. 2001, on the Kuhn field's point values). Exact where
// the field is linear along the ray; elsewhere the kinks at the cell faces and Kuhn planes between two
// samples are missed (second order in the step). A piece with both ends 0 adds nothing (as the walk's
// empty cells). `mixing`: a literal, as in walkBrick.
void marchBrick(float a, float b, vec3 o, vec3 d, ivec3 lo, ivec3 hi, int z0, int shift, float metresPerDepth,
                bool mixing, InFront inFront, vec3 dir, inout vec3 light, inout float tau) {
  const float dt = kMarchStep / length(d);
  ivec3 extent = hi - lo;
  int maxPieces = int(ceil(length(vec3(extent)) / kMarchStep)) + 2;
  vec4 v0 = fieldAt(o + a * d, lo, hi, z0, shift);
  float ta = a, next = (floor(a / dt) + 1.0) * dt;
  for (int n = 0; n < maxPieces; ++n) {
    float tb = min(next, b);
    vec4 v1 = fieldAt(o + tb * d, lo, hi, z0, shift);
    if (tb > ta && (v0.x != 0.0 || v1.x != 0.0)) {
      vec4 piece = kCloud ? integrateCloud(v0.x, v1.x, v0.yzw, v1.yzw, (tb - ta) * metresPerDepth)
                          : integratePiece(v0.x, v1.x, (tb - ta) * metresPerDepth);
      if (int(frame.layer.x) == NEBEL_LAYER_MEDIA_DEPTH) piece.rgb = mediaDepthWeight(ta, tb, metresPerDepth, piece.a);
      if (mixing)
        piece.rgb = mixedPiece(inFront, piece.rgb, piece.a, ta, tb, dir,
                               inFront.fog ? pieceExtinction(v0.x, v1.x) : vec2(1.0));
      light += exp(-tau) * piece.rgb;
      tau += piece.a;
    }
    if (tb >= b || tau > kStopDepth) break;
    v0 = v1;
    ta = tb;
    next += dt;
  }
}

void main() {
  vec3 dir = pixelRay();  // planar depth t: point = t dir
  float metresPerDepth = length(dir);
  if (kCloud) rayPhaseGain = phaseGain(dir);
  int z0 = int(inBrick.w);
  float scale = exp2(-float(inBrick.z));  // cells of the brick's level a lattice cell (exact)
  ivec3 lo = unpackCell(inBrick.x), hi = unpackCell(inBrick.y);
  // The ray in the level's lattice coordinates (affine: the parameter t is the same).
  vec3 o = volume.eyeLattice.xyz * scale;
  vec3 d = (mat3(volume.latticeFromRel) * dir) * scale;
  // A component below 1e-30 moves the ray by less than 1e-23 cells over any depth: as 1e-30, so that
  // the crossings divided by it stay finite.
  vec3 safe = mix(d, vec3(1e-30), lessThan(abs(d), vec3(1e-30)));
  vec3 t0 = (vec3(lo) - o) / safe, t1 = (vec3(hi) - o) / safe;  // crossings of the box's faces
  // An eye in a face plane of the box sees that face edge-on, and the face's crossing is rounding
  // noise: the side the ray leans to takes it (the positive side when it does not lean), so of two
  // bricks sharing the plane exactly one takes a ray inside it, and the silhouettes, one pixel wider
  // than the boxes, make sure both see the pixel. The field is continuous across the face: which one
  // takes it does not change the integral.
  float eps = kEdgeOnPlane * max(length(o), 1.0);
  bvec3 onLo = lessThanEqual(abs(o - vec3(lo)), vec3(eps)), onHi = lessThanEqual(abs(vec3(hi) - o), vec3(eps));
  bvec3 rising = greaterThanEqual(d, vec3(0.0));
  if (any(bvec3(uvec3(onLo) & uvec3(not(rising)))) || any(bvec3(uvec3(onHi) & uvec3(rising)))) discard;
  t0 = mix(t0, vec3(-1e30), onLo);
  t1 = mix(t1, vec3(-1e30), onHi);
  vec3 lo3 = min(t0, t1), hi3 = max(t0, t1);
  float tFar = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float a = max(max(max(max(lo3.x, lo3.y), lo3.z), frame.depthRange.x), rasterPush.depthClip.x);
  float b = min(min(min(min(hi3.x, hi3.y), hi3.z), tFar), rasterPush.depthClip.y);
  if (!(b > a)) discard;

  if (kMarchStep > 0.0) {
    vec3 light = vec3(0.0);
    float tau = 0.0;
    InFront inFront = inFrontOf(dir);
    if (mixes(inFront))
      marchBrick(a, b, o, d, lo, hi, z0, int(inBrick.z), metresPerDepth, true, inFront, dir, light, tau);
    else
      marchBrick(a, b, o, d, lo, hi, z0, int(inBrick.z), metresPerDepth, false, inFront, dir, light, tau);
    outColor = fragmentColor(light, tau);
    return;
  }

  // Walk the cells front to back (Amanatides & Woo 1987), each crossing computed from its plane.
  ivec3 c = clamp(ivec3(floor(o + a * d)), lo, hi - 1);
  vec3 light = vec3(0.0);  // premultiplied radiance of the pieces so far
  float tau = 0.0;
  int shift = int(inBrick.z);
  CellCorners k;
  k.c0 = brickCorner(c, z0, shift), k.c1 = brickCorner(c + ivec3(1, 0, 0), z0, shift);
  k.c2 = brickCorner(c + ivec3(0, 1, 0), z0, shift), k.c3 = brickCorner(c + ivec3(1, 1, 0), z0, shift);
  k.c4 = brickCorner(c + ivec3(0, 0, 1), z0, shift), k.c5 = brickCorner(c + ivec3(1, 0, 1), z0, shift);
  k.c6 = brickCorner(c + ivec3(0, 1, 1), z0, shift), k.c7 = brickCorner(c + ivec3(1, 1, 1), z0, shift);
  vec4 v = kuhnValue(k, o - vec3(c) + a * d);  // the field where the ray enters
  InFront inFront = inFrontOf(dir);
  vec3 fogOnce = vec3(0.0);  // F where it is constant over the fragment (fogConstantOver)
  if (kMixing && inFront.fog && fogConstantOver(inFront, a, b)) {
    fogOnce = fogBehind(inFront, a);
    inFront.fog = false;
  }
  if (mixes(inFront) && inFront.fog)
    walkBrick(c, k, v, a, b, o, d, safe, lo, hi, z0, shift, metresPerDepth, true, true, inFront, dir, light, tau);
  else if (mixes(inFront))  // the haze alone: the fog's code compiled out of this walk
    walkBrick(c, k, v, a, b, o, d, safe, lo, hi, z0, shift, metresPerDepth, true, false, inFront, dir, light, tau);
  else
    walkBrick(c, k, v, a, b, o, d, safe, lo, hi, z0, shift, metresPerDepth, false, false, inFront, dir, light, tau);
  if (kMixing) light += (1.0 - exp(-tau)) * fogOnce;
  outColor = fragmentColor(light, tau);
}
#else
void main() {
  vec3 dir = pixelRay();  // planar depth t: point = t dir
  float metresPerDepth = length(dir);

  float tIn, tOut, sf, sb;
  vec3 gf = vec3(0.0), gb = vec3(0.0);
  if (kCloud) {  // the classification marks every cloud fan exact: g needs the barycentrics
    vec4 wIn, wOut, sv;
    uvec4 index;
    if (!tetSegmentWeights(inId & ~NEBEL_FAN_EXACT, dir, tIn, tOut, wIn, wOut, index, sv)) discard;
    sf = dot(wIn, sv);
    sb = dot(wOut, sv);
    const vec3 gain = phaseGain(dir);
    for (int i = 0; i < 4; ++i) {
      const vec4 ri = radiance[index[i]];
      vec3 gi = max(ri.rgb + gain * ri.a, 0.0);  // >= g - E/(4 pi) T >= 0 but for rounding
      gf += wIn[i] * gi;
      gb += wOut[i] * gi;
    }
  } else if ((inId & NEBEL_FAN_EXACT) != 0u) {
    if (!tetSegment(inId & ~NEBEL_FAN_EXACT, dir, tIn, tOut, sf, sb)) discard;
  } else {
    // The fan lies on the tet's front faces (clip w = planar depth); the back values are exact too.
    // Its scalars are in the unit tableLimits.w (volume_classify.comp fanAttr).
    sf = inFront * volume.tableLimits.w;
    tIn = 1.0 / gl_FragCoord.w;
    tOut = max(1.0 / (inBack.y * gl_FragCoord.w), tIn);
    sb = inBack.x / inBack.y * volume.tableLimits.w;
  }
  // Clip to [near, opaque surface]: fractions of the segment, then the scalar there (linear in t).
  float tFar = min(planarDepth(texelFetch(opaqueDepth, ivec2(gl_FragCoord.xy), 0).r), frame.depthRange.y);
  float a = max(max(tIn, frame.depthRange.x), rasterPush.depthClip.x);
  float b = min(min(tOut, tFar), rasterPush.depthClip.y);
  if (!(b > a)) discard;
  float span = tOut - tIn;
  float fa = span > 0.0 ? (a - tIn) / span : 0.0, fb = span > 0.0 ? (b - tIn) / span : 1.0;
  float s0 = mix(sf, sb, fa), s1 = mix(sf, sb, fb);
  float len = (b - a) * metresPerDepth;

  vec4 seg = kCloud ? integrateCloud(s0, s1, mix(gf, gb, fa), mix(gf, gb, fb), len) : integratePiece(s0, s1, len);
  if (int(frame.layer.x) == NEBEL_LAYER_MEDIA_DEPTH) seg.rgb = mediaDepthWeight(a, b, metresPerDepth, seg.a);
  InFront inFront = inFrontOf(dir);
  if (mixes(inFront)) seg.rgb = mixedPiece(inFront, seg.rgb, seg.a, a, b, dir, inFront.fog ? pieceExtinction(s0, s1) : vec2(1.0));
  outColor = fragmentColor(seg.rgb, seg.a);
}
#endif  // NEBEL_PRIMITIVE

