// Haze (aerial perspective): Rayleigh extinction and in-scattering along the segment from the eye to a
// camera-relative point p, in an exponential atmosphere beta(y) = beta_eye exp(-(y - y_eye) / H)
// (scene key "haze"; docs/scene-format.md). Include after the Frame uniform block.
//   optical depth   tau = beta_eye |p| (1 - exp(-x)) / x,  x = p.y / H  (exact for a straight segment)
//   transmittance   T = exp(-tau) per channel
//   in-scattered    S (1 - T), S = sun x 3/16 (1 + cos^2 theta) + ambient / 2 (scattering = extinction,
//                   the source constant along the segment, its light not attenuated on the way in)
#ifndef NEBEL_HAZE_GLSL
#define NEBEL_HAZE_GLSL

bool hazeOn() { return frame.hazeEye.w != 0.0; }

// (1 - exp(-x)) / x, without cancellation near 0.
float hazeDepthFactor(float x) {
  x = max(x, -80.0);  // exp(80) is still finite in float
  if (abs(x) < 0.05) return 1.0 - x * (1.0 / 2.0 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)));
  return (1.0 - exp(-x)) / x;
}

vec3 hazeOpticalDepth(vec3 p) { return frame.hazeEye.rgb * (length(p) * hazeDepthFactor(p.y * frame.hazeEye.w)); }

// 1 - exp(-tau) per channel, by its series below 1/32 (float cancellation).
vec3 oneMinusExp(vec3 tau) {
  vec3 series = tau * (1.0 - tau * (1.0 / 2.0 - tau * (1.0 / 6.0 - tau / 24.0)));
  return mix(1.0 - exp(-tau), series, lessThan(tau, vec3(1.0 / 32.0)));
}

// In-scattered radiance per unit (1 - T) for the view direction `dir` (unit).
vec3 hazeSource(vec3 dir) {
  vec3 s = 0.5 * frame.ambient.rgb;
  if (frame.sunDirection.w != 0.0) {
    float c = dot(dir, frame.sunDirection.xyz);
    s += frame.sunRadiance.rgb * (3.0 / 16.0) * (1.0 + c * c);
  }
  return s;
}

#endif
