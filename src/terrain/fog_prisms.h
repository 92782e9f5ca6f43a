// The PCP forms' fog geometry on a layer's LOD mesh (no Vulkan): one convex prism per triangle with fog
// at a corner (bottom = base + displace, top = bottom + thickness; vertical walls, so its 5 faces are
// planar), and the boundary of those prisms' union. Positions are camera-relative (`rel` =
// mesh.origin - eye, in double); the renderer copies the results into its vertex buffers as they are
// (glsl/fog.vert reads both).
#pragma once

#include "glsl/shared.h"
#include "terrain/terrain_lod.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <span>
#include <vector>

namespace nebel {

// A prism's vertices: its 8 triangles (bottom, top, 2 per wall) x 3, each facing outward, w = the
// thickness of the fog column under the vertex; the shaders find the prism as gl_VertexIndex / 24.
inline constexpr uint32_t kPrismVertices = NEBEL_PRISM_VERTICES;

// A prism's bounding planes for fog_pcp.vert: bottom, top, then the walls over the triangle's edges
// (0 1), (1 2), (2 0); each (n, -n.p) with unit n outward, inside where dot(n, x) + w <= 0. A
// degenerate face's plane is (0, 0, 0, -1): everything is inside it.
using PrismPlanes = gpu::FogPrism;  // glsl/shared.h
static_assert(sizeof(PrismPlanes) == 80, "fog_pcp.vert reads 5 vec4 a prism");

// True when the triangle has fog at a corner (thickness > 0): it gets a prism; the others give nothing.
bool foggedTriangle(const TerrainMesh& mesh, size_t triangle);

// The prisms of the mesh's fogged triangles, in triangle order: prism k's vertices at
// vertices[kPrismVertices k ...], its planes at planes[k]. The spans must hold every prism (sizing
// them for mesh.triangleCount() always does). Returns the number of prisms.
uint32_t writePrisms(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, std::span<glm::vec4> vertices,
                     std::span<PrismPlanes> planes);

// Method pcp: the boundary of the union of those prisms appended to `vertices` as triangles (3 vertices
// each, w = 0), each facing outward (counter-clockwise seen from outside): every fogged triangle's top and
// bottom, and the walls over the edges no two fogged triangles share (a shared wall would be crossed
// once into each prism: it cancels). A wall over an edge with no fog at either end has no height and
// is left out; one with fog at one end is a single triangle and a degenerate one. `edgeScratch` is
// working memory (kept by the caller to save an allocation a frame). Returns the number of prisms.
uint32_t appendBoundarySurface(const TerrainMesh& mesh, const glm::dvec3& rel, double displace,
                               std::vector<glm::vec4>& vertices, std::vector<uint64_t>& edgeScratch);

}  // namespace nebel
