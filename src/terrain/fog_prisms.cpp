// PCP fog geometry. Method pcp draws only the boundary of the prisms' union: the path length in a closed
// solid is the sum over its boundary crossings of +depth (exits) and -depth (entries), so the walls two
// prisms share (which cancel) and every prism's own faces need not be drawn: 2 triangles a prism
// instead of 8 (plus the border's walls).
#include "terrain/fog_prisms.h"

#include "core/error.h"

#include <algorithm>
#include <utility>

namespace nebel {
namespace {

// Plane through p with unit normal n: (n, -n.p), inside where n.x + w <= 0.
glm::vec4 plane(const glm::dvec3& n, const glm::dvec3& p) { return glm::vec4(glm::vec3(n), float(-glm::dot(n, p))); }

}  // namespace

bool foggedTriangle(const TerrainMesh& mesh, size_t triangle) {
  const uint32_t* idx = &mesh.indices[3 * triangle];
  return mesh.fogThickness[idx[0]] > 0.0f || mesh.fogThickness[idx[1]] > 0.0f || mesh.fogThickness[idx[2]] > 0.0f;
}

uint32_t writePrisms(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, std::span<glm::vec4> vertices,
                     std::span<PrismPlanes> planes) {
  const glm::dvec3 up(0.0, 1.0, 0.0);
  uint32_t count = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    uint32_t idx[3] = {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
    float f[3] = {mesh.fogThickness[idx[0]], mesh.fogThickness[idx[1]], mesh.fogThickness[idx[2]]};
    if (!(f[0] > 0.0f || f[1] > 0.0f || f[2] > 0.0f)) continue;
    NEBEL_CHECK(count < planes.size() && (size_t(count) + 1) * kPrismVertices <= vertices.size(),
                "prism {}: spans of {} planes and {} vertices", count, planes.size(), vertices.size());
    glm::dvec3 lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = glm::dvec3(mesh.positions[idx[k]]) + rel + up * displace;
      hi[k] = lo[k] + up * double(std::max(f[k], 0.0f));
    }
    glm::dvec3 centre = (lo[0] + lo[1] + lo[2] + hi[0] + hi[1] + hi[2]) / 6.0;
    // Faces as (a, b, c) triangles; each oriented so its normal points away from the centre.
    const glm::dvec3* faces[8][3] = {{&lo[0], &lo[1], &lo[2]}, {&hi[0], &hi[1], &hi[2]},
                                     {&lo[0], &lo[1], &hi[1]}, {&lo[0], &hi[1], &hi[0]},
                                     {&lo[1], &lo[2], &hi[2]}, {&lo[1], &hi[2], &hi[1]},
                                     {&lo[2], &lo[0], &hi[0]}, {&lo[2], &hi[0], &hi[2]}};
    glm::vec4* v = vertices.data() + size_t(count) * kPrismVertices;
    for (int fi = 0; fi < 8; ++fi) {
      glm::dvec3 a = *faces[fi][0], b = *faces[fi][1], c = *faces[fi][2];
      glm::dvec3 n = glm::cross(b - a, c - a);
      if (glm::dot(n, (a + b + c) / 3.0 - centre) < 0.0) std::swap(b, c);
      // w: the fog column's thickness under the vertex (lo[k] and hi[k] share column k).
      auto column = [&](const glm::dvec3& p) {
        for (int k = 0; k < 3; ++k)
          if (p == lo[k] || p == hi[k]) return std::max(f[k], 0.0f);
        return 0.0f;
      };
      v[fi * 3 + 0] = glm::vec4(glm::vec3(a), column(a));
      v[fi * 3 + 1] = glm::vec4(glm::vec3(b), column(b));
      v[fi * 3 + 2] = glm::vec4(glm::vec3(c), column(c));
    }
    // Planes: bottom (outward down), top (outward up), three vertical sides (outward horizontally).
    PrismPlanes& P = planes[count];
    glm::dvec3 nb = glm::cross(lo[1] - lo[0], lo[2] - lo[0]);
    if (nb.y > 0) nb = -nb;
    glm::dvec3 nt = glm::cross(hi[1] - hi[0], hi[2] - hi[0]);
    if (nt.y < 0) nt = -nt;
    P.planes[0] = glm::length(nb) > 0 ? plane(glm::normalize(nb), lo[0]) : glm::vec4(0, 0, 0, -1);
    P.planes[1] = glm::length(nt) > 0 ? plane(glm::normalize(nt), hi[0]) : glm::vec4(0, 0, 0, -1);
    for (int k = 0; k < 3; ++k) {
      glm::dvec3 e = lo[(k + 1) % 3] - lo[k];
      glm::dvec3 n = glm::cross(e, up);
      glm::dvec3 inward = lo[(k + 2) % 3] - lo[k];
      if (glm::dot(n, inward) > 0) n = -n;
      P.planes[2 + k] = glm::length(n) > 0 ? plane(glm::normalize(n), lo[k]) : glm::vec4(0, 0, 0, -1);
    }
    ++count;
  }
  return count;
}

uint32_t appendBoundarySurface(const TerrainMesh& mesh, const glm::dvec3& rel, double displace,
                               std::vector<glm::vec4>& vertices, std::vector<uint64_t>& edgeScratch) {
  const glm::dvec3 up(0.0, 1.0, 0.0);
  auto edgeKey = [](uint32_t a, uint32_t b) { return uint64_t(std::min(a, b)) << 32 | std::max(a, b); };
  // The fogged triangles' edges: one that occurs once bounds the union (the mesh is conforming: fans
  // without T-junctions). One shared with an unfogged triangle has thickness 0 at both ends: no wall.
  edgeScratch.clear();
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    if (!foggedTriangle(mesh, t)) continue;
    const uint32_t* idx = &mesh.indices[3 * t];
    for (int k = 0; k < 3; ++k) edgeScratch.push_back(edgeKey(idx[k], idx[(k + 1) % 3]));
  }
  std::sort(edgeScratch.begin(), edgeScratch.end());
  auto shared = [&](uint64_t key) {
    auto r = std::equal_range(edgeScratch.begin(), edgeScratch.end(), key);
    return r.second - r.first > 1;
  };
  uint32_t count = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    if (!foggedTriangle(mesh, t)) continue;
    const uint32_t* idx = &mesh.indices[3 * t];
    glm::dvec3 lo[3], hi[3];
    float f[3];
    for (int k = 0; k < 3; ++k) {
      f[k] = std::max(mesh.fogThickness[idx[k]], 0.0f);
      lo[k] = glm::dvec3(mesh.positions[idx[k]]) + rel + up * displace;
      hi[k] = lo[k] + up * double(f[k]);
    }
    // Facing outward: cross(b - a, c - a) points up on the top, down on the bottom (the rasteriser's
    // front faces are the entries, fog_depth.frag). The triangle's plan view is not degenerate.
    const bool ccwUp = glm::cross(lo[1] - lo[0], lo[2] - lo[0]).y > 0.0;
    const int b = ccwUp ? 1 : 2, c = ccwUp ? 2 : 1;
    for (const glm::dvec3* p : {&hi[0], &hi[b], &hi[c], &lo[0], &lo[c], &lo[b]}) vertices.emplace_back(glm::vec3(*p), 0.0f);
    for (int k = 0; k < 3; ++k) {
      int i = k, j = (k + 1) % 3;
      if (f[i] == 0.0f && f[j] == 0.0f) continue;  // no height: nothing to close
      if (shared(edgeKey(idx[i], idx[j]))) continue;  // the neighbour's wall cancels it
      // Outward: n = (e x up) away from the third corner; then (lo_i, lo_j, hi_j) and (lo_i, hi_j, hi_i)
      // have normals f_j n and f_i n.
      if (glm::dot(glm::cross(lo[j] - lo[i], up), lo[3 - i - j] - lo[i]) > 0.0) std::swap(i, j);
      for (const glm::dvec3* p : {&lo[i], &lo[j], &hi[j], &lo[i], &hi[j], &hi[i]}) vertices.emplace_back(glm::vec3(*p), 0.0f);
    }
    ++count;
  }
  return count;
}

}  // namespace nebel
