// Volume method pcp: Röttger's projected convex polyhedra, purely emissive: each segment adds length x
// its mean emission, so tets are drawn in any order (no keys, no sort) and blended additively.
// Included after volume_raster.glsl.

// Mean of e over s from a to b: exact for piecewise-linear e (trapezoids between the knots, each
// weighted by its share of [a, b]: e (up to 1e9) times an interval of s (up to 2e38) overflows float).
vec3 emissionAt(float s) {
  vec3 e;
  float r;
  nebelTransferAt(nebelUpperBound(s), s, e, r);
  return e;
}

vec3 meanEmission(float a, float b) {
  float lo = min(a, b), hi = max(a, b);
  vec3 eLo = emissionAt(lo), eHi = emissionAt(hi);
  float span = hi - lo;
  if (!(span > 1e-7 * max(abs(hi), 1e-30))) return 0.5 * (eLo + eHi);
  int last = nebelLowerBound(hi);  // knots [first, last) lie strictly inside (lo, hi)
  vec3 mean = vec3(0.0);
  float x0 = lo;
  vec3 e0 = eLo;
  for (int k = nebelUpperBound(lo); k < last; ++k) {
    float x1 = nebelTransfer.knots[k].s;
    vec3 e1 = nebelTransfer.knots[k].emission.rgb;
    mean += 0.5 * (e0 + e1) * ((x1 - x0) / span);
    x0 = x1;
    e0 = e1;
  }
  return mean + 0.5 * (e0 + eHi) * ((hi - x0) / span);
}

vec4 integratePiece(float s0, float s1, float len) { return vec4(len * meanEmission(s0, s1), 0.0); }

vec4 integrateCloud(float f0, float f1, vec3 g0, vec3 g1, float len) {
  float k = volume.cloud.a;
  vec3 albedo = volume.cloud.rgb;
  f0 = max(f0, 0.0);
  f1 = max(f1, 0.0);
  // Emission only, l x the exact mean of albedo x g x k f (linear x linear).
  return vec4(len * k * albedo * (2.0 * g0 * f0 + g0 * f1 + g1 * f0 + 2.0 * g1 * f1) / 6.0, 0.0);
}

vec4 fragmentColor(vec3 radiance, float tau) { return vec4(radiance, 0.0); }  // added: no alpha
