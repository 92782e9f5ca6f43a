// Volume method exact: each segment integrated in closed form per fragment (optics.glsl), the oracle
// the table is measured against. Included after volume_raster.glsl.

vec4 integratePiece(float s0, float s1, float len) { return segmentIntegralExact(s0, s1, len); }

vec4 integrateCloud(float f0, float f1, vec3 g0, vec3 g1, float len) {
  return cloudSegmentExact(max(f0, 0.0), max(f1, 0.0), g0, g1, len, volume.cloud.a, volume.cloud.rgb);
}

vec4 fragmentColor(vec3 radiance, float tau) { return vec4(radiance, alphaFromTau(tau)); }
