// A volume's primitives as one source kind lays them out (NEBEL_TET_SOURCE, glsl/shared.h
// NEBEL_SOURCE_*; define it before including, the default is the lattice): that source's buffers and
// loadTet, the one place that reads them. Each source is its own shader variant (glsl/CMakeLists.txt),
// so no pass branches on the layout at run time.
#ifndef NEBEL_VOLUME_SOURCE_GLSL
#define NEBEL_VOLUME_SOURCE_GLSL

#ifndef NEBEL_TET_SOURCE
#define NEBEL_TET_SOURCE NEBEL_SOURCE_LATTICE
#endif

#if NEBEL_TET_SOURCE == NEBEL_SOURCE_LATTICE
layout(std430, set = 0, binding = NEBEL_VOL_VERTICES) readonly buffer Vertices { VolumeVertex vertices[]; };
layout(std430, set = 0, binding = NEBEL_VOL_PRIMS) readonly buffer Cells { uint cells[]; };
#elif NEBEL_TET_SOURCE == NEBEL_SOURCE_LOD
layout(std430, set = 0, binding = NEBEL_VOL_PRIMS) readonly buffer LodTets { uint lodTets[]; };
#elif NEBEL_TET_SOURCE == NEBEL_SOURCE_EXPLICIT
layout(std430, set = 0, binding = NEBEL_VOL_PRIMS) readonly buffer ExplicitTets { uint explicitTets[]; };
#else  // bricks: NEBEL_BRICK_STRIDE uints a brick; their cells' values in the grid image
layout(std430, set = 0, binding = NEBEL_VOL_PRIMS) readonly buffer Bricks { uint bricks[]; };
#endif

#if NEBEL_TET_SOURCE != NEBEL_SOURCE_BRICKS

// Tet `tet` of this source: its vertices (camera-relative), their values, a unique key per vertex (its
// mesh index, its packed lattice point, or the caller's key: the same vertex in two tets has the same
// key, so shared faces compute their planes alike) and their indices into the radiance buffer (mesh
// vertices; with LOD lattice points, x fastest, clamped to the grid; explicit tets are never lit).
void loadTet(uint tet, out vec3 v[4], out vec4 sv, out uint key[4], out uvec4 index) {
#if NEBEL_TET_SOURCE == NEBEL_SOURCE_LATTICE
  uint cell = tet / 6u, p = tet % 6u;
  vec3 origin = volume.relFromLattice[3].xyz;
  for (uint j = 0u; j < 4u; ++j) {
    index[j] = cells[cell * NEBEL_CELL_STRIDE + kKuhnCorners[4u * p + j]];
    key[j] = index[j];
    vec4 pv = vertices[index[j]].positionValue;
    v[j] = pv.xyz + origin;
    sv[j] = pv.w;
  }
#elif NEBEL_TET_SOURCE == NEBEL_SOURCE_LOD
  ivec3 hi = volume.vertexDims.xyz - 1;
  for (uint j = 0u; j < 4u; ++j) {
    key[j] = lodTets[tet * NEBEL_LOD_STRIDE + j];
    ivec3 c = unpackCell(key[j]);
    v[j] = (volume.relFromLattice * vec4(vec3(c), 1.0)).xyz;
    sv[j] = uintBitsToFloat(lodTets[tet * NEBEL_LOD_STRIDE + 4u + j]);
    c = min(c, hi);
    index[j] = uint(c.x + volume.vertexDims.x * (c.y + volume.vertexDims.y * c.z));
  }
#else
  for (uint j = 0u; j < 4u; ++j) {
    uint at = tet * NEBEL_EXPLICIT_STRIDE + 4u * j;
    v[j] = vec3(uintBitsToFloat(explicitTets[at]), uintBitsToFloat(explicitTets[at + 1u]),
                uintBitsToFloat(explicitTets[at + 2u]));
    sv[j] = uintBitsToFloat(explicitTets[at + 3u]);
    key[j] = explicitTets[tet * NEBEL_EXPLICIT_STRIDE + 16u + j];
    index[j] = 0u;
  }
#endif
}
#endif  // a tet source

#endif
