// Optics shared by the shaders: the float twins of src/optics/segment.h, preint.h and gpu_layout.h
// (segment.cpp's segmentIntegralExactF, with integrateEqualDepthPiece for nebelEqualDepthPiece, is a
// statement-for-statement C++ port of this file; change both).
//
// Include with GL_GOOGLE_include_directive. Always available: the table axis maps and alphaFromTau.
// To get segmentIntegralExact, define NEBEL_TRANSFER_BINDING (and optionally NEBEL_TRANSFER_SET,
// default 0) before the include: this declares the transfer-function buffer (one volume's functions per
// binding; layout in gpu_layout.h: e and rho merged onto the union of their knots).
#ifndef NEBEL_OPTICS_GLSL
#define NEBEL_OPTICS_GLSL

// gpu_layout.h PreintAxis
#define NEBEL_AXIS_LINEAR 0
#define NEBEL_AXIS_QUADRATIC 1
#define NEBEL_AXIS_LOG1P 2

// alpha = 1 - exp(-tau): series below 1/32 (next term tau^6/720: < 4e-11 relative), where float
// 1 - exp(-tau) loses 40% at 1e-7.
float alphaFromTau(float tau) {
  if (tau < 0.03125) {
    return tau * (1.0 + tau * (-0.5 + tau * (1.0 / 6.0 + tau * (-1.0 / 24.0 + tau * (1.0 / 120.0)))));
  }
  return 1.0 - exp(-tau);
}

// log1p(x), x >= 0: 2 atanh(x / (2 + x)) series below 0.5 (< 4e-9 relative; GLSL log has only 2^-21
// absolute error near 1, so log(1 + x) would lose everything for small x).
float nebelLog1p(float x) {
  if (x < 0.5) {
    float z = x / (2.0 + x);
    float z2 = z * z;
    return 2.0 * z * (1.0 + z2 * (1.0 / 3.0 + z2 * (1.0 / 5.0 + z2 * (1.0 / 7.0 + z2 * (1.0 / 9.0)))));
  }
  return log(1.0 + x);
}

// expm1(x), x >= 0: Taylor to x^9/9! below 0.5 (< 3e-10 relative).
float nebelExpm1(float x) {
  if (x < 0.5) {
    return x * (1.0 + x / 2.0 * (1.0 + x / 3.0 * (1.0 + x / 4.0 * (1.0 + x / 5.0 * (1.0 + x / 6.0 *
           (1.0 + x / 7.0 * (1.0 + x / 8.0 * (1.0 + x / 9.0))))))));
  }
  return exp(x) - 1.0;
}

// Table l axis (preint.h): u in [0, 1] <-> l in [0, lMax].
float nebelPreintUFromL(float l, float lMax, float lScale, int axis) {
  l = clamp(l, 0.0, lMax);
  if (axis == NEBEL_AXIS_LINEAR) return l / lMax;
  if (axis == NEBEL_AXIS_QUADRATIC) return sqrt(l / lMax);
  return clamp(nebelLog1p(l / lScale) / nebelLog1p(lMax / lScale), 0.0, 1.0);
}

float nebelPreintLFromU(float u, float lMax, float lScale, int axis) {
  u = clamp(u, 0.0, 1.0);
  if (axis == NEBEL_AXIS_LINEAR) return u * lMax;
  if (axis == NEBEL_AXIS_QUADRATIC) return u * u * lMax;
  return min(lScale * nebelExpm1(u * nebelLog1p(lMax / lScale)), lMax);
}

// Normalised texture coordinate of axis parameter u on an axis of n texels: u = 0 and u = 1 sit on
// the first and last texel centres (so l = 0, sMin and sMax are exact table entries).
float nebelTexelCentreCoord(float u, int n) { return (0.5 + u * float(n - 1)) / float(n); }

// Texture coordinate of segment (sf, sb, l) in the pre-integration table.
vec3 nebelPreintTexCoord(float sf, float sb, float l, float sMin, float sMax, float lMax, float lScale, int axis,
                         ivec3 n) {
  float span = sMax - sMin;
  float uf = span > 0.0 ? clamp((sf - sMin) / span, 0.0, 1.0) : 0.0;
  float ub = span > 0.0 ? clamp((sb - sMin) / span, 0.0, 1.0) : 0.0;
  float ul = nebelPreintUFromL(l, lMax, lScale, axis);
  return vec3(nebelTexelCentreCoord(uf, n.x), nebelTexelCentreCoord(ub, n.y), nebelTexelCentreCoord(ul, n.z));
}

#ifdef NEBEL_TRANSFER_BINDING
#ifndef NEBEL_TRANSFER_SET
#define NEBEL_TRANSFER_SET 0
#endif

struct NebelKnot {
  float s;
  float rho;
  float pad0;
  float pad1;
  vec4 emission;  // rgb = e, a unused
};

layout(std430, set = NEBEL_TRANSFER_SET, binding = NEBEL_TRANSFER_BINDING) readonly buffer NebelTransfer {
  uint knotCount;
  uint pad0;
  uint pad1;
  uint pad2;
  NebelKnot knots[];
} nebelTransfer;

// 8-point Gauss-Legendre (nodes +-X, weights W) on sub-intervals of optical depth <= NEBEL_SUB_DEPTH:
// the integrand is linear x exp(-quadratic) whose exponent varies by <= 4 there, so the rule's error
// is ~1e-13 relative: float rounding (~1e-6) dominates; tests/optics check < 1e-4 against the oracle.
#define NEBEL_SUB_DEPTH 2.0
#define NEBEL_MAX_SUB 48       // 48 x 2 > 88: the loop bound is never what stops a piece
#define NEBEL_OPAQUE_DEPTH 88.0  // exp(-88) ~ 6e-39: nothing behind it survives in float
const float kNebelGlX[4] = float[4](0.18343464, 0.52553241, 0.79666648, 0.96028986);
const float kNebelGlW[4] = float[4](0.36268378, 0.31370665, 0.22238103, 0.10122854);

int nebelUpperBound(float s) {  // number of knots with knot.s <= s
  int lo = 0, hi = int(nebelTransfer.knotCount);
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (nebelTransfer.knots[mid].s <= s) lo = mid + 1; else hi = mid;
  }
  return lo;
}

int nebelLowerBound(float s) {  // number of knots with knot.s < s
  int lo = 0, hi = int(nebelTransfer.knotCount);
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (nebelTransfer.knots[mid].s < s) lo = mid + 1; else hi = mid;
  }
  return lo;
}

// One piece of a segment, x in [0, 1] over L metres, whose extinction is linear from ra to rb (>= 0):
// tau(x) = L (ra x + c x^2), optical depth D, emission per metre w(x) v(x) with w and v linear
// (transfer functions: w = 1, v = e; clouds: w = rho, v = g), behind tauBefore of optical depth. Cut
// into nSub sub-intervals of equal depth (cut points from the cancellation-free root
// 2t / (ra + sqrt(ra^2 + 4ct))), each by 8-point Gauss-Legendre, the depth from a sub-interval's start
// to a node as L (x - x0)(ra + c (x + x0)) (no cancellation); adds the radiance to `radiance`.
void nebelEqualDepthPiece(float L, float ra, float rb, float D, float nSub, float tauBefore, float wa, float wb,
                          vec3 va, vec3 vb, inout vec3 radiance) {
  float c = 0.5 * (rb - ra);
  float x0 = 0.0, tau0 = 0.0;
  for (int k = 1; k <= NEBEL_MAX_SUB; ++k) {
    if (tauBefore + tau0 >= NEBEL_OPAQUE_DEPTH) break;
    float T0 = exp(-(tauBefore + tau0));
    float x1, tau1;
    if (float(k) >= nSub) {
      x1 = 1.0;
      tau1 = D;
    } else {
      tau1 = D * (float(k) / nSub);
      float tp = tau1 / L;
      x1 = clamp(2.0 * tp / (ra + sqrt(max(ra * ra + 4.0 * c * tp, 0.0))), x0, 1.0);
    }
    float half_ = 0.5 * (x1 - x0), mid = 0.5 * (x0 + x1);
    vec3 sum = vec3(0.0);
    for (int q = 0; q < 4; ++q) {
      float xm = mid - half_ * kNebelGlX[q], xp = mid + half_ * kNebelGlX[q];
      float dm = L * (xm - x0) * (ra + c * (xm + x0));
      float dp = L * (xp - x0) * (ra + c * (xp + x0));
      sum += kNebelGlW[q] * (exp(-dm) * (wa + xm * (wb - wa)) * (va + xm * (vb - va)) +
                             exp(-dp) * (wa + xp * (wb - wa)) * (va + xp * (vb - va)));
    }
    radiance += (T0 * half_ * L) * sum;
    if (float(k) >= nSub) break;
    x0 = x1;
    tau0 = tau1;
  }
}

// e and rho at s, linear on the knot interval `shifted` (= nebelUpperBound of a point in it), clamped
// outside the knots.
void nebelTransferAt(int shifted, float s, out vec3 e, out float r) {
  int n = int(nebelTransfer.knotCount);
  if (shifted <= 0) {
    e = nebelTransfer.knots[0].emission.rgb;
    r = nebelTransfer.knots[0].rho;
  } else if (shifted >= n) {
    e = nebelTransfer.knots[n - 1].emission.rgb;
    r = nebelTransfer.knots[n - 1].rho;
  } else {
    NebelKnot a = nebelTransfer.knots[shifted - 1];
    NebelKnot b = nebelTransfer.knots[shifted];
    float f = (s - a.s) / (b.s - a.s);
    e = a.emission.rgb + f * (b.emission.rgb - a.emission.rgb);
    r = a.rho + f * (b.rho - a.rho);
  }
}

// Segment with s linear from sf to sb over l metres: radiance (rgb, premultiplied) and optical depth
// (a), without table error. Split at the knots; each piece by nebelEqualDepthPiece (e linear on it).
vec4 segmentIntegralExact(float sf, float sb, float l) {
  vec3 radiance = vec3(0.0);
  int n = int(nebelTransfer.knotCount);
  if (!(l > 0.0) || n == 0) return vec4(0.0);
  float ds = sb - sf;
  float lo = min(sf, sb), hi = max(sf, sb);
  int a = nebelUpperBound(lo);
  int b = nebelLowerBound(hi);
  int inner = (ds != 0.0 && b > a) ? b - a : 0;
  float xStart = 0.0, sStart = sf, tauAcc = 0.0;
  for (int m = 0; m <= inner; ++m) {
    float xEnd, sEnd;
    if (m < inner) {
      sEnd = ds > 0.0 ? nebelTransfer.knots[a + m].s : nebelTransfer.knots[b - 1 - m].s;
      xEnd = clamp((sEnd - sf) / ds, xStart, 1.0);
    } else {
      sEnd = sb;
      xEnd = 1.0;
    }
    float L = inner == 0 ? l : l * max((sEnd - sStart) / ds, 0.0);  // from s, not x: short pieces stay precise
    if (L > 0.0) {
      vec3 ea, eb;
      float ra, rb;
      int region = nebelUpperBound(0.5 * (sStart + sEnd));
      nebelTransferAt(region, sStart, ea, ra);
      nebelTransferAt(region, sEnd, eb, rb);
      ra = max(ra, 0.0);
      rb = max(rb, 0.0);
      float D = 0.5 * L * (ra + rb);
      if (tauAcc < NEBEL_OPAQUE_DEPTH)
        nebelEqualDepthPiece(L, ra, rb, D, D > 0.0 ? ceil(D / NEBEL_SUB_DEPTH) : 1.0, tauAcc, 1.0, 1.0, ea, eb, radiance);
      tauAcc += D;
    }
    xStart = xEnd;
    sStart = sEnd;
  }
  return vec4(radiance, tauAcc);
}

// A cloud segment (optics cloud): f linear from f0 to f1, g (rgb) from g0 to g1 over l metres;
// extinction rho = k f, emission albedo x g x rho. The float twin of segment.h integrateCloudSegment:
// one nebelEqualDepthPiece with w = rho, v = g.
vec4 cloudSegmentExact(float f0, float f1, vec3 g0, vec3 g1, float l, float k, vec3 albedo) {
  float ra = k * max(f0, 0.0), rb = k * max(f1, 0.0);
  float D = 0.5 * l * (ra + rb);
  if (!(D > 0.0)) return vec4(0.0);
  vec3 radiance = vec3(0.0);
  nebelEqualDepthPiece(l, ra, rb, D, ceil(D / NEBEL_SUB_DEPTH), 0.0, ra, rb, g0, g1, radiance);
  return vec4(albedo * radiance, D);
}

#endif  // NEBEL_TRANSFER_BINDING
#endif  // NEBEL_OPTICS_GLSL
