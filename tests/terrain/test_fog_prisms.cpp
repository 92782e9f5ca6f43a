// The PCP forms' fog geometry (src/terrain/fog_prisms.h) on a hand-made square and on LOD meshes: one
// prism per fogged triangle and none for the others, faces outward, planes bounding the prism, summed
// volumes against the closed form (thickness x area), the walls two prisms share cancelling, and the
// boundary surface of pcp closed and enclosing the prisms' volume.
#include "terrain/fog_prisms.h"
#include "terrain/heightmap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

using namespace nebel;

namespace {

// Signed volume x 6 of tet (origin, a, b, c): summed over a closed surface's outward triangles, 6 x the
// enclosed volume (divergence theorem).
double volume6(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) { return glm::dot(a, glm::cross(b, c)); }

double enclosedVolume(std::span<const glm::vec4> triangles) {
  double v = 0.0;
  for (size_t i = 0; i + 2 < triangles.size(); i += 3)
    v += volume6(glm::dvec3(triangles[i]), glm::dvec3(triangles[i + 1]), glm::dvec3(triangles[i + 2]));
  return v / 6.0;
}

// Vertical prisms with planar tops and bottoms: the closed form of their volume, plan area x mean
// thickness, over the fogged triangles. Also counts them.
double prismVolumeClosedForm(const TerrainMesh& mesh, uint32_t* fogged = nullptr) {
  double v = 0.0;
  uint32_t n = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    if (!foggedTriangle(mesh, t)) continue;
    ++n;
    const uint32_t* idx = &mesh.indices[3 * t];
    glm::dvec3 a(mesh.positions[idx[0]]), b(mesh.positions[idx[1]]), c(mesh.positions[idx[2]]);
    double area = 0.5 * std::abs((b.x - a.x) * (c.z - a.z) - (b.z - a.z) * (c.x - a.x));
    double f = 0.0;
    for (int k = 0; k < 3; ++k) f += std::max(double(mesh.fogThickness[idx[k]]), 0.0);
    v += area * f / 3.0;
  }
  if (fogged) *fogged = n;
  return v;
}

// A 10 m x 10 m square on a slope (two triangles, CCW from above), fog thickness per corner.
TerrainMesh square(std::array<float, 4> thickness) {
  TerrainMesh m;
  m.positions = {{0, 0, 0}, {0, 1, 10}, {10, 3, 10}, {10, 2, 0}};
  m.fogThickness.assign(thickness.begin(), thickness.end());
  m.uv.assign(4, glm::vec2(0.0f));
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// A LOD mesh of a procedural terrain (1 km, 100 m high) with fog `fogMap` x scale, uncut (no culling).
TerrainMesh lodMesh(const HeightField& fogMap, double thicknessScale, const glm::dvec3& eye) {
  HeightField terrain = proceduralTerrain(3, 65);
  TerrainDesc td;
  td.enabled = true;
  td.sizeMetres = {1000.0, 1000.0};
  td.heightScale = 100.0;
  td.lodRes = 300.0;  // coarse: triangles of many sizes, fans and their seams
  FogDesc fd;
  fd.enabled = true;
  fd.procedural = true;
  fd.thicknessScale = thicknessScale;
  TerrainLod lod(terrain, &fogMap, td, &fd);
  return lod.build(eye, TerrainLod::allInside(), td.lodRes);
}

HeightField valleyFog() { return proceduralFogMap(proceduralTerrain(3, 65), 3, 65); }

using Point = std::tuple<float, float, float>;
Point key(const glm::vec4& v) { return {v.x, v.y, v.z}; }

// Closed and consistently oriented: every edge of the non-degenerate triangles (vertices welded by
// exact position: the generator computes a shared corner once per mesh vertex) is used as often in
// each direction. Returns the number of edges used more than twice (where prisms pinch to thickness 0
// along an edge both share: their tops and bottoms all meet there).
size_t expectClosed(std::span<const glm::vec4> triangles) {
  std::map<std::pair<Point, Point>, int> directed;
  for (size_t i = 0; i + 2 < triangles.size(); i += 3) {
    Point p[3] = {key(triangles[i]), key(triangles[i + 1]), key(triangles[i + 2])};
    if (p[0] == p[1] || p[1] == p[2] || p[2] == p[0]) continue;  // no area: a wall with fog at one end only
    for (int k = 0; k < 3; ++k) ++directed[{p[k], p[(k + 1) % 3]}];
  }
  size_t open = 0, pinched = 0;
  for (const auto& [edge, n] : directed) {
    auto back = directed.find({edge.second, edge.first});
    int m = back == directed.end() ? 0 : back->second;
    open += n != m;
    pinched += n + m > 2;
  }
  EXPECT_EQ(open, 0u) << "edges not matched by the reverse edge";
  return pinched / 2;
}

}  // namespace

TEST(FogPrisms, SquareOfConstantFogHasTheClosedFormVolume) {
  const TerrainMesh m = square({2.0f, 2.0f, 2.0f, 2.0f});
  const glm::dvec3 rel(-5.0, -30.0, 4.0);  // an eye at (5, 30, -4)
  std::vector<glm::vec4> vertices(2 * kPrismVertices);
  std::vector<PrismPlanes> planes(2);
  ASSERT_EQ(writePrisms(m, rel, 0.5, vertices, planes), 2u);
  // Exact small floats: the volumes are exact to rounding in double (1e-12 relative).
  EXPECT_NEAR(enclosedVolume(std::span(vertices).first(kPrismVertices)), 100.0, 1e-10);  // 50 m2 x 2 m
  EXPECT_NEAR(enclosedVolume(vertices), 200.0, 1e-10);
  // The columns' thickness in w; the bottom at base + 0.5 m (camera-relative), the top 2 m above it.
  for (const glm::vec4& v : vertices) {
    EXPECT_EQ(v.w, 2.0f);
    const double baseY = -30.0 + 0.5 + (v.x + 5.0) * 0.2 + (v.z - 4.0) * 0.1;  // the slope through the corners
    const double above = v.y - baseY;
    EXPECT_TRUE(std::abs(above) < 1e-5 || std::abs(above - 2.0) < 1e-5) << v.y << " over " << baseY;
  }

  std::vector<glm::vec4> surface;
  std::vector<uint64_t> scratch;
  ASSERT_EQ(appendBoundarySurface(m, rel, 0.5, surface, scratch), 2u);
  // 2 tops, 2 bottoms, 4 border walls of 2 triangles; none over the shared diagonal.
  EXPECT_EQ(surface.size(), 3u * (4 + 8));
  EXPECT_EQ(expectClosed(surface), 0u);
  EXPECT_NEAR(enclosedVolume(surface), 200.0, 1e-10);
  for (const glm::vec4& v : surface) EXPECT_EQ(v.w, 0.0f);
}

TEST(FogPrisms, UnfoggedTrianglesGiveNothing) {
  std::vector<glm::vec4> surface;
  std::vector<uint64_t> scratch;
  // No fog (0 and below): no prism, no surface; empty spans are enough.
  const TerrainMesh none = square({0.0f, -1.0f, 0.0f, 0.0f});
  EXPECT_EQ(writePrisms(none, glm::dvec3(0.0), 0.0, {}, {}), 0u);
  EXPECT_EQ(appendBoundarySurface(none, glm::dvec3(0.0), 0.0, surface, scratch), 0u);
  EXPECT_TRUE(surface.empty());
  // Fog at corner 1 only: only triangle (0 1 2) has a prism; its volume is 50 m2 x 3 m / 3.
  const TerrainMesh one = square({0.0f, 3.0f, 0.0f, 0.0f});
  std::vector<glm::vec4> vertices(kPrismVertices);
  std::vector<PrismPlanes> planes(1);
  ASSERT_EQ(writePrisms(one, glm::dvec3(0.0), 0.0, vertices, planes), 1u);
  EXPECT_NEAR(enclosedVolume(vertices), 50.0, 1e-10);
  ASSERT_EQ(appendBoundarySurface(one, glm::dvec3(0.0), 0.0, surface, scratch), 1u);
  // Its top and bottom, and its walls over (0 1) and (1 2) as one triangle and a degenerate one each;
  // none over (2 0), without fog at either end.
  EXPECT_EQ(surface.size(), 3u * (2 + 4));
  EXPECT_EQ(expectClosed(surface), 0u);
  EXPECT_NEAR(enclosedVolume(surface), 50.0, 1e-10);
}

TEST(FogPrisms, ConstantFogOverALodMeshHasTheClosedFormVolume) {
  HeightField constant;
  constant.width = constant.height = 65;
  constant.values.assign(65 * 65, 1.0f);
  const glm::dvec3 eye(120.0, 260.0, -80.0);
  const TerrainMesh mesh = lodMesh(constant, 5.0, eye);
  std::vector<glm::vec4> vertices(mesh.triangleCount() * kPrismVertices);
  std::vector<PrismPlanes> planes(mesh.triangleCount());
  EXPECT_EQ(writePrisms(mesh, mesh.origin - eye, 1.0, vertices, planes), mesh.triangleCount()) << "all fogged";
  vertices.resize(mesh.triangleCount() * kPrismVertices);
  // 5 m over the whole 1 km x 1 km map. Float vertices ~1e3 m from the eye: ~1e-7 relative per
  // coordinate, summed over ~1e3 prisms: 1e-5 relative.
  EXPECT_NEAR(enclosedVolume(vertices), 5.0 * 1000.0 * 1000.0, 1e-5 * 5e6);
  std::vector<glm::vec4> surface;
  std::vector<uint64_t> scratch;
  EXPECT_EQ(appendBoundarySurface(mesh, mesh.origin - eye, 1.0, surface, scratch), mesh.triangleCount());
  EXPECT_EQ(expectClosed(surface), 0u);
  EXPECT_NEAR(enclosedVolume(surface), 5e6, 1e-5 * 5e6);
}

struct Eye {
  const char* name;
  glm::dvec3 position;
  friend std::ostream& operator<<(std::ostream& os, const Eye& e) { return os << e.name; }
};

class FogPrismsOnValleyFog : public ::testing::TestWithParam<Eye> {};

TEST_P(FogPrismsOnValleyFog, PrismsAreOutwardConvexAndTheirSharedWallsCancel) {
  const glm::dvec3 eye = GetParam().position;
  const TerrainMesh mesh = lodMesh(valleyFog(), 30.0, eye);
  const glm::dvec3 rel = mesh.origin - eye;
  uint32_t fogged = 0;
  const double closedForm = prismVolumeClosedForm(mesh, &fogged);
  ASSERT_GT(fogged, 50u) << "fog in the valleys";
  ASSERT_LT(fogged, mesh.triangleCount()) << "and none on the ridges";
  std::vector<glm::vec4> vertices(mesh.triangleCount() * kPrismVertices);
  std::vector<PrismPlanes> planes(mesh.triangleCount());
  ASSERT_EQ(writePrisms(mesh, rel, 1.0, vertices, planes), fogged);
  vertices.resize(size_t(fogged) * kPrismVertices);
  EXPECT_NEAR(enclosedVolume(vertices), closedForm, 1e-5 * closedForm);  // as for constant fog

  // Per prism: its faces face away from its centre (within 1e-2 m3: float corners ~1e3 m from the eye
  // move a sliver face's normal by ~1e-3 m2; a face turned inward gives -area x distance, ~-1e2), its
  // corners lie inside its 5 unit-normal planes (1 mm: float planes ~1e3 m from the eye).
  // Its walls, by the mesh edge under them: (edge key) -> (vector area, corners) per prism.
  std::map<uint64_t, std::vector<std::pair<glm::dvec3, std::set<Point>>>> walls;
  uint32_t p = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    if (!foggedTriangle(mesh, t)) continue;
    const glm::vec4* v = &vertices[size_t(p) * kPrismVertices];
    glm::dvec3 centre(0.0);
    for (uint32_t i = 0; i < kPrismVertices; ++i) centre += glm::dvec3(v[i]) / double(kPrismVertices);
    for (int f = 0; f < 8; ++f) {
      glm::dvec3 a(v[3 * f]), b(v[3 * f + 1]), c(v[3 * f + 2]);
      EXPECT_GE(glm::dot(glm::cross(b - a, c - a), (a + b + c) / 3.0 - centre), -1e-2) << "prism " << p << " face " << f;
    }
    for (uint32_t i = 0; i < kPrismVertices; ++i)
      for (const glm::vec4& pl : planes[p].planes) EXPECT_LE(glm::dot(glm::vec3(pl), glm::vec3(v[i])) + pl.w, 1e-3f);
    for (const glm::vec4& pl : planes[p].planes) {
      const double len = glm::length(glm::dvec3(pl));
      if (len == 0.0) continue;  // a degenerate face: no plane
      EXPECT_NEAR(len, 1.0, 1e-6);
    }
    const uint32_t* idx = &mesh.indices[3 * t];
    for (int k = 0; k < 3; ++k) {  // faces 2 + 2k, 3 + 2k: the wall over corners (k, k + 1)
      glm::dvec3 area(0.0);
      std::set<Point> corners;
      for (int f = 2 + 2 * k; f < 4 + 2 * k; ++f) {
        glm::dvec3 a(v[3 * f]), b(v[3 * f + 1]), c(v[3 * f + 2]);
        area += 0.5 * glm::cross(b - a, c - a);
        for (int j = 0; j < 3; ++j) corners.insert(key(v[3 * f + j]));
      }
      uint32_t i0 = idx[k], i1 = idx[(k + 1) % 3];
      walls[uint64_t(std::min(i0, i1)) << 32 | std::max(i0, i1)].emplace_back(area, corners);
    }
    ++p;
  }
  // A wall two prisms share: the same four corners bit for bit, facing opposite ways: the two cancel
  // (same float corners, so only double rounding: 1e-9 relative).
  size_t shared = 0;
  for (const auto& [edge, users] : walls) {
    ASSERT_LE(users.size(), 2u);
    if (users.size() < 2) continue;
    ++shared;
    EXPECT_EQ(users[0].second, users[1].second);
    const glm::dvec3 sum = users[0].first + users[1].first;
    EXPECT_LE(glm::length(sum), 1e-9 * glm::length(users[0].first) + 1e-9);
  }
  EXPECT_GT(shared, fogged / 2u);

  // Method pcp's surface: the tops, bottoms and the walls over the edges only one fogged triangle has
  // (2 triangles each where there is fog at an end; shared walls left out), closed, enclosing the
  // prisms' volume.
  size_t borderWalls = 0;
  for (const auto& [edge, users] : walls) {
    const float f0 = mesh.fogThickness[uint32_t(edge >> 32)], f1 = mesh.fogThickness[uint32_t(edge & 0xffffffffu)];
    borderWalls += users.size() == 1 && (f0 > 0.0f || f1 > 0.0f);
  }
  std::vector<glm::vec4> surface;
  std::vector<uint64_t> scratch;
  ASSERT_EQ(appendBoundarySurface(mesh, rel, 1.0, surface, scratch), fogged);
  EXPECT_EQ(surface.size(), 6 * size_t(fogged) + 6 * borderWalls);
  EXPECT_GT(borderWalls, 0u);
  const size_t pinched = expectClosed(surface);
  EXPECT_NEAR(enclosedVolume(surface), closedForm, 1e-5 * closedForm);
  std::printf("eye %s: %u prisms of %zu triangles, %zu shared walls, %zu border walls, %zu pinched edges\n",
              GetParam().name, fogged, mesh.triangleCount(), shared, borderWalls, pinched);
}

// Above the terrain and the fog, low inside the fog, and beside the map (the LOD refines differently).
INSTANTIATE_TEST_SUITE_P(Eyes, FogPrismsOnValleyFog,
                         ::testing::Values(Eye{"Above", {120.0, 260.0, -80.0}}, Eye{"Low", {-210.0, 25.0, 140.0}},
                                           Eye{"BesideTheMap", {700.0, 120.0, 30.0}}),
                         [](const ::testing::TestParamInfo<Eye>& info) { return std::string(info.param.name); });
