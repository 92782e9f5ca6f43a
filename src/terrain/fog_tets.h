// Preintegrated fog: the prisms of a fog layer's LOD mesh (one per triangle with fog at a corner, from
// base + displace to base + displace + thickness, as the PCP forms draw them) split into 3 tets each,
// in back-to-front order for the eye, as the volume engine's explicit tet list holds them (no Vulkan).
// (Segments of one homogeneous medium, radiance k (1 - T_i), composite alike in any order; the order is
// the list's contract, and what a medium varying through the prisms would need.)
#pragma once

#include "terrain/terrain_lod.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace nebel {

// One tet of the volume engine's explicit list (glsl/volume_common.glsl EXPLICIT_STRIDE): camera-relative
// vertices (w = the scalar, 1 inside the medium) and a unique key per vertex (shared vertices share it).
struct ExplicitTet {
  glm::vec4 vertices[4];
  uint32_t keys[4];
};
static_assert(sizeof(ExplicitTet) == 80, "EXPLICIT_STRIDE is 20 uints");

// The tets of the fogged triangles' prisms into `out` (cleared first), farthest first for an eye at the
// origin of the camera-relative frame: `rel` = mesh.origin - eye. Returns the number of prisms.
uint32_t fogTetsBackToFront(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, std::vector<ExplicitTet>& out);

}  // namespace nebel
