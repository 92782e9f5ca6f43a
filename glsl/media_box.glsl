// The media box: the camera-relative bounds of a scene's volumes (FrameUniforms.mediaBoxMin/Max). Where
// fog and volumes meet on a ray, the volume pieces need the fog's radiance from the eye to their depth,
// F(t) (docs/architecture.md, "One atmosphere"); the fog slices pass draws it in slices of each ray's
// depth (shared.h NEBEL_FOG_SLICE_TARGETS): from near to where the ray enters the box (exact: the fog in
// front of every volume; fogFrontEnd), and the box's depth range in NEBEL_FOG_MID_SLICES equal parts,
// each with the fog's first two depth moments in it (fogSpan). Include after the Frame uniform block.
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

// Where the depth a fog pass of slice `slice` (NEBEL_FOG_SLICE_*) draws ends: the frame's far plane, or
// the box's entry for the fog in front of it (each clipped to the opaque surface by the fog shaders).
float fogFrontEnd(int slice, vec3 dir) {
  return slice == NEBEL_FOG_SLICE_ALL ? frame.depthRange.y : mediaBoxRange(dir).x;
}

// Part k (< NEBEL_FOG_MID_SLICES) of the box's depth range `box`.
vec2 fogMidSlice(vec2 box, int k) {
  float h = (box.y - box.x) / float(NEBEL_FOG_MID_SLICES);
  return vec2(box.x + float(k) * h, k == NEBEL_FOG_MID_SLICES - 1 ? box.y : box.x + float(k + 1) * h);
}

// Where the fog lies inside a part [a, b] of the box's range: the slices pass sums its radiance there
// (`rgb`) and its first and second depth moments (u = t - a, weighted by the radiance summed over R, G,
// B), and the interval [c, d] with that mean and variance, d - c = sqrt(12 var), is where F rises by
// `rgb`. Exact when the fog inside the part is one interval of uniform fog along the ray (a volume
// reaching out of the fog's top or through a thin layer; two layers a volume spans fall in different
// parts unless they are nearer than the range / NEBEL_FOG_MID_SLICES); a ramp over the fog's spread
// otherwise.
vec2 fogSpan(vec2 ab, vec3 rgb, float m1, float m2) {
  float w = rgb.r + rgb.g + rgb.b;
  if (!(w > 0.0)) return ab;
  float mean = m1 / w, halfWidth = sqrt(3.0 * max(m2 / w - mean * mean, 0.0));
  return clamp(ab.x + mean + vec2(-halfWidth, halfWidth), ab.x, ab.y);
}

#endif
