// The media box: the camera-relative bounds of a scene's volumes (FrameUniforms.mediaBoxMin/Max). Where
// fog and volumes meet on a ray, the volume pieces need the fog's radiance from the eye to their depth,
// F(t) (docs/architecture.md, "One atmosphere"); the fog pass draws it in two slices of each ray's
// depth: from near to where the ray enters the box (exact: the fog in front of every volume), and the
// box's depth range (F inside it is interpolated linearly from the slice's total: exact for fog uniform
// along the ray there, and for fog wholly in front of or behind the volumes). Include after the Frame
// uniform block.
#ifndef NEBEL_MEDIA_BOX_GLSL
#define NEBEL_MEDIA_BOX_GLSL

bool fogMixOn() { return frame.mediaBoxMin.w != 0.0; }

// Planar depths [a, b] of the ray eye + t dir inside the box, a >= near; a = b = near where it misses.
vec2 mediaBoxRange(vec3 dir) {
  vec3 safe = mix(dir, vec3(1e-30), lessThan(abs(dir), vec3(1e-30)));
  vec3 t0 = frame.mediaBoxMin.xyz / safe, t1 = frame.mediaBoxMax.xyz / safe;
  vec3 lo = min(t0, t1), hi = max(t0, t1);
  float n = frame.depthRange.x;
  float a = max(max(max(lo.x, lo.y), lo.z), n), b = min(min(hi.x, hi.y), hi.z);
  return b > a ? vec2(a, b) : vec2(n);
}

// The depth range a fog pass of slice `slice` (NEBEL_FOG_SLICE_*) adds: [near, far] for the frame,
// else one of the two slices above (each clipped to the opaque surface by the fog shaders as ever).
vec2 fogSlice(int slice, vec3 dir) {
  if (slice == NEBEL_FOG_SLICE_ALL) return frame.depthRange.xy;
  vec2 r = mediaBoxRange(dir);
  return slice == NEBEL_FOG_SLICE_FRONT ? vec2(frame.depthRange.x, r.x) : r;
}

// Where the fog lies inside the box's depth range [a, b]: the slice passes also sum its first and second
// depth moments there (u = t - a, weighted by the fog's radiance summed over R, G, B: `mid`'s alpha and
// `front`'s alpha), and the interval [c, d] with that mean and variance, d - c = sqrt(12 var), is where
// F rises from front to front + mid. Exact when the fog inside the range is one interval of uniform
// fog along the ray (a volume reaching out of the fog's top or through a thin layer); a ramp over the
// fog's spread otherwise.
vec2 fogSpan(vec2 ab, vec4 front, vec4 mid) {
  float w = mid.r + mid.g + mid.b;
  if (!(w > 0.0)) return ab;
  float mean = mid.a / w, halfWidth = sqrt(3.0 * max(front.a / w - mean * mean, 0.0));
  return clamp(ab.x + mean + vec2(-halfWidth, halfWidth), ab.x, ab.y);
}

#endif
