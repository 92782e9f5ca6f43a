// GLSL twin of src/optics/shading.cpp: sky gradient and Lambertian surfaces.
#ifndef NEBEL_SHADING_GLSL
#define NEBEL_SHADING_GLSL

vec3 skyRadiance(FrameUniforms f, vec3 dir) {
  if (f.skyZenith.w == 0.0) return f.background.rgb;
  float t = sqrt(clamp(dir.y, 0.0, 1.0));
  return f.skyHorizon.rgb + t * (f.skyZenith.rgb - f.skyHorizon.rgb);
}

vec3 surfaceRadiance(FrameUniforms f, vec3 albedo, vec3 normal) {
  vec3 irradiance = f.ambient.rgb;
  if (f.sunDirection.w != 0.0) irradiance += f.sunRadiance.rgb * max(0.0, dot(normal, f.sunDirection.xyz));
  return albedo * irradiance;
}

#endif
