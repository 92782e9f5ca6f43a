// Volume method preintegrated: Röttger's pre-integrated cell projection, each segment looked up in the
// 3D table (Sf, Sb, l) built by preint_table.comp. Included after volume_raster.glsl.
layout(set = 0, binding = NEBEL_VOL_TABLE) uniform sampler3D preintTable;

vec4 integratePiece(float s0, float s1, float len) {
  // Where the table cannot resolve the segment (its optical depth jumps between neighbouring scalar
  // texels), integrate it exactly: a few fragments at opaque silhouettes pay, the rest look it up.
  if (kTableFallback && len * volume.tableLimits.x > NEBEL_TABLE_MAX_TEXEL_DEPTH) return segmentIntegralExact(s0, s1, len);
  vec3 tc = nebelPreintTexCoord(s0, s1, len, volume.tableRange.x, volume.tableRange.y, volume.tableRange.z,
                                volume.tableRange.w, volume.tableSize.w, volume.tableSize.xyz);
  vec4 seg = texture(preintTable, tc);
  return vec4(seg.rgb, max(seg.a, 0.0));
}

vec4 integrateCloud(float f0, float f1, vec3 g0, vec3 g1, float len) {
  float k = volume.cloud.a;
  vec3 albedo = volume.cloud.rgb;
  f0 = max(f0, 0.0);
  f1 = max(f1, 0.0);
  // The seed's trick: the table holds kappa(g) = g x rho_max pre-integrated at rho_max; the segment is
  // stretched to l' = l x rho(f) / rho_max, rho(f) its mean extinction (the optical depth is exact).
  // g is rgb: one lookup per channel (the table is linear in kappa, so channels are independent).
  // Where the density changes by more than NEBEL_CLOUD_MAX_DEPTH_CHANGE in optical depth along the
  // segment, the stretched uniform segment weights the emission too wrongly: integrate exactly.
  if (kTableFallback && k * abs(f1 - f0) * len > NEBEL_CLOUD_MAX_DEPTH_CHANGE)
    return cloudSegmentExact(f0, f1, g0, g1, len, k, albedo);
  float tau = 0.5 * k * (f0 + f1) * len;
  float lp = tau / volume.tableLimits.y;
  vec3 c;
  for (int ch = 0; ch < 3; ++ch) {
    vec3 tc = nebelPreintTexCoord(g0[ch], g1[ch], lp, volume.tableRange.x, volume.tableRange.y, volume.tableRange.z,
                                  volume.tableRange.w, volume.tableSize.w, volume.tableSize.xyz);
    c[ch] = texture(preintTable, tc).r;
  }
  return vec4(albedo * c, tau);
}

vec4 fragmentColor(vec3 radiance, float tau) { return vec4(radiance, alphaFromTau(tau)); }
