#version 460
// Indirect arguments from the visible-tet count: per chunk of `chunkTets` sorted tets, the classify
// dispatch (64 primitives a workgroup) and the indexed draw of its fans (12 indices a tet, 18 a cell).
#extension GL_GOOGLE_include_directive : require

layout(local_size_x = 64) in;
layout(std430, set = 0, binding = 0) readonly buffer Count { uint visibleTets; };
struct DispatchArgs { uint x, y, z, pad; };
struct DrawArgs { uint indexCount, instanceCount, firstIndex; int vertexOffset; uint firstInstance, pad0, pad1, pad2; };
layout(std430, set = 0, binding = 1) writeonly buffer Args { DispatchArgs dispatches[64]; DrawArgs draws[64]; };
layout(push_constant) uniform Push { uint chunkTets; uint chunkCount; uint indicesPerPrimitive; };

void main() {
  uint chunk = gl_GlobalInvocationID.x;
  if (chunk >= chunkCount) return;
  uint first = chunk * chunkTets;
  uint n = visibleTets > first ? min(visibleTets - first, chunkTets) : 0u;
  dispatches[chunk] = DispatchArgs((n + 63u) / 64u, 1u, 1u, 0u);
  draws[chunk] = DrawArgs(indicesPerPrimitive * n, 1u, 0u, 0, 0u, 0u, 0u, 0u);
}
