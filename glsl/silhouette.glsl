// The screen silhouette of a convex cell or brick from its 8 camera-relative corners (include after the
// Frame uniform block): the convex hull of the projected corners (at most 6 points for a
// parallelepiped; 8 slots), or, when a corner lies nearer than the near plane, a screen box of the part
// beyond it at depth 1 (the fragments then compute their segment alone). Used by the cells and bricks
// classification passes.
#ifndef NEBEL_SILHOUETTE_GLSL
#define NEBEL_SILHOUETTE_GLSL

float orient(vec2 a, vec2 b, vec2 c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

// Writes the silhouette's n points to q, the last repeated into the unused slots (n = 0: nothing to
// draw; 4: a near-plane box), and its depth (the nearest corner's; 1 for a near-plane box). `dilate` widens the hull by that many pixels (each edge
// moved outward; the vertices along their bisectors, at most 16 pixels): a fragment shader that decides
// coverage itself from exact ray-box tests then sees every pixel whose ray touches the box, including
// rays that run inside a face plane through the eye (on the image of that face's edge).
int boxSilhouette(vec3 v[8], float dilate, out vec2 q[8], out float depth) {
  float near = frame.depthRange.x;
  bool crossesNear = false;
  for (uint k = 0u; k < 8u; ++k) crossesNear = crossesNear || dot(v[k], frame.cameraForward.xyz) < near;
  for (uint k = 0u; k < 8u; ++k) q[k] = vec2(0.0);
  if (crossesNear) {
    // Screen box of the part beyond the near plane: corners there and the crossings of the 12 edges.
    vec2 lo = vec2(1e30), hi = vec2(-1e30);
    for (uint k = 0u; k < 8u; ++k) {
      float dk = dot(v[k], frame.cameraForward.xyz);
      if (dk >= near) {
        vec4 c = frame.clipFromWorld * vec4(v[k], 1.0);
        lo = min(lo, c.xy / c.w);
        hi = max(hi, c.xy / c.w);
      }
      for (uint axis = 0u; axis < 3u; ++axis) {
        uint m = k | (1u << axis);
        if (m == k) continue;
        float dm = dot(v[m], frame.cameraForward.xyz);
        if ((dk < near) == (dm < near)) continue;
        vec4 c = frame.clipFromWorld * vec4(mix(v[k], v[m], (near - dk) / (dm - dk)), 1.0);
        lo = min(lo, c.xy / c.w);
        hi = max(hi, c.xy / c.w);
      }
    }
    // One pixel wider: the box only bounds where its fragments look (their planes decide), and a box
    // edge exactly on the image of a face through the eye (an eye on a lattice plane) must not leave
    // that row of pixels to the neighbour's box alone, whose planes reject it (a crack).
    lo = max(lo - 2.0 * frame.viewport.zw, vec2(-1.0));
    hi = min(hi + 2.0 * frame.viewport.zw, vec2(1.0));
    depth = 1.0;
    if (!(lo.x < hi.x && lo.y < hi.y)) return 0;
    q[0] = lo;
    q[1] = vec2(hi.x, lo.y);
    q[2] = hi;
    q[3] = vec2(lo.x, hi.y);
    for (uint k = 4u; k < 8u; ++k) q[k] = q[3];  // the fan's last triangles degenerate
    return 4;
  }
  vec2 p[8];
  depth = 0.0;
  for (uint k = 0u; k < 8u; ++k) {
    vec4 c = frame.clipFromWorld * vec4(v[k], 1.0);
    p[k] = c.xy / c.w;
    depth = max(depth, c.z / c.w);  // reversed Z: the nearest corner
  }
  // Convex hull (Andrew's monotone chain) of the 8 projected corners.
  for (int i = 1; i < 8; ++i) {  // insertion sort by (x, y)
    vec2 key = p[i];
    int j = i - 1;
    while (j >= 0 && (p[j].x > key.x || (p[j].x == key.x && p[j].y > key.y))) {
      p[j + 1] = p[j];
      --j;
    }
    p[j + 1] = key;
  }
  vec2 hull[16];
  int h = 0;
  for (int i = 0; i < 8; ++i) {  // lower hull
    while (h >= 2 && orient(hull[h - 2], hull[h - 1], p[i]) <= 0.0) --h;
    hull[h++] = p[i];
  }
  for (int i = 6, lower = h + 1; i >= 0; --i) {  // upper hull
    while (h >= lower && orient(hull[h - 2], hull[h - 1], p[i]) <= 0.0) --h;
    hull[h++] = p[i];
  }
  int n = min(h - 1, 8);  // the last point repeats the first
  if (n < 3) return 0;
  if (dilate > 0.0) {
    // In pixels (the NDC axes scale differently), counter-clockwise: outward normals (e.y, -e.x).
    vec2 toPixels = 0.5 * frame.viewport.xy;
    vec2 moved[8];
    for (int i = 0; i < n; ++i) {
      vec2 a = hull[(i + n - 1) % n] * toPixels, b = hull[i] * toPixels, c = hull[(i + 1) % n] * toPixels;
      vec2 e1 = normalize(b - a), e2 = normalize(c - b);
      vec2 n1 = vec2(e1.y, -e1.x), n2 = vec2(e2.y, -e2.x);
      vec2 offset = (n1 + n2) / max(1.0 + dot(n1, n2), 1.0 / 128.0);
      float len = length(offset);
      if (len > 16.0) offset *= 16.0 / len;
      moved[i] = (b + dilate * offset) / toPixels;
    }
    for (int i = 0; i < n; ++i) hull[i] = moved[i];
  }
  for (int k = 0; k < 8; ++k) q[k] = hull[min(k, n - 1)];
  return n;
}

#endif
