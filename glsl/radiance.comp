#version 450
// The `radiance` pass: cloud lighting g at every mesh vertex, the GPU twin of src/optics/lighting.cpp
// (model, units and march: src/optics/lighting.h and docs/lighting.md). One invocation per vertex.
//
// What the renderer provides (descriptor set 0):
//   binding 0  uniform LightingUniforms (std140, 224 bytes) = nebel::GpuLightingUniforms, filled by
//              nebel::packLightingUniforms(mesh, params) (src/optics/lighting.h).
//   binding 1  sampler3D density: the mesh's vertex values on its lattice bbox, extent = vertexDims,
//              texel (i, j, k) = value of the vertex at lattice (i, j, k), 0 where the mesh has no vertex
//              (nebel::denseGridOf builds exactly this array, x fastest). Format R32_SFLOAT (R16_SFLOAT
//              works too), one mip level, sampler: LINEAR min/mag filter, CLAMP_TO_EDGE, normalized
//              coordinates (the shader samples (p + 0.5) / dims and never leaves [0, dims - 1]).
//   binding 2  readonly storage buffer of gpu::VolumeVertex (glsl/shared.h), the renderer's vertex
//              buffer as it is: xyz = world position minus the lattice origin, w = value. The shader
//              recovers the integer lattice coordinate as round(latticeFromRel x xyz).
//   binding 3  writeonly storage buffer vec4 per vertex: rgb = g, a = transmittance to the sun.
//   binding 4  readonly storage buffer, 1 + escapeV.w floats per vertex, read when coarse.w = 1
//              (optics/lighting.h depthsOutside, computed on the CPU): the optical depth between the
//              vertex and the sun outside the cloud's own lattice (sunDepthOutside: the other volumes'
//              shadow maps, 1e30 in the terrain's shadow), added to the march's tau_s in the sun's
//              terms (and in a); then, where escapeV.w = K, the other volumes' depth along each sky
//              direction (params.skyShadows), added to that direction's tau_i.
//   binding 5  readonly storage buffer vec4 per vertex, read when walks.x = 1 (the accurate setting,
//              optics/walks.h: glsl/walks.comp or the CPU): rgb = the walks' multiply scattered J_ms, added to
//              g (the octaves are then off: counts.x = 1).
// Dispatch: (ceil(vertexCount / 64), 1, 1) groups; above 65535 groups use (65535, ceil(groups / 65535), 1):
// the vertex index is x + y x (groups in x) x 64. Then a compute->vertex/fragment (or compute->compute)
// barrier before the volume passes read binding 3.
// Differences from the CPU twin: optical depth accumulated in float (the CPU sums in double), the
// texture unit's trilinear weights (8 fractional bits on many GPUs and on lavapipe) instead of float
// weights; the expected difference is ~1e-3 relative in g.

layout(local_size_x = 64) in;

layout(std140, set = 0, binding = 0) uniform LightingUniforms {
  mat4 latticeFromRel;  // linear part used
  vec4 sunDirection;    // xyz world unit towards the sun; w = extinctionPerDensity
  vec4 sunRadiance;     // rgb = E / (4 pi); w = stepVoxels
  vec4 ambient;         // rgb = ambient / 2; w = octave extinction a
  vec4 albedo;          // rgb; w = octave contribution b
  ivec4 vertexDims;     // xyz; w = vertex count
  ivec4 counts;         // x = octaves N, y = sky directions K, z = marchSteps, w = escape ring R
  vec4 coarse;          // x = sky-ray step, y = escape-ray depth cap, z = escape-ray step, w = 1: binding 4
  vec4 escapeU;         // xyz = u: the escape ring is cos(2 pi j/R) u + sin(2 pi j/R) v; w = the octaves'
                        // depth scale s (lighting.h octaveDepthScale: 1 for the isotropic phase)
  vec4 escapeV;         // xyz = v ((u, v, sun) orthonormal); w = sky depths per vertex in binding 4 (0 or K)
  vec4 walks;           // x = 1: binding 5 holds the walks' J_ms per vertex
} u;

layout(set = 0, binding = 1) uniform sampler3D density;

struct VolumeVertex {
  vec4 positionValue;
};
layout(std430, set = 0, binding = 2) readonly buffer Vertices { VolumeVertex vertices[]; };
layout(std430, set = 0, binding = 3) writeonly buffer Radiance { vec4 radiance[]; };
layout(std430, set = 0, binding = 4) readonly buffer Outside { float depthOutside[]; };
layout(std430, set = 0, binding = 5) readonly buffer Walks { vec4 walkSource[]; };

const float kMaxDepth = 120.0;  // lighting.h kLightingMaxDepth

// Optical depth from lattice point p along the world unit direction dirWorld, clipped to [0, dims - 1].
float march(vec3 p, vec3 dirWorld, float stepVoxels, float maxDepth) {
  vec3 d = mat3(u.latticeFromRel) * dirWorld;  // lattice units per metre
  vec3 hi = vec3(u.vertexDims.xyz - 1);
  float tExit = 3.0e38;
  const float dmax = max(abs(d.x), max(abs(d.y), abs(d.z)));
  for (int a = 0; a < 3; ++a) {
    const float da = abs(d[a]) > 1e-5 * dmax ? d[a] : 0.0;  // lighting.cpp: all but parallel: no clip
    if (da > 0.0) tExit = min(tExit, (hi[a] - p[a]) / da);
    else if (da < 0.0) tExit = min(tExit, -p[a] / da);
  }
  if (!(dmax > 0.0) || !(tExit > 0.0) || tExit >= 3.0e38) return 0.0;
  float dt = max(stepVoxels, 1e-3) / dmax;
  int full = min(u.counts.z, int(floor(tExit / dt)));
  vec3 invDims = 1.0 / vec3(u.vertexDims.xyz);
  vec3 s = dt * d;
  vec3 q = p + 0.5;  // texel centres at integer lattice coordinates
  float scale = u.sunDirection.w;
  float perSample = scale * dt;
  float tau = 0.0;
  int k = 0;
  for (; k < full; ++k) {
    float h = float(k) + 0.5;
    tau += perSample * textureLod(density, (q + h * s) * invDims, 0.0).r;
    if (tau > maxDepth) return tau;
  }
  if (k < u.counts.z) {  // the partial last step
    float ta = float(k) * dt;
    float len = tExit - ta;
    if (len > 1e-6 * dt) tau += scale * len * textureLod(density, (q + (ta + 0.5 * len) * d) * invDims, 0.0).r;
  }
  return tau;
}

// The octave weights (b albedo W)^n of this vertex, n = 0..N-1 (lighting.cpp VertexOctaves).
vec3 octC[16];
float octA[16];

// M(tau) = exp(-tau) + sum_{n=1}^{N-1} (b albedo W)^n exp(-a^n tau)
vec3 octaves(float tau) {
  vec3 m = vec3(exp(-tau));
  for (int n = 1; n < u.counts.x; ++n) m += octC[n] * exp(-octA[n] * tau);
  return m;
}

// 1 - exp(-tau) without cancellation for small tau (the CPU's -expm1).
float oneMinusExp(float tau) { return tau < 1e-3 ? tau * (1.0 - 0.5 * tau) : 1.0 - exp(-tau); }

void main() {
  uint v = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x;
  if (v >= uint(u.vertexDims.w)) return;
  vec3 p = round(mat3(u.latticeFromRel) * vertices[v].positionValue.xyz);

  int N = u.counts.x;
  const float s = u.escapeU.w;  // the octaves (n >= 1) and W see s tau
  float aLast = N > 1 ? pow(u.ambient.w, float(N - 1)) * s : 1.0;
  float maxDepth = min(kMaxDepth / min(s, 1.0), 13.9 / max(aLast, 1e-30));
  float step = u.sunRadiance.w, coarse = u.coarse.x;
  vec3 sun = u.sunDirection.xyz;

  float tauS = march(p, sun, step, maxDepth);

  // W = 1 - P, P = mean of exp(-tau_j) over +sun (tauS), -sun and the ring (lighting.h).
  float W = 0.0;
  if (N > 1) {
    int R = u.counts.w;
    float escStep = u.coarse.z;
    const float escMax = u.coarse.y / min(s, 1.0);
    float sumW = oneMinusExp(s * tauS) + oneMinusExp(s * march(p, -sun, escStep, escMax));
    for (int j = 0; j < R; ++j) {
      float phi = 6.28318530717959 * float(j) / float(R);
      vec3 dir = cos(phi) * u.escapeU.xyz + sin(phi) * u.escapeV.xyz;
      sumW += oneMinusExp(s * march(p, dir, escStep, escMax));
    }
    W = sumW / float(R + 2);
  }
  vec3 bAlbedoW = (u.albedo.w * W) * u.albedo.rgb;
  octC[0] = vec3(1.0);
  octA[0] = 1.0;
  for (int n = 1; n < N; ++n) {
    octC[n] = octC[n - 1] * bAlbedoW;
    octA[n] = octA[n - 1] * u.ambient.w;
  }
  for (int n = 1; n < N; ++n) octA[n] *= s;

  const uint stride = 1u + uint(u.escapeV.w), at = v * stride;  // binding 4: the sun's depth, then the sky's
  const float tauSun = tauS + (u.coarse.w != 0.0 ? depthOutside[at] : 0.0);  // the terrain, the other volumes
  vec3 g = vec3(0.0);
  if (any(notEqual(u.sunRadiance.rgb, vec3(0.0)))) g += u.sunRadiance.rgb * octaves(tauSun);
  if (any(notEqual(u.ambient.rgb, vec3(0.0)))) {
    int K = u.counts.y;
    vec3 m = vec3(0.0);
    if (K <= 0) {
      m = octaves(0.0);
    } else {
      const float golden = 3.14159265358979 * (3.0 - sqrt(5.0));
      for (int i = 0; i < K; ++i) {
        float c = 1.0 - (float(i) + 0.5) / float(K);
        float sn = sqrt(max(0.0, 1.0 - c * c));
        float phi = float(i) * golden;
        const float tau = march(p, vec3(sn * cos(phi), c, sn * sin(phi)), coarse, maxDepth);
        m += octaves(stride > 1u ? tau + depthOutside[at + 1u + uint(i)] : tau);  // the other volumes
      }
      m /= float(K);
    }
    g += u.ambient.rgb * m;
  }
  if (u.walks.x != 0.0) g += walkSource[v].rgb;
  radiance[v] = vec4(g, exp(-tauSun));
}
