#version 460
// Indirect arguments from the visible-primitive count: per chunk of `chunkTets` primitives in drawing
// order, the classify dispatch (NEBEL_VOLUME_LOCAL_SIZE primitives a workgroup) and the indexed draw of
// its fans (12 indices a tet, 18 a cell).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"

layout(local_size_x = NEBEL_MAX_CHUNKS) in;
layout(std430, set = 0, binding = NEBEL_VOL_COUNT) readonly buffer Count { uint visibleTets; };
layout(std430, set = 0, binding = NEBEL_VOL_ARGS) writeonly buffer Args {
  VolumeDispatchArgs dispatches[NEBEL_MAX_CHUNKS];
  VolumeDrawArgs draws[NEBEL_MAX_CHUNKS];
};
layout(push_constant) uniform Push { VolumeArgsPush push; };

void main() {
  uint chunk = gl_GlobalInvocationID.x;
  if (chunk >= push.chunkCount) return;
  uint first = chunk * push.chunkTets;
  uint n = visibleTets > first ? min(visibleTets - first, push.chunkTets) : 0u;
  uint groups = (n + uint(NEBEL_VOLUME_LOCAL_SIZE) - 1u) / uint(NEBEL_VOLUME_LOCAL_SIZE);
  dispatches[chunk] = VolumeDispatchArgs(groups, 1u, 1u, 0u);
  draws[chunk] = VolumeDrawArgs(push.indicesPerPrimitive * n, 1u, 0u, 0, 0u, 0u, 0u, 0u);
}
