#version 450
// Builds the pre-integration table (src/optics/preint.h): one invocation per texel (Sf, Sb, l) computes
// the segment integral with the same quadrature as the CPU twin (optics.glsl segmentIntegralExact) and
// stores (premultiplied radiance, optical depth). Dispatch ceil(n / 4) groups per axis.
#extension GL_GOOGLE_include_directive : require

#define NEBEL_TRANSFER_SET 0
#define NEBEL_TRANSFER_BINDING 1
#include "optics.glsl"

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;  // gpu_layout.h kPreintLocalSize

layout(set = 0, binding = 0, rgba32f) uniform writeonly image3D preintTable;

// gpu_layout.h PreintPushConstants
layout(push_constant) uniform PreintPush {
  float sMin;
  float sMax;
  float lMax;
  float lScale;
  int nSf;
  int nSb;
  int nL;
  int axis;
} pc;

void main() {
  ivec3 id = ivec3(gl_GlobalInvocationID);
  if (id.x >= pc.nSf || id.y >= pc.nSb || id.z >= pc.nL) return;
  float sf = pc.sMin + (pc.sMax - pc.sMin) * (float(id.x) / float(pc.nSf - 1));
  float sb = pc.sMin + (pc.sMax - pc.sMin) * (float(id.y) / float(pc.nSb - 1));
  float l = nebelPreintLFromU(float(id.z) / float(pc.nL - 1), pc.lMax, pc.lScale, pc.axis);
  if (id.z == 0) l = 0.0;
  imageStore(preintTable, id, segmentIntegralExact(sf, sb, l));
}
