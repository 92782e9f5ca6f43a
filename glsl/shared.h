// Structs shared by C++ and GLSL (std140 uniform / std430 storage layouts). C++ checks their sizes
// and offsets with static_assert in src/render/gpu_types.h. Vectors are vec4 to keep the layouts trivial.
#ifndef NEBEL_SHARED_H
#define NEBEL_SHARED_H

#ifdef __cplusplus
#include <glm/glm.hpp>
#include <cstdint>
namespace nebel::gpu {
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uvec4 = glm::uvec4;
using uint = uint32_t;
using ivec4 = glm::ivec4;
#endif

// Per-frame constants. All positions the GPU sees are camera-relative (world minus eye), so a scene far
// from the origin keeps float precision.
struct FrameUniforms {
  mat4 clipFromView;
  mat4 viewFromWorld;     // rotation only
  mat4 clipFromWorld;     // clipFromView * viewFromWorld, for camera-relative positions
  vec4 eyeWorld;          // xyz: the eye (float; procedural patterns only)
  vec4 cameraRight;       // xyz unit; w = tan(fov_y/2) * aspect
  vec4 cameraUp;          // xyz unit; w = tan(fov_y/2)
  vec4 cameraForward;     // xyz unit; w = near (planar metres)
  vec4 viewport;          // width, height, 1/width, 1/height
  vec4 depthRange;        // near, far (planar metres)
  vec4 background;        // rgb
  vec4 skyZenith;         // rgb; w = 1 when the sky gradient is on
  vec4 skyHorizon;        // rgb
  vec4 sunDirection;      // xyz unit towards the sun; w = 1 when there is a sun
  vec4 sunRadiance;       // rgb = colour x intensity
  vec4 ambient;           // rgb sky irradiance on surfaces
  vec4 ground;            // x = ground height - eye height, y = checker metres (0 = off), z = 1 when enabled
  vec4 hazeEye;           // haze (glsl/haze.glsl): rgb = extinction per metre at the eye, w = 1 / scale height (0 = off)
};

// Vertex of the opaque pass (ground plane now, terrain later): camera-relative position, normal, albedo.
struct OpaqueVertex {
  vec4 position;  // xyz camera-relative metres
  vec4 normal;    // xyz unit
  vec4 albedo;    // rgb; w = 1 to apply the ground checker pattern
};

// Per-volume constants of the volume passes (cull, classify, raster).
struct VolumeUniforms {
  mat4 relFromLattice;  // camera-relative world from lattice coordinates (affine)
  mat4 latticeFromRel;  // its inverse: camera-relative world to lattice coordinates
  vec4 eyeLattice;      // xyz: the eye in lattice coordinates; w: sort_key centroid: key steps per metre
  ivec4 vertexDims;     // xyz: lattice bbox in vertices
  uvec4 counts;         // x: cells, y: max visibility key, z: flags (kVolumeZeroIsEmpty, ...), w: method
  vec4 tableRange;      // pre-integration table: sMin, sMax, lMax, lScale (optics/preint.h)
  ivec4 tableSize;      // nSf, nSb, nL, axis
  vec4 tableLimits;     // x: max |d rho / ds| x one Sf texel's span (extinction change per texel, per metre);
                        // y: optics cloud: rho_max, the extinction the table was pre-integrated for
  vec4 cloud;           // optics cloud: rgb albedo, a = k (rho(f) = k x f per metre)
};

// A segment whose optical depth changes by more than this between neighbouring Sf (or Sb) texels
// (length x tableLimits.x) is integrated exactly instead: there trilinear filtering would blend a
// transparent and an opaque texel (rho ~1e4 per metre at the default table: 3e-2 max error with
// the table alone, 5e-4 with this fallback; ordinary clouds stay far below the limit).
#define NEBEL_TABLE_MAX_TEXEL_DEPTH 0.1
// Optics cloud: a segment whose optical depth per unit length changes by more than this along it
// (k |f_back - f_front| l) is integrated exactly instead of by the rho_max trick (tests/gpu/test_cloud.cpp
// measures the trick's error against the change).
#define NEBEL_CLOUD_MAX_DEPTH_CHANGE 0.5

// counts.z flags.
#define NEBEL_ZERO_IS_EMPTY 1u  // e(0) = rho(0) = 0: tets whose four values are 0 are skipped
#define NEBEL_CELLS 2u          // primitive "cells": one sorted primitive per lattice cell, not per tet
#define NEBEL_CLOUD 4u          // optics cloud: emission albedo x g x rho(f) from the radiance buffer
#define NEBEL_LOD 8u            // quality.lod_error > 0: tets come from the hierarchy's per-frame list
                                // (binding "cells": LOD_STRIDE uints a tet), already in drawing order
#define NEBEL_EXPLICIT 16u      // with NEBEL_LOD: the per-frame list holds explicit tets (EXPLICIT_STRIDE uints
                                // a tet: camera-relative vertices and their keys), e.g. preintegrated fog prisms

// counts.w methods.
#define NEBEL_METHOD_PREINTEGRATED 0u
#define NEBEL_METHOD_EXACT 1u
#define NEBEL_METHOD_PCP 2u

// Fan vertex mode (high bit of FanVertex.id): the fragment computes the segment exactly from the
// tet's planes (the tet crosses the near plane, or method exact).
#define NEBEL_FAN_EXACT 0x80000000u

// A mesh vertex on the GPU: xyz = world position minus the mesh origin (metres), w = scalar s.
struct VolumeVertex {
  vec4 positionValue;
};

#ifdef __cplusplus
}  // namespace nebel::gpu
#endif
#endif
