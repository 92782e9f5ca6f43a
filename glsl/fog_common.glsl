// Shared by the fog fragment shaders: the pixel's view ray and planar depths.
#ifndef NEBEL_FOG_COMMON_GLSL
#define NEBEL_FOG_COMMON_GLSL

float planarDepth(float z) {
  float n = frame.depthRange.x, f = frame.depthRange.y;
  return n * f / (z * (f - n) + n);
}

// Direction of the pixel's ray scaled so that eye + t dir lies at planar depth t.
vec3 pixelRay() {
  vec2 ndc = gl_FragCoord.xy * frame.viewport.zw * 2.0 - 1.0;
  return frame.cameraForward.xyz + ndc.x * frame.cameraRight.w * frame.cameraRight.xyz -
         ndc.y * frame.cameraUp.w * frame.cameraUp.xyz;
}

#endif
