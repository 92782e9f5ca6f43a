// Helpers shared by the volume passes: the Kuhn tets of a cell (src/volume/kuhn.h) and the packed
// lattice coordinate (the layouts and binding numbers are in shared.h).
#ifndef NEBEL_VOLUME_COMMON_GLSL
#define NEBEL_VOLUME_COMMON_GLSL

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

#endif
