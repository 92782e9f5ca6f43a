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

// The opaque pass's output for a surface of radiance L at camera-relative point p, in the frame's layer
// mode: L T + S (1 - T), alpha the mean of 1 - T over R, G, B (the haze is a medium in front of it).
vec4 hazedSurface(vec3 radiance, vec3 p) {
  const int layer = int(frame.layer.x);
  if (layer == NEBEL_LAYER_DISTANCE) return vec4(length(p), 0.0, 0.0, 0.0);
  if (!hazeOn()) return layer == NEBEL_LAYER_FRAME ? vec4(radiance, 0.0) : vec4(0.0);
  vec3 scattered = oneMinusExp(hazeOpticalDepth(p));  // 1 - T
  if (layer == NEBEL_LAYER_HAZE_ALPHA) return vec4(scattered, 0.0);
  vec3 source = hazeSource(normalize(p));
  if (layer == NEBEL_LAYER_HAZE_SCATTER) return vec4(source * scattered, 0.0);
  return vec4(radiance * (1.0 - scattered) + source * scattered, (scattered.r + scattered.g + scattered.b) / 3.0);
}

// A medium's piece seen through the haze: a piece at camera-relative point p of premultiplied radiance C
// and optical depth tau becomes
//     T C + (1 - exp(-tau)) S (1 - T),   T = the haze's transmittance from the eye to p,
// composited as before (alpha unchanged). Over the opaque pass's L_s T_s + S (1 - T_s), pieces blended
// back to front this way give exactly the integral of the summed medium (haze + the pieces) along the
// ray, to the haze's variation across one piece: the over operator attenuates the haze behind a piece
// by its alpha, and the second term puts back what the haze in front of it scatters, unattenuated by
// the piece (docs/architecture.md, "One atmosphere"). `source` = hazeSource(ray direction).
vec3 hazedPiece(vec3 radiance, float tau, vec3 p, vec3 source) {
  vec3 scattered = oneMinusExp(hazeOpticalDepth(p));
  return radiance * (1.0 - scattered) + (1.0 - exp(-tau)) * source * scattered;
}

#endif
