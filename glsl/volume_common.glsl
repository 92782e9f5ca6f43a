// Bindings and helpers shared by the volume passes: the mesh (vertices, cells of 8 corners + packed
// lattice coordinate) and the Kuhn tets of a cell (src/volume/kuhn.h).
#ifndef NEBEL_VOLUME_COMMON_GLSL
#define NEBEL_VOLUME_COMMON_GLSL

#define CELL_STRIDE 9u  // 8 corner vertex indices, then x | y << 11 | z << 22

// Cube-corner index of vertex j of Kuhn tet p: walk from corner 0 along axes kKuhnAxes[p][0..j-1].
const uint kKuhnCorners[24] = uint[24](0u, 1u, 3u, 7u,   // axes 0 1 2
                                       0u, 1u, 5u, 7u,   // 0 2 1
                                       0u, 2u, 3u, 7u,   // 1 0 2
                                       0u, 2u, 6u, 7u,   // 1 2 0
                                       0u, 4u, 5u, 7u,   // 2 0 1
                                       0u, 4u, 6u, 7u);  // 2 1 0
const ivec3 kKuhnAxes[6] = ivec3[6](ivec3(0, 1, 2), ivec3(0, 2, 1), ivec3(1, 0, 2), ivec3(1, 2, 0), ivec3(2, 0, 1),
                                    ivec3(2, 1, 0));

// A face plane nearer the eye than this x the distance of its points passes through the eye to float
// rounding (camera-relative positions carry ~1e-7 relative error): it is seen edge-on, and its pixel
// rays lie in it (volume_raster.glsl). A plane that misses the eye by more is crossed by the pixel rays
// near the eye, before the tet or cell.
const float kEdgeOnPlane = 1e-5;

ivec3 unpackCell(uint packed) { return ivec3(packed & 2047u, (packed >> 11) & 2047u, packed >> 22); }

// Level of detail (NEBEL_LOD): a tet of the per-frame list is 4 packed lattice points, then their 4
// values as float bits (src/render/volume_renderer.cpp selectLod).
#define LOD_STRIDE 8u
// NEBEL_EXPLICIT: a tet is 4 vec4 (camera-relative xyz, w = the scalar s), then 4 unique vertex keys
// (the same vertex in two tets has the same key: faces then compute their planes alike, volume_raster.glsl).
#define EXPLICIT_STRIDE 20u

#endif
