// GLSL twin of src/optics/shading.cpp: sky gradient and Lambertian surfaces. Reads the frame's uniform
// block `frame` (declare it before including this: a FrameUniforms passed by value is copied whole per
// call on lavapipe).
#ifndef NEBEL_SHADING_GLSL
#define NEBEL_SHADING_GLSL

vec3 skyRadiance(vec3 dir) {
  if (frame.skyZenith.w == 0.0) return frame.background.rgb;
  float t = sqrt(clamp(dir.y, 0.0, 1.0));
  return frame.skyHorizon.rgb + t * (frame.skyZenith.rgb - frame.skyHorizon.rgb);
}

// `sunVisible`: 1 where the sun reaches the point, 0 in a shadow (sunPastTerrain), exp(-tau) in the
// volumes'; `skyVisible`: the fraction of the sky's light that reaches it (skyVisibility).
vec3 surfaceRadiance(vec3 albedo, vec3 normal, float sunVisible, float skyVisible) {
  vec3 irradiance = skyVisible * frame.ambient.rgb;
  if (frame.sunDirection.w != 0.0) irradiance += sunVisible * frame.sunRadiance.rgb * max(0.0, dot(normal, frame.sunDirection.xyz));
  return albedo * irradiance;
}

vec3 surfaceRadiance(vec3 albedo, vec3 normal) { return surfaceRadiance(albedo, normal, 1.0, 1.0); }

// Whether the sun reaches the terrain's surface at the camera-relative point `rel` past the terrain
// (src/terrain/sun_horizon.h SunHorizon::surfaceLit: lit where the grid's height there, not the LOD
// mesh's, is at least the horizon's; outside the grid, lit). `horizon`: the grid's (horizon, height)
// per grid point (RG32F, S x S, texel (i, j) = grid point (i, j)).
float sunPastTerrain(sampler2D horizon, vec3 rel) {
  if (frame.terrainShadowParams.z == 0.0) return 1.0;
  const vec2 g = (rel.xz - frame.terrainShadow.xy) * frame.terrainShadow.zw;  // grid coordinates
  const float last = frame.terrainShadowParams.x - 1.0;
  if (any(lessThan(g, vec2(0.0))) || any(greaterThan(g, vec2(last)))) return 1.0;
  const vec2 h = texture(horizon, (g + 0.5) / frame.terrainShadowParams.x).rg;
  return h.y >= h.x ? 1.0 : 0.0;
}

// The optical depth between the camera-relative point `rel` and the sun through the volumes
// (src/optics/volume_shadow.h VolumeShadowMap::opticalDepth, per map): `maps` holds map m in the
// slices [m (K + 2), (m + 1) (K + 2)) (K = slices, res x res columns each): its columns' t_in and t_out,
// then tau at the K depths between them; the rows give the column coordinates (a, b) and the depth t.
float volumeShadowDepth(sampler3D maps, vec3 rel) {
  const int count = int(frame.volumeShadowParams.x);
  if (count == 0) return 0.0;
  const float res = frame.volumeShadowParams.y, K = frame.volumeShadowParams.z, last = res - 1.0;
  const float depth = (K + 2.0) * float(count);
  const vec4 p = vec4(rel, 1.0);
  float tau = 0.0;
  for (int m = 0; m < count; ++m) {
    const vec3 c = vec3(dot(frame.volumeShadowRows[3 * m], p), dot(frame.volumeShadowRows[3 * m + 1], p),
                        dot(frame.volumeShadowRows[3 * m + 2], p));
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

// The fraction of the sky's light that reaches the surface at the camera-relative point `rel` past the
// volumes (src/optics/volume_shadow.h SkyVisibilityGrid::at): `grid` holds V per grid point (R32F, S x S,
// texel (i, j) = grid point (i, j)); 1 outside it or without one.
float skyVisibility(sampler2D grid, vec3 rel) {
  if (frame.skyVisibilityParams.z == 0.0) return 1.0;
  const vec2 g = (rel.xz - frame.skyVisibility.xy) * frame.skyVisibility.zw;  // grid coordinates
  const float last = frame.skyVisibilityParams.x - 1.0;
  if (any(lessThan(g, vec2(0.0))) || any(greaterThan(g, vec2(last)))) return 1.0;
  return texture(grid, (g + 0.5) / frame.skyVisibilityParams.x).r;
}

#endif
