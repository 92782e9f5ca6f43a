// The pixel's view ray and planar depths, for fragment shaders (include after the Frame uniform block).
#ifndef NEBEL_VIEW_RAY_GLSL
#define NEBEL_VIEW_RAY_GLSL

// Planar depth from reversed-Z depth: z = n (f - d) / (d (f - n)).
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
