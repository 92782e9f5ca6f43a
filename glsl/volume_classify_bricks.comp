#version 460
// Primitive "bricks": per brick of the CPU's back-to-front list (src/render/brick_source.h), the
// screen silhouette of its box of non-empty cells, widened by a pixel (silhouette.glsl): the fragments
// intersect the box exactly (volume_raster.glsl), so coverage only has to include every pixel whose
// ray touches it.
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#include "volume_common.glsl"

layout(local_size_x = NEBEL_VOLUME_LOCAL_SIZE) in;
layout(set = 0, binding = NEBEL_VOL_FRAME) uniform Frame { FrameUniforms frame; };
layout(set = 0, binding = NEBEL_VOL_UNIFORMS) uniform Volume { VolumeUniforms volume; };
#define NEBEL_TET_SOURCE NEBEL_SOURCE_BRICKS
#include "volume_source.glsl"
#include "silhouette.glsl"
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) readonly buffer Count { uint visibleBricks; };
layout(std430, set = 0, binding = NEBEL_VOL_FANS) writeonly buffer Fans { BrickVertex fans[]; };
layout(push_constant) uniform Push { VolumeClassifyPush push; };

void main() {
  uint local = gl_GlobalInvocationID.x;
  uint index = push.chunkFirst + local;
  if (local >= push.chunkTets || index >= visibleBricks) return;
  uvec4 brick = uvec4(bricks[index * NEBEL_BRICK_STRIDE], bricks[index * NEBEL_BRICK_STRIDE + 1u],
                      bricks[index * NEBEL_BRICK_STRIDE + 2u], bricks[index * NEBEL_BRICK_STRIDE + 3u]);
  float scale = exp2(float(brick.z));  // lattice cells a cell of the brick's level
  vec3 lo = vec3(unpackCell(brick.x)) * scale, hi = vec3(unpackCell(brick.y)) * scale;
  vec3 v[8];
  for (uint k = 0u; k < 8u; ++k) {
    vec3 c = mix(lo, hi, vec3(uvec3(k & 1u, (k >> 1) & 1u, (k >> 2) & 1u)));
    v[k] = (volume.relFromLattice * vec4(c, 1.0)).xyz;
  }
  vec2 q[8];
  float depth;
  int n = boxSilhouette(v, 1.0, q, depth);
  uint base = local * 8u;
  for (uint k = 0u; k < 8u; ++k) fans[base + k] = BrickVertex(vec4(q[k], n > 0 ? depth : 0.0, 1.0), brick);
}
