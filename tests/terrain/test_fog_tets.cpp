// Preintegrated fog's tets (src/terrain/fog_tets.h) on a procedural terrain with valley fog: the 3 tets
// of each prism fill it exactly, neighbouring prisms' tets share whole faces, and the list is in
// visibility order (every pixel ray meets its tets farthest first), for eyes above and inside the fog.
// The image cannot show the order: over-compositing one homogeneous medium is commutative, so this is
// its only test.
#include "terrain/fog_tets.h"
#include "terrain/heightmap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <ostream>
#include <string>
#include <random>

using namespace nebel;

namespace {

// Signed volume x 6 of tet (a, b, c, d).
double volume6(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c, const glm::dvec3& d) {
  return glm::dot(glm::cross(b - a, c - a), d - a);
}

// The ray t dir (t >= 0) through the tet: entry and exit t, or false.
bool rayTet(const ExplicitTet& tet, const glm::dvec3& dir, double& tIn, double& tOut) {
  glm::dvec3 v[4];
  for (int j = 0; j < 4; ++j) v[j] = glm::dvec3(tet.vertices[j]);
  tIn = 0.0;
  tOut = 1e30;
  for (int i = 0; i < 4; ++i) {
    glm::dvec3 a = v[(i + 1) & 3], b = v[(i + 2) & 3], c = v[(i + 3) & 3];
    glm::dvec3 n = glm::cross(b - a, c - a);
    if (glm::dot(n, v[i] - a) > 0.0) n = -n;  // outward
    double den = glm::dot(n, dir), num = glm::dot(n, a);  // inside: dot(n, t dir) <= dot(n, a)
    if (den > 0.0) tOut = std::min(tOut, num / den);
    else if (den < 0.0) tIn = std::max(tIn, num / den);
    else if (num < 0.0) return false;
  }
  return tOut > tIn;
}

struct Eye {
  const char* name;
  glm::dvec3 position;
  friend std::ostream& operator<<(std::ostream& os, const Eye& e) { return os << e.name; }
};

class FogTets : public ::testing::TestWithParam<Eye> {};

TEST_P(FogTets, FillThePrismsConformingAndInVisibilityOrder) {
  HeightField terrain = proceduralTerrain(3, 65);
  HeightField fogMap = proceduralFogMap(terrain, 3, 65);
  TerrainDesc td;
  td.enabled = true;
  td.sizeMetres = {1000.0, 1000.0};
  td.heightScale = 100.0;
  td.lodRes = 300.0;  // a coarse LOD: triangles of many sizes, fans and their seams
  FogDesc fd;
  fd.enabled = true;
  fd.procedural = true;
  fd.thicknessScale = 30.0;
  TerrainLod lod(terrain, &fogMap, td, &fd);
  const glm::dvec3 eye = GetParam().position;
  std::array<glm::dvec4, 6> all;
  all.fill(glm::dvec4(0.0, 0.0, 0.0, 1.0));  // no culling
  TerrainMesh mesh = lod.build(eye, all, td.lodRes);
  const double displace = 1.0;
  std::vector<ExplicitTet> tets;
  uint32_t prisms = fogTetsBackToFront(mesh, mesh.origin - eye, displace, tets);

  // 1. One prism per fogged triangle; its tets' volumes sum to area x mean thickness (exact for a
  // vertical prism with a planar top and bottom).
  double prismVolume = 0.0;
  uint32_t fogged = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* idx = &mesh.indices[3 * t];
    float f[3] = {mesh.fogThickness[idx[0]], mesh.fogThickness[idx[1]], mesh.fogThickness[idx[2]]};
    if (!(f[0] > 0.0f || f[1] > 0.0f || f[2] > 0.0f)) continue;
    ++fogged;
    glm::dvec2 a(mesh.positions[idx[0]].x, mesh.positions[idx[0]].z), b(mesh.positions[idx[1]].x, mesh.positions[idx[1]].z),
        c(mesh.positions[idx[2]].x, mesh.positions[idx[2]].z);
    double area = 0.5 * std::abs((b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x));
    prismVolume += area * (std::max(f[0], 0.0f) + std::max(f[1], 0.0f) + std::max(f[2], 0.0f)) / 3.0;
  }
  ASSERT_GT(fogged, 50u) << "fog in the valleys";
  EXPECT_EQ(prisms, fogged);
  EXPECT_LE(tets.size(), 3 * size_t(prisms));
  double tetVolume = 0.0;
  for (const ExplicitTet& t : tets) {
    double v = std::abs(volume6(glm::dvec3(t.vertices[0]), glm::dvec3(t.vertices[1]), glm::dvec3(t.vertices[2]),
                                glm::dvec3(t.vertices[3]))) / 6.0;
    EXPECT_GT(v, 0.0) << "degenerate tets are dropped";
    tetVolume += v;
  }
  // Float vertices (camera-relative, ~1e3 m): ~1e-7 relative per coordinate.
  EXPECT_NEAR(tetVolume, prismVolume, 1e-5 * prismVolume);

  // 2. Conforming: a face (by its 3 keys) belongs to at most 2 tets, and where two tets share it they
  // share its 3 vertices bitwise (the volume engine's planes then agree).
  std::map<std::array<uint32_t, 3>, std::vector<std::pair<size_t, int>>> faces;  // (tet, opposite vertex)
  for (size_t i = 0; i < tets.size(); ++i)
    for (int o = 0; o < 4; ++o) {
      std::array<uint32_t, 3> k;
      for (int j = 0, n = 0; j < 4; ++j)
        if (j != o) k[size_t(n++)] = tets[i].keys[j];
      std::sort(k.begin(), k.end());
      faces[k].emplace_back(i, o);
    }
  size_t shared = 0;
  for (const auto& [k, users] : faces) {
    ASSERT_LE(users.size(), 2u);
    shared += users.size() == 2;
  }
  EXPECT_GT(shared, tets.size() / 2) << "within prisms and across their walls";

  // 3. Visibility order, face by face: of two tets sharing a face, the one on the far side from the
  // eye (the origin) is listed first.
  size_t violations = 0, constraints = 0;
  for (const auto& [k, users] : faces) {
    if (users.size() != 2) continue;
    auto [i, oi] = users[0];
    auto [j, oj] = users[1];
    glm::dvec3 a(tets[i].vertices[(oi + 1) & 3]), b(tets[i].vertices[(oi + 2) & 3]), c(tets[i].vertices[(oi + 3) & 3]);
    glm::dvec3 n = glm::cross(b - a, c - a);
    double eyeSide = glm::dot(n, -a), iSide = glm::dot(n, glm::dvec3(tets[i].vertices[oi]) - a);
    if (std::abs(eyeSide) < 1e-9 * glm::length(n) * glm::length(a)) continue;  // the eye in the face's plane
    ++constraints;
    bool iInFront = (eyeSide > 0.0) == (iSide > 0.0);
    violations += iInFront ? (i < j) : (j < i);
  }
  EXPECT_GT(constraints, tets.size() / 2);
  EXPECT_EQ(violations, 0u);

  // 4. Visibility order along rays (also across gaps in the fog, which no face constrains): rays from
  // the eye through random points of random tets meet their tets in decreasing list order as the
  // distance grows.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.05, 1.0);
  std::uniform_int_distribution<size_t> pick(0, tets.size() - 1);
  size_t rays = 0, disorder = 0;
  for (int r = 0; r < 400; ++r) {
    const ExplicitTet& target = tets[pick(rng)];
    glm::dvec3 point(0.0);
    double wSum = 0.0;
    for (int j = 0; j < 4; ++j) {
      double w = u(rng);
      point += w * glm::dvec3(target.vertices[j]);
      wSum += w;
    }
    glm::dvec3 dir = glm::normalize(point / wSum);
    std::vector<std::pair<double, size_t>> hits;  // (mid-segment distance, list index)
    for (size_t i = 0; i < tets.size(); ++i) {
      double a, b;
      if (rayTet(tets[i], dir, a, b) && b - a > 1e-3) hits.emplace_back(0.5 * (a + b), i);
    }
    if (hits.size() < 2) continue;
    ++rays;
    std::sort(hits.begin(), hits.end());
    for (size_t h = 1; h < hits.size(); ++h) disorder += hits[h].second > hits[h - 1].second;
  }
  EXPECT_GT(rays, 100u);
  EXPECT_EQ(disorder, 0u);
  std::printf("eye (%.0f, %.0f, %.0f): %u prisms, %zu tets, %zu face constraints, %zu rays through 2+ tets\n", eye.x,
              eye.y, eye.z, prisms, tets.size(), constraints, rays);
}

// Above the terrain (max 100 m) and the fog; low, among the valleys (inside the fog where there is
// fog); and beside the map.
INSTANTIATE_TEST_SUITE_P(Eyes, FogTets,
                         ::testing::Values(Eye{"Above", {120.0, 260.0, -80.0}}, Eye{"Low", {-210.0, 25.0, 140.0}},
                                           Eye{"BesideTheMap", {700.0, 120.0, 30.0}}),
                         [](const ::testing::TestParamInfo<Eye>& info) { return std::string(info.param.name); });

}  // namespace
