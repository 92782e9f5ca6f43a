// GLSL twin of src/optics/shading.cpp: sky gradient and Lambertian surfaces.
#ifndef NEBEL_SHADING_GLSL
#define NEBEL_SHADING_GLSL

vec3 skyRadiance(FrameUniforms f, vec3 dir) {
  if (f.skyZenith.w == 0.0) return f.background.rgb;
  float t = sqrt(clamp(dir.y, 0.0, 1.0));
  return f.skyHorizon.rgb + t * (f.skyZenith.rgb - f.skyHorizon.rgb);
}

// `sunVisible`: 1 where the sun reaches the point, 0 in a shadow (sunPastTerrain).
vec3 surfaceRadiance(FrameUniforms f, vec3 albedo, vec3 normal, float sunVisible) {
  vec3 irradiance = f.ambient.rgb;
  if (f.sunDirection.w != 0.0) irradiance += sunVisible * f.sunRadiance.rgb * max(0.0, dot(normal, f.sunDirection.xyz));
  return albedo * irradiance;
}

vec3 surfaceRadiance(FrameUniforms f, vec3 albedo, vec3 normal) { return surfaceRadiance(f, albedo, normal, 1.0); }

// Whether the sun reaches the terrain's surface at the camera-relative point `rel` past the terrain
// (src/terrain/sun_horizon.h SunHorizon::surfaceLit: lit where the grid's height there, not the LOD
// mesh's, is at least the horizon's; outside the grid, lit). `horizon`: the grid's (horizon, height)
// per grid point (RG32F, S x S, texel (i, j) = grid point (i, j)).
float sunPastTerrain(FrameUniforms f, sampler2D horizon, vec3 rel) {
  if (f.terrainShadowParams.z == 0.0) return 1.0;
  const vec2 g = (rel.xz - f.terrainShadow.xy) * f.terrainShadow.zw;  // grid coordinates
  const float last = f.terrainShadowParams.x - 1.0;
  if (any(lessThan(g, vec2(0.0))) || any(greaterThan(g, vec2(last)))) return 1.0;
  const vec2 h = texture(horizon, (g + 0.5) / f.terrainShadowParams.x).rg;
  return h.y >= h.x ? 1.0 : 0.0;
}

// The optical depth between the camera-relative point `rel` and the sun through the volumes
// (src/optics/volume_shadow.h VolumeShadowMap::opticalDepth, per map): `maps` holds map m in the
// slices [m (K + 2), (m + 1) (K + 2)) (K = slices, res x res columns each): its columns' t_in and t_out,
// then tau at the K depths between them; the rows give the column coordinates (a, b) and the depth t.
float volumeShadowDepth(FrameUniforms f, sampler3D maps, vec3 rel) {
  const int count = int(f.volumeShadowParams.x);
  if (count == 0) return 0.0;
  const float res = f.volumeShadowParams.y, K = f.volumeShadowParams.z, last = res - 1.0;
  const float depth = (K + 2.0) * float(count);
  const vec4 p = vec4(rel, 1.0);
  float tau = 0.0;
  for (int m = 0; m < count; ++m) {
    const vec3 c = vec3(dot(f.volumeShadowRows[3 * m], p), dot(f.volumeShadowRows[3 * m + 1], p),
                        dot(f.volumeShadowRows[3 * m + 2], p));
    if (any(lessThan(c.xy, vec2(0.0))) || any(greaterThan(c.xy, vec2(last)))) continue;
    const vec2 xy = (c.xy + 0.5) / res;
    const float block = float(m) * (K + 2.0);
    const float tIn = texture(maps, vec3(xy, (block + 0.5) / depth)).r;
    const float tOut = texture(maps, vec3(xy, (block + 1.5) / depth)).r;
    const float g = tOut > tIn ? clamp((c.z - tIn) / (tOut - tIn), 0.0, 1.0) : (c.z >= tIn ? 1.0 : 0.0);
    tau += texture(maps, vec3(xy, (block + 2.5 + g * (K - 1.0)) / depth)).r;
  }
  return tau;
}

#endif
