#version 450
// The accurate lighting's random walks on the GPU (scene key quality.walks with walk_device "gpu"): the
// multiply scattered J_ms of a lit cloud at each target lattice point, the GPU twin of
// nebel::multipleScatteringWalks (src/optics/walks.h: the estimator, its units and its limits).
// Walk dispatches (finish = 0): `slots` invocations per target (a GPU wants hundreds of thousands of
// invocations; a cloud has tens of thousands of points), invocation (target t, slot s) walks the paths
// firstPath + s, firstPath + s + slots, ... below firstPath + pathCount and adds them to slot s's sums.
// The finishing dispatch (finish = 1, one invocation per target) writes the slots' total / paths,
// clamped to `limit` (0: none), into the output. Render/walk_pass.cpp records them.
//
// What the renderer provides (descriptor set 0):
//   binding 0  uniform WalkUniforms (std140, 272 bytes) = nebel::GpuWalkUniforms (packWalkUniforms).
//   binding 1  readonly float per lattice point (x fastest): the density f (the full grid: no halving).
//   binding 2  readonly float per lattice point: the optical depth to the sun (WalkSetup::sunDepth).
//   binding 3  readonly uvec2 per target: x = the output's index (the pass vertex), y = the lattice index.
//   binding 4  vec4 per target and slot (t x slots + s): rgb = the sums of its paths so far (zeroed first).
//   binding 5  uvec4 per target and slot: x += real collisions, y += paths given up; z = 1 (slot 0) if the
//              output was clamped.
//   binding 6  writeonly vec4 per output: rgb = J_ms (the finishing dispatch only).
// Dispatch: (ceil(invocations / 64), 1, 1) groups (targets x slots, or targets to finish); above 65535
// (65535, ceil(groups / 65535), 1): the invocation is x + y x (groups in x) x 64. A compute -> compute
// barrier between dispatches (bindings 4 and 5).
//
// Random numbers: a counter-based hash per path, pcg4d (Jarzynski and Olano, "Hash Functions for GPU
// Rendering", JCGT 9(3), 2020) of (lattice index, path, counter, seed): four numbers per call, so a path's
// numbers depend only on those and not on how the paths are split into dispatches. Not the CPU twin's PCG32
// stream: the two agree within the estimator's noise, not bit for bit (tests/gpu/test_cloud.cpp).

layout(local_size_x = 64) in;

layout(std140, set = 0, binding = 0) uniform WalkUniforms {
  mat4 latticeFromWorld;  // linear part
  mat4 worldFromLattice;  // linear part
  vec4 sun;               // xyz world unit towards the sun; w = 1: next-event estimation
  vec4 sunTerm;           // rgb = sunRadiance / 4; w = the majorant k max f
  vec4 sky;               // rgb = ambient; w = k (rho = k f)
  vec4 albedo;            // rgb
  vec4 phase;             // x = type (0 isotropic, 1 HG, 2 two-lobe), y = g_forward, z = g_back, w = weight
  vec4 eye;               // xyz = the eye in lattice coordinates; w = 1: towards the eye
  ivec4 dims;             // xyz = the grid; w = the targets
  ivec4 counts;           // x = paths per point, y, z = strata (u, v), w = max collisions
  ivec4 limits;           // x = max tentative collisions a path, y = the seed, z = 1: the sun's lobe too
} u;

layout(std430, set = 0, binding = 1) readonly buffer Density { float density[]; };
layout(std430, set = 0, binding = 2) readonly buffer SunDepth { float sunDepth[]; };
layout(std430, set = 0, binding = 3) readonly buffer Targets { uvec2 targets[]; };
layout(std430, set = 0, binding = 4) buffer Sums { vec4 sums[]; };
layout(std430, set = 0, binding = 5) buffer Counters { uvec4 counters[]; };
layout(std430, set = 0, binding = 6) writeonly buffer Source { vec4 walkSource[]; };

layout(push_constant) uniform Push {
  uint firstPath;
  uint pathCount;
  uint finish;
  float limit;
  uint slots;
} pc;

const float kPi = 3.14159265358979;
const float kLobeMaxSunDepth = 8.0;  // walks.cpp: the sun lobe's sample only where the sun's depth is below

uvec4 pcg4d(uvec4 v) {
  v = v * 1664525u + 1013904223u;
  v.x += v.y * v.w;
  v.y += v.z * v.x;
  v.z += v.x * v.y;
  v.w += v.y * v.z;
  v ^= v >> 16u;
  v.x += v.y * v.w;
  v.y += v.z * v.x;
  v.z += v.x * v.y;
  v.w += v.y * v.z;
  return v;
}

uvec4 rngKey;  // (lattice index, path, counter, seed)
uvec4 rngBlock;
uint rngLeft;

float rand() {  // [0, 1) with 24 bits
  if (rngLeft == 0u) {
    rngBlock = pcg4d(rngKey);
    rngKey.z += 1u;
    rngLeft = 4u;
  }
  --rngLeft;
  return float(rngBlock[rngLeft] >> 8u) * (1.0 / 16777216.0);
}

// FastSampler (src/optics/grid_sampler.h): trilinear in a grid at a point inside [0, dims - 1].
#define TRILINEAR(buf, q, result)                                                               \
  {                                                                                             \
    const ivec3 n_ = u.dims.xyz;                                                                \
    const ivec3 o_ = ivec3(greaterThan(n_, ivec3(1)));                                          \
    const vec3 p_ = max(q, vec3(0.0));                                                          \
    const ivec3 i_ = min(ivec3(p_), max(n_ - 2, ivec3(0)));                                     \
    const vec3 f_ = min(p_ - vec3(i_), vec3(1.0)) * vec3(o_);                                   \
    const uint sy_ = uint(n_.x), sz_ = uint(n_.x) * uint(n_.y);                                 \
    const uint c_ = uint(i_.x) + sy_ * uint(i_.y) + sz_ * uint(i_.z);                           \
    const uint dx_ = uint(o_.x), dy_ = sy_ * uint(o_.y), dz_ = sz_ * uint(o_.z);                \
    const float c00_ = mix(buf[c_], buf[c_ + dx_], f_.x);                                       \
    const float c10_ = mix(buf[c_ + dy_], buf[c_ + dy_ + dx_], f_.x);                           \
    const float c01_ = mix(buf[c_ + dz_], buf[c_ + dz_ + dx_], f_.x);                           \
    const float c11_ = mix(buf[c_ + dy_ + dz_], buf[c_ + dy_ + dz_ + dx_], f_.x);               \
    result = mix(mix(c00_, c10_, f_.y), mix(c01_, c11_, f_.y), f_.z);                           \
  }

// The phase x 4 pi at the cosine mu (lighting.h phase4pi).
float hg4pi(float g, float mu) {
  const float d = max(1.0 + g * g - 2.0 * g * mu, 1e-12);
  return (1.0 - g * g) / (d * sqrt(d));
}
float phase4pi(float mu) {
  const int type = int(u.phase.x);
  if (type == 1) return hg4pi(u.phase.y, mu);
  if (type == 2) return u.phase.w * hg4pi(u.phase.y, mu) + (1.0 - u.phase.w) * hg4pi(u.phase.z, mu);
  return 1.0;
}

float hgCosine(float g, float x) {
  if (abs(g) < 1e-3) return 1.0 - 2.0 * x;
  const float s = (1.0 - g * g) / (1.0 - g + 2.0 * g * x);
  return clamp((1.0 + g * g - s * s) / (2.0 * g), -1.0, 1.0);
}

// lighting.cpp orthonormalBasis (Duff et al.'s branch-free basis, the same formulas).
void orthonormalBasis(vec3 s, out vec3 a, out vec3 b) {
  if (s.y < -0.9999999) {
    a = vec3(1.0, 0.0, 0.0);
    b = vec3(0.0, 0.0, 1.0);
    return;
  }
  const float h = 1.0 / (1.0 + s.y), c = -s.x * s.z * h;
  a = vec3(1.0 - s.x * s.x * h, -s.x, c);
  b = vec3(c, -s.z, 1.0 - s.z * s.z * h);
}

// walks.h samplePhase: a direction from the phase around w.
vec3 samplePhase(vec3 w, float u1, float u2, float u3) {
  const int type = int(u.phase.x);
  float c = 1.0 - 2.0 * u1;
  if (type == 1) c = hgCosine(u.phase.y, u1);
  else if (type == 2) c = hgCosine(u3 < u.phase.w ? u.phase.y : u.phase.z, u1);
  const float s = sqrt(max(0.0, 1.0 - c * c)), phi = 2.0 * kPi * u2;
  vec3 a, b;
  orthonormalBasis(w, a, b);
  return normalize(c * w + s * cos(phi) * a + s * sin(phi) * b);
}

// The sun lobe's strategy from q (walks.cpp sunwardSample): a direction w2 from the phase around the sun,
// a free flight along it, and at its collision y the sun's light weight x albedo x E x Pa Pb / (Pa + Pb)
// x T_sun(y), Pa = 4 pi p(from . w2) (1 for a uniform first direction), Pb = 4 pi p(w2 . s).
vec3 sunwardSample(vec3 q, vec3 weight, vec3 from, bool uniformStart) {
  const float r1 = rand(), r2 = rand(), r3 = rand();
  const vec3 w2 = samplePhase(u.sun.xyz, r1, r2, r3);
  const vec3 d2 = mat3(u.latticeFromWorld) * w2;
  const vec3 hi = vec3(u.dims.xyz - 1);
  const float majorant = u.sunTerm.w;
  for (int steps = 0; steps < u.limits.x; ++steps) {
    q += (-log(1.0 - rand()) / majorant) * d2;
    if (any(lessThan(q, vec3(0.0))) || any(greaterThan(q, hi))) return vec3(0.0);
    float f;
    TRILINEAR(density, q, f);
    if (rand() * majorant >= u.sky.w * f) continue;
    const float pa = uniformStart ? 1.0 : phase4pi(dot(from, w2)), pb = phase4pi(dot(w2, u.sun.xyz));
    float tau;
    TRILINEAR(sunDepth, q, tau);
    return weight * u.albedo.rgb * u.sunTerm.rgb * (pa * pb / max(pa + pb, 1e-30) * exp(-tau));
  }
  return vec3(0.0);
}

void finishTarget(uint t) {
  vec3 sum = vec3(0.0);
  for (uint s = 0u; s < pc.slots; ++s) sum += sums[t * pc.slots + s].rgb;
  vec3 j = sum / float(u.counts.x);
  if (pc.limit > 0.0 && any(greaterThan(j, vec3(pc.limit)))) {
    j = min(j, vec3(pc.limit));
    counters[t * pc.slots].z = 1u;
  }
  walkSource[targets[t].x] = vec4(j, 0.0);
}

void main() {
  const uint invocation = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * 64u;
  if (pc.finish != 0u) {
    if (invocation < uint(u.dims.w)) finishTarget(invocation);
    return;
  }
  const uint t = invocation / pc.slots, slot = invocation % pc.slots;
  if (t >= uint(u.dims.w)) return;
  const uvec2 target = targets[t];
  const uint nx = uint(u.dims.x), nxy = nx * uint(u.dims.y);
  const vec3 start = vec3(float(target.y % nx), float((target.y % nxy) / nx), float(target.y / nxy));
  const vec3 hi = vec3(u.dims.xyz - 1);
  const mat3 latticeFromWorld = mat3(u.latticeFromWorld);
  const vec3 sunDir = u.sun.xyz;
  const float majorant = u.sunTerm.w;
  // Towards the eye: v from the eye to the point (an eye on the point itself: the mean, as without).
  const vec3 toPoint = mat3(u.worldFromLattice) * (start - u.eye.xyz);
  const bool towardsEye = u.eye.w > 0.5 && length(toPoint) > 1e-6;
  const vec3 v = towardsEye ? normalize(toPoint) : vec3(0.0, 1.0, 0.0);
  const int paths = u.counts.x, strataU = u.counts.y, strataV = u.counts.z, strata = strataU * strataV;
  const bool sunLobe = u.limits.z != 0;
  vec3 acc = vec3(0.0);
  uint collisions = 0u, truncated = 0u;
  for (uint path = pc.firstPath + slot; path < pc.firstPath + pc.pathCount; path += pc.slots) {
    rngKey = uvec4(target.y, path, 0u, uint(u.limits.y));
    rngLeft = 0u;
    // The first direction stratified: the paths' (u1, u2) on a strataU x strataV grid, jittered.
    const int ip = int(path);
    const float j1 = rand(), j2 = rand();
    const float u1 = ip < strata ? (float(ip % strataU) + j1) / float(strataU) : j1;
    const float u2 = ip < strata ? (float(ip / strataU) + j2) / float(strataV) : j2;
    const float cz = 1.0 - 2.0 * u1, phi = 2.0 * kPi * u2;
    const float sz = sqrt(max(0.0, 1.0 - cz * cz));
    vec3 w = vec3(sz * cos(phi), cz, sz * sin(phi));
    if (towardsEye) w = samplePhase(v, u1, u2, rand());
    vec3 p = start, weight = vec3(1.0);
    float pa = towardsEye ? phase4pi(dot(v, w)) : 1.0;  // 4 pi x the pdf of w under the phase's strategy
    // Whether the last scatter event drew the sun lobe's sample too (not where the sun is all but gone).
    float tauHere;
    TRILINEAR(sunDepth, start, tauHere);
    bool lobe = sunLobe && tauHere < kLobeMaxSunDepth;
    if (lobe) acc += sunwardSample(start, weight, v, !towardsEye);
    vec3 d = latticeFromWorld * w;  // lattice units per metre
    int hits = 0;
    for (int steps = 0;; ++steps) {
      if (steps >= u.limits.x) {  // a thin path through a box with a far denser core: given up
        ++truncated;
        break;
      }
      p += (-log(1.0 - rand()) / majorant) * d;
      if (any(lessThan(p, vec3(0.0))) || any(greaterThan(p, hi))) {
        if (hits > 0 && w.y > 0.0) acc += weight * u.sky.rgb;  // out of the box: the field is 0 beyond it
        break;
      }
      float f;
      TRILINEAR(density, p, f);
      if (rand() * majorant >= u.sky.w * f) continue;  // a null collision (rho = k f)
      ++hits;
      weight *= u.albedo.rgb;
      if (u.sun.w > 0.5) {
        float tau;
        TRILINEAR(sunDepth, p, tau);
        const float pb = phase4pi(dot(w, sunDir));
        acc += weight * u.sunTerm.rgb * ((lobe ? pa * pb / max(pa + pb, 1e-30) : pb) * exp(-tau));
      }
      if (hits >= u.counts.w) break;
      if (max(weight.x, max(weight.y, weight.z)) < 1e-3) {
        if (rand() >= 0.1) break;
        weight *= 10.0;
      }
      const vec3 from = w;
      TRILINEAR(sunDepth, p, tauHere);
      lobe = sunLobe && tauHere < kLobeMaxSunDepth;
      if (lobe) acc += sunwardSample(p, weight, from, false);
      const float r1 = rand(), r2 = rand(), r3 = rand();
      w = samplePhase(from, r1, r2, r3);
      pa = phase4pi(dot(from, w));
      d = latticeFromWorld * w;
    }
    collisions += uint(hits);
  }
  const uint at = t * pc.slots + slot;
  sums[at] += vec4(acc, 0.0);
  counters[at].xy += uvec2(collisions, truncated);
}
