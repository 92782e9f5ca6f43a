// Preintegrated fog's tets: the plan view's back-to-front order (MPVO on the triangle adjacency), then
// each prism's 3 tets by the faces they share.
#include "terrain/fog_tets.h"

#include <algorithm>
#include <utility>

namespace nebel {

uint32_t fogTetsBackToFront(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, std::vector<ExplicitTet>& out) {
  // 1. A back-to-front order of all the mesh's triangles seen from the eye's plan position (the origin):
  // the prisms are vertical, so for two triangles sharing an edge the one beyond the edge's line from
  // the eye lies behind (Williams' MPVO on the plan view). Kahn's topological sort of that adjacency;
  // the unfogged triangles are kept so that the order crosses gaps in the fog, ties and cycles (an
  // arbitrary triangulation can have them) go to the farthest centroid first.
  const size_t nt = mesh.triangleCount();
  auto plan = [&](uint32_t v) { return glm::dvec2(double(mesh.positions[v].x) + rel.x, double(mesh.positions[v].z) + rel.z); };
  auto cross2 = [](const glm::dvec2& a, const glm::dvec2& b) { return a.x * b.y - a.y * b.x; };
  std::vector<double> far2(nt);
  for (size_t t = 0; t < nt; ++t) {
    glm::dvec2 c = (plan(mesh.indices[3 * t]) + plan(mesh.indices[3 * t + 1]) + plan(mesh.indices[3 * t + 2])) / 3.0;
    far2[t] = glm::dot(c, c);
  }
  std::vector<std::pair<uint64_t, uint32_t>> edges;  // (edge key, triangle)
  edges.reserve(3 * nt);
  for (size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k) {
      uint32_t a = mesh.indices[3 * t + k], b = mesh.indices[3 * t + (k + 1) % 3];
      edges.emplace_back(uint64_t(std::min(a, b)) << 32 | std::max(a, b), uint32_t(t));
    }
  std::sort(edges.begin(), edges.end());
  std::vector<std::vector<uint32_t>> behindOf(nt);  // behindOf[t]: the triangles drawn after t
  std::vector<uint32_t> waiting(nt, 0);             // triangles that must be drawn before t, not drawn yet
  for (size_t e = 0; e + 1 < edges.size(); ++e) {
    if (edges[e].first != edges[e + 1].first) continue;
    uint32_t t1 = edges[e].second, t2 = edges[e + 1].second;
    glm::dvec2 a = plan(uint32_t(edges[e].first >> 32)), b = plan(uint32_t(edges[e].first & 0xffffffffu));
    uint32_t c1 = 0;
    for (int k = 0; k < 3; ++k) {
      uint32_t v = mesh.indices[3 * size_t(t1) + k];
      if (plan(v) != a && plan(v) != b) c1 = v;
    }
    double eyeSide = cross2(b - a, -a), t1Side = cross2(b - a, plan(c1) - a);
    if (eyeSide == 0.0 || t1Side == 0.0) continue;  // the eye on the edge's line: no ray crosses it
    auto [back, front] = (eyeSide > 0.0) == (t1Side > 0.0) ? std::pair(t2, t1) : std::pair(t1, t2);
    behindOf[back].push_back(front);
    ++waiting[front];
  }
  auto fartherFirst = [&](uint32_t x, uint32_t y) { return far2[x] != far2[y] ? far2[x] < far2[y] : x > y; };
  std::vector<uint32_t> ready, byDistance(nt);
  for (uint32_t t = 0; t < nt; ++t) byDistance[t] = t;
  std::sort(byDistance.begin(), byDistance.end(), [&](uint32_t x, uint32_t y) { return fartherFirst(y, x); });
  for (uint32_t t = 0; t < nt; ++t)
    if (waiting[t] == 0) ready.push_back(t);
  std::make_heap(ready.begin(), ready.end(), fartherFirst);
  std::vector<char> drawn(nt, 0);
  std::vector<uint32_t> order;
  order.reserve(nt);
  size_t nextFarthest = 0;
  while (order.size() < nt) {
    uint32_t t;
    if (!ready.empty()) {
      std::pop_heap(ready.begin(), ready.end(), fartherFirst);
      t = ready.back();
      ready.pop_back();
      if (drawn[t]) continue;
    } else {  // a cycle: break it at its farthest triangle
      while (drawn[byDistance[nextFarthest]]) ++nextFarthest;
      t = byDistance[nextFarthest];
    }
    drawn[t] = 1;
    order.push_back(t);
    for (uint32_t u : behindOf[t])
      if (--waiting[u] == 0 && !drawn[u]) {
        ready.push_back(u);
        std::push_heap(ready.begin(), ready.end(), fartherFirst);
      }
  }

  // 2. Each fogged triangle's prism as 3 tets. With its corners a < b < c by vertex index, every wall
  // (i, j), i < j, is split by the diagonal lo_i-hi_j, the same in the prism on the other side: the tets
  // T1 = (a0 b0 c0 c1), T2 = (a0 b0 b1 c1), T3 = (a0 a1 b1 c1) form a chain sharing the faces
  // (a0 b0 c1) and (a0 b1 c1); each is drawn after the one behind it across those faces.
  out.clear();
  const glm::dvec3 up(0.0, 1.0, 0.0);
  uint32_t count = 0;
  for (uint32_t t : order) {
    uint32_t idx[3] = {mesh.indices[3 * size_t(t)], mesh.indices[3 * size_t(t) + 1], mesh.indices[3 * size_t(t) + 2]};
    if (!(mesh.fogThickness[idx[0]] > 0.0f || mesh.fogThickness[idx[1]] > 0.0f || mesh.fogThickness[idx[2]] > 0.0f)) continue;
    std::sort(idx, idx + 3);
    glm::vec4 p[6];  // a0 b0 c0 a1 b1 c1
    uint32_t key[6];
    for (int k = 0; k < 3; ++k) {
      glm::dvec3 lo = glm::dvec3(mesh.positions[idx[k]]) + rel + up * displace;
      glm::dvec3 hi = lo + up * double(std::max(mesh.fogThickness[idx[k]], 0.0f));
      p[k] = glm::vec4(glm::vec3(lo), 1.0f);
      p[k + 3] = glm::vec4(glm::vec3(hi), 1.0f);
      key[k] = 2 * idx[k];
      key[k + 3] = 2 * idx[k] + 1;
    }
    const int tets[3][4] = {{0, 1, 2, 5}, {0, 1, 4, 5}, {0, 3, 4, 5}};
    // The eye (the origin) on the side of face (f0 f1 f2) where vertex `other` lies.
    auto eyeWith = [&](int f0, int f1, int f2, int other) {
      glm::dvec3 a(p[f0]), n = glm::cross(glm::dvec3(p[f1]) - a, glm::dvec3(p[f2]) - a);
      return (glm::dot(n, -a) > 0.0) == (glm::dot(n, glm::dvec3(p[other]) - a) > 0.0);
    };
    // [T1 in front of T2][T3 in front of T2]: the chain's back-to-front orders (T1 and T3 share only an
    // edge: no ray goes from one to the other without T2 between them).
    static constexpr int kOrders[2][2][3] = {{{0, 2, 1}, {0, 1, 2}}, {{2, 1, 0}, {1, 0, 2}}};
    const bool t1Front = eyeWith(0, 1, 5, 2), t3Front = eyeWith(0, 4, 5, 3);
    for (int k : kOrders[t1Front][t3Front]) {
      ExplicitTet tet;
      bool degenerate = false;  // a corner without fog: lo = hi, the tet has no volume
      for (int j = 0; j < 4; ++j) {
        tet.vertices[j] = p[tets[k][j]];
        tet.keys[j] = key[tets[k][j]];
        for (int i = 0; i < j; ++i) degenerate = degenerate || tet.vertices[i] == tet.vertices[j];
      }
      if (!degenerate) out.push_back(tet);
    }
    ++count;
  }
  return count;
}

}  // namespace nebel
