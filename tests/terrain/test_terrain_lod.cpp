// Röttger/libMini terrain LOD: Yukon counts, crack-freeness, orientation, geomorphing, culling,
// determinism, fog refinement, timing, screen-space error.
#include "core/camera.h"
#include "core/error.h"
#include "terrain/terrain_lod.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <map>
#include <utility>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

const glm::dvec3 kYukonEye(750.0, 250.0, 0.0);
const glm::dvec3 kYukonDir(-2.0, -1.0, 0.0);

std::array<glm::dvec4, 6> yukonFrustum(const glm::dvec3& eye = kYukonEye) {
  return frustumPlanes(eye, kYukonDir, glm::dvec3(0, 1, 0), 60.0, 1.0, 10.0, 10000.0);
}

TerrainDesc yukonTerrain() {
  TerrainDesc d;
  d.enabled = true;
  d.sizeMetres = {1000.0, 1000.0};
  d.heightScale = 84.15;  // 255 x 0.33
  d.lodRes = 1e4;
  d.lodMinRes = 9.0;
  return d;
}

FogDesc yukonFog() {
  FogDesc f;
  f.enabled = true;
  f.thicknessScale = 38.25;  // 255 x 0.15
  f.displaceMetres = 1.0;
  return f;
}

bool haveYukon() { return fs::exists(fs::path(NEBEL_SHARED_DATA) / "yukon" / "Yukon.map.pgm"); }
HeightField yukon(const char* name) { return readHeightMap(fs::path(NEBEL_SHARED_DATA) / "yukon" / name); }

// Every undirected edge: used by exactly two triangles in opposite directions, or once on the border.
void expectCrackFree(const TerrainMesh& m, double half) {
  std::map<std::pair<uint32_t, uint32_t>, int> directed;
  for (size_t t = 0; t < m.indices.size(); t += 3)
    for (int k = 0; k < 3; ++k) {
      uint32_t a = m.indices[t + k], b = m.indices[t + (k + 1) % 3];
      ASSERT_NE(a, b);
      int& n = directed[{a, b}];
      ++n;
      ASSERT_EQ(n, 1) << "directed edge used twice: inconsistent orientation or overlap";
    }
  auto onBorder = [&](uint32_t a, uint32_t b) {
    const glm::vec3 &p = m.positions[a], &q = m.positions[b];
    auto same = [&](float u, float v, double e) { return std::abs(u - e) < 1e-3 && std::abs(v - e) < 1e-3; };
    return same(p.x, q.x, half) || same(p.x, q.x, -half) || same(p.z, q.z, half) || same(p.z, q.z, -half);
  };
  size_t open = 0;
  for (const auto& [e, n] : directed) {
    if (directed.count({e.second, e.first})) continue;
    if (!onBorder(e.first, e.second)) ++open;
  }
  EXPECT_EQ(open, 0u) << "edges with one triangle away from the border (cracks / T-junctions)";
}

void expectCcwFromAbove(const TerrainMesh& m) {
  size_t bad = 0;
  for (size_t t = 0; t < m.indices.size(); t += 3) {
    glm::dvec3 a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]), c(m.positions[m.indices[t + 2]]);
    if (glm::cross(b - a, c - a).y <= 0) ++bad;
  }
  EXPECT_EQ(bad, 0u);
}


// The mesh's height at every point of an n x n grid over the map (NaN where no triangle covers it).
std::vector<double> surfaceOnGrid(const TerrainMesh& m, int n, double half) {
  std::vector<double> h(size_t(n) * size_t(n), std::nan(""));
  const double g = 2 * half / (n - 1);
  for (size_t t = 0; t < m.indices.size(); t += 3) {
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) p[k] = glm::dvec3(m.positions[m.indices[t + k]]);
    double area = (p[1].x - p[0].x) * (p[2].z - p[0].z) - (p[2].x - p[0].x) * (p[1].z - p[0].z);
    int c0 = int(std::ceil((std::min({p[0].x, p[1].x, p[2].x}) + half) / g - 1e-6));
    int c1 = int(std::floor((std::max({p[0].x, p[1].x, p[2].x}) + half) / g + 1e-6));
    int r0 = int(std::ceil((std::min({p[0].z, p[1].z, p[2].z}) + half) / g - 1e-6));
    int r1 = int(std::floor((std::max({p[0].z, p[1].z, p[2].z}) + half) / g + 1e-6));
    for (int r = std::max(r0, 0); r <= std::min(r1, n - 1); ++r)
      for (int c = std::max(c0, 0); c <= std::min(c1, n - 1); ++c) {
        double x = -half + c * g, z = -half + r * g;
        double l1 = ((p[1].x - x) * (p[2].z - z) - (p[2].x - x) * (p[1].z - z)) / area;
        double l2 = ((p[2].x - x) * (p[0].z - z) - (p[0].x - x) * (p[2].z - z)) / area;
        double l3 = 1 - l1 - l2;
        if (l1 < -1e-9 || l2 < -1e-9 || l3 < -1e-9) continue;
        h[size_t(r) * size_t(n) + size_t(c)] = l1 * p[0].y + l2 * p[1].y + l3 * p[2].y;
      }
  }
  return h;
}

}  // namespace

TEST(TerrainLod, YukonDemoView) {
  if (!haveYukon()) GTEST_SKIP() << "no shared Yukon data";
  HeightField map = yukon("Yukon.map.pgm"), fogMap = yukon("Yukon.fogmap.pgm");
  ASSERT_EQ(map.width, 689);
  TerrainDesc td = yukonTerrain();
  FogDesc fd = yukonFog();
  TerrainLod metric(map, &fogMap, td, &fd);
  EXPECT_EQ(metric.gridSize(), 1025);
  EXPECT_EQ(metric.fullResolutionTriangles(), 2u * 1024u * 1024u);
  TerrainLod noFog(map, nullptr, td, nullptr);
  TerrainLodOptions fine;
  fine.d2UnitMetres = 0.33;  // d2 in grey levels (0.33 m), for comparison only
  TerrainLod greyUnits(map, &fogMap, td, &fd, fine);

  auto t0 = std::chrono::steady_clock::now();
  TerrainMesh a = metric.build(kYukonEye, yukonFrustum(), 1e4);
  auto t1 = std::chrono::steady_clock::now();
  TerrainMesh c = noFog.build(kYukonEye, yukonFrustum(), 1e4);
  TerrainMesh g = greyUnits.build(kYukonEye, yukonFrustum(), 1e4);
  TerrainMesh u = metric.build(kYukonEye, TerrainLod::allInside(), 1e4);
  size_t fogTris = 0;
  for (size_t t = 0; t < a.indices.size(); t += 3)
    if (a.fogThickness[a.indices[t]] > 0 || a.fogThickness[a.indices[t + 1]] > 0 ||
        a.fogThickness[a.indices[t + 2]] > 0)
      ++fogTris;
  ScreenSpaceErrorStats es;
  screenSpaceError(a, map, td, kYukonEye, 60.0, 512, &es);
  std::printf("[ yukon ] triangles %zu (libMini 6638), of which with fog %zu (libMini 3482 prisms); "
              "without the fog map %zu; unculled %zu; d2 in 0.33 m units %zu; build %.2f ms; "
              "screen error max %.2f px mean %.3f px (max %.2f m, mean %.3f m)\n",
              a.triangleCount(), fogTris, c.triangleCount(), u.triangleCount(), g.triangleCount(),
              std::chrono::duration<double, std::milli>(t1 - t0).count(), es.maxPixels, es.meanPixels,
              es.maxMetres, es.meanMetres);
  // "of the same order as libMini's 6,638"
  EXPECT_GT(a.triangleCount(), 6638u / 4);
  EXPECT_LT(a.triangleCount(), 6638u * 4);
  EXPECT_GE(a.triangleCount(), c.triangleCount());  // the fog map only ever refines
  EXPECT_GT(fogTris, 0u);
  expectCcwFromAbove(a);
  TerrainMesh& b = a;
  expectCcwFromAbove(b);
  ASSERT_EQ(b.positions.size(), b.uv.size());
  ASSERT_EQ(b.positions.size(), b.fogThickness.size());
  for (const glm::vec2& uv : b.uv) {
    ASSERT_GE(uv.x, 0.0f);
    ASSERT_LE(uv.x, 1.0f);
    ASSERT_GE(uv.y, 0.0f);
    ASSERT_LE(uv.y, 1.0f);
  }
}

TEST(TerrainLod, CrackFreeWithoutCulling) {
  HeightField map = haveYukon() ? yukon("Yukon.map.pgm") : proceduralTerrain(5, 513);
  TerrainDesc td = yukonTerrain();
  TerrainLod lod(map, nullptr, td, nullptr);
  for (double res : {1e2, 1e4, 1e6}) {
    TerrainMesh m = lod.build(kYukonEye, TerrainLod::allInside(), res);
    SCOPED_TRACE(res);
    expectCrackFree(m, 500.0);
    expectCcwFromAbove(m);
  }
  // and from a low eye inside the map
  TerrainMesh m = lod.build(glm::dvec3(-120.0, 90.0, 40.0), TerrainLod::allInside(), 1e5);
  expectCrackFree(m, 500.0);
}

TEST(TerrainLod, CrackFreeWithFog) {
  HeightField map = proceduralTerrain(11, 257);
  HeightField fog = proceduralFogMap(map, 11, 129);
  TerrainDesc td = yukonTerrain();
  FogDesc fd = yukonFog();
  TerrainLod lod(map, &fog, td, &fd);
  TerrainMesh m = lod.build(glm::dvec3(300, 150, -200), TerrainLod::allInside(), 1e4);
  expectCrackFree(m, 500.0);
  bool anyFog = false;
  for (float f : m.fogThickness) {
    ASSERT_GE(f, 0.0f);
    ASSERT_LE(f, 38.25f + 1e-3f);
    anyFog |= f > 0;
  }
  EXPECT_TRUE(anyFog);
}

// Builds reuse the LOD's scratch grids and reset only what they touched: a build after builds from
// other eyes (a finer one, a coarser one, one with nothing in view) equals a first build from the
// same eye, vertex for vertex (a stale geomorph weight or vertex slot would change it).
TEST(TerrainLod, BuildsDoNotDependOnEarlierBuilds) {
  HeightField map = proceduralTerrain(11, 257);
  HeightField fog = proceduralFogMap(map, 11, 129);
  TerrainDesc td = yukonTerrain();
  FogDesc fd = yukonFog();
  const glm::dvec3 eye(300, 150, -200);
  TerrainLod fresh(map, &fog, td, &fd), reused(map, &fog, td, &fd);
  const TerrainMesh want = fresh.build(eye, TerrainLod::allInside(), 1e4);
  reused.build(glm::dvec3(-100, 60, 50), TerrainLod::allInside(), 1e6);
  reused.build(glm::dvec3(0, 900, 0), TerrainLod::allInside(), 1e2);
  reused.build(eye, frustumPlanes(eye, glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0), 60, 1, 1, 10), 1e4);  // looking up
  const TerrainMesh got = reused.build(eye, TerrainLod::allInside(), 1e4);
  ASSERT_GT(want.triangleCount(), 100u);
  EXPECT_EQ(got.indices, want.indices);
  EXPECT_EQ(got.positions, want.positions);
  EXPECT_EQ(got.fogThickness, want.fogThickness);
}

TEST(TerrainLod, FullResolutionIsExact) {
  HeightField map = proceduralTerrain(2, 65);
  TerrainDesc td = yukonTerrain();
  TerrainLod lod(map, nullptr, td, nullptr);
  TerrainMesh m = lod.build(glm::dvec3(0, 60, 0), TerrainLod::allInside(), 1e12);
  EXPECT_EQ(m.triangleCount(), lod.fullResolutionTriangles());
  EXPECT_EQ(m.positions.size(), 65u * 65u);
  ScreenSpaceErrorStats st;
  screenSpaceError(m, map, td, glm::dvec3(0, 60, 0), 60, 512, &st);
  EXPECT_LT(st.maxMetres, 1e-3);
  EXPECT_EQ(st.samples, 65u * 65u);
  TerrainMesh coarse = lod.build(glm::dvec3(0, 60, 0), TerrainLod::allInside(), 1.0);
  ScreenSpaceErrorStats sc;
  screenSpaceError(coarse, map, td, glm::dvec3(0, 60, 0), 60, 512, &sc);
  EXPECT_LT(coarse.triangleCount(), m.triangleCount());
  EXPECT_GT(sc.maxPixels, st.maxPixels);
  EXPECT_GT(sc.meanMetres, 0.0);
}

// buildFullResolution (the CPU reference's terrain): every grid point a vertex at its true height and
// fog, every cell's triangles, whatever the terrain. A huge res in build() gets there only where the
// terrain is rough: a planar patch (d2 = 0) stops at minres x its size from the eye, so on a flat map
// res 1e30 leaves most of it coarse (and its fog, there, geomorphed with weights below 1).
TEST(TerrainLod, FullResolutionBuildSubdividesEverything) {
  TerrainDesc td = yukonTerrain();
  FogDesc fog = yukonFog();
  HeightField rough = proceduralTerrain(2, 65), flat = rough;
  std::fill(flat.values.begin(), flat.values.end(), 0.5f);
  HeightField fogMap = rough;  // varies: its roughness refines
  for (const HeightField* map : {&rough, &flat}) {
    TerrainLod lod(*map, &fogMap, td, &fog);
    TerrainMesh m = lod.buildFullResolution();
    EXPECT_EQ(m.triangleCount(), lod.fullResolutionTriangles());
    ASSERT_EQ(m.positions.size(), 65u * 65u);
    expectCrackFree(m, 500.0);
    expectCcwFromAbove(m);
    // Each vertex at its grid point (the map is 65 x 65: the LOD grid is the map).
    size_t off = 0;
    for (size_t v = 0; v < m.positions.size(); ++v) {
      const int i = int(std::lround((double(m.positions[v].x) + 500.0) / 1000.0 * 64.0));
      const int j = int(std::lround((double(m.positions[v].z) + 500.0) / 1000.0 * 64.0));
      const size_t k = size_t(j) * 65 + size_t(i);
      off += m.positions[v].y != float(double(map->values[k]) * td.heightScale);
      off += m.fogThickness[v] != float(std::max(0.0, double(fogMap.values[k]) * fog.thicknessScale));
      off += m.uv[v] != glm::vec2(float(i / 64.0), float(j / 64.0));
    }
    EXPECT_EQ(off, 0u);
  }
  TerrainLod flatOnly(flat, nullptr, td, nullptr);
  TerrainMesh huge = flatOnly.build(glm::dvec3(0, 400, 0), TerrainLod::allInside(), 1e30);
  EXPECT_LT(huge.triangleCount(), flatOnly.fullResolutionTriangles() / 4);
  EXPECT_EQ(flatOnly.buildFullResolution().triangleCount(), flatOnly.fullResolutionTriangles());
}

TEST(TerrainLod, GeomorphingIsContinuous) {
  HeightField map = haveYukon() ? yukon("Yukon.map.pgm") : proceduralTerrain(5, 513);
  TerrainDesc td = yukonTerrain();
  TerrainLod lod(map, nullptr, td, nullptr);
  glm::dvec3 eye = kYukonEye;
  TerrainMesh a = lod.build(eye, TerrainLod::allInside(), 1e4);
  double worst = 0, worstFar = 0;
  size_t common = 0;
  for (double step : {0.01, 0.1}) {
    TerrainMesh b = lod.build(eye + glm::dvec3(-step, -0.5 * step, step), TerrainLod::allInside(), 1e4);
    std::map<std::pair<float, float>, float> hb;
    for (const glm::vec3& p : b.positions) hb[{p.x, p.z}] = p.y;
    double w = 0;
    for (const glm::vec3& p : a.positions) {
      auto it = hb.find({p.x, p.z});
      if (it == hb.end()) continue;
      ++common;
      w = std::max(w, double(std::abs(it->second - p.y)));
    }
    (step < 0.05 ? worst : worstFar) = w;
  }
  std::printf("[ geomorph ] max vertex height change: %.4f m for a 1 cm move, %.4f m for 10 cm\n", worst, worstFar);
  EXPECT_GT(common, 100u);
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(worstFar, 0.5);
  // vertices that appear or vanish when the eye moves lie on the coarse surface: the mesh's height under
  // every grid point changes little (no popping), also where the triangulation changes
  TerrainMesh b = lod.build(eye + glm::dvec3(-0.05, -0.02, 0.05), TerrainLod::allInside(), 1e4);
  std::vector<double> sa = surfaceOnGrid(a, 1025, 500.0), sb = surfaceOnGrid(b, 1025, 500.0);
  double surf = 0;
  for (size_t k = 0; k < sa.size(); ++k) {
    ASSERT_FALSE(std::isnan(sa[k]) || std::isnan(sb[k])) << k;
    surf = std::max(surf, std::abs(sa[k] - sb[k]));
  }
  std::printf("[ geomorph ] max surface height change for a 7 cm move: %.4f m (triangles %zu -> %zu)\n", surf,
              a.triangleCount(), b.triangleCount());
  EXPECT_LT(surf, 0.05);
}

TEST(TerrainLod, FrustumCullingRemovesNodesBehind) {
  HeightField map = haveYukon() ? yukon("Yukon.map.pgm") : proceduralTerrain(5, 513);
  TerrainDesc td = yukonTerrain();
  TerrainLod lod(map, nullptr, td, nullptr);
  const glm::dvec3 eye(200.0, 200.0, 100.0);  // over the map: terrain on all sides
  TerrainMesh all = lod.build(eye, TerrainLod::allInside(), 1e4);
  TerrainMesh cut = lod.build(eye, yukonFrustum(eye), 1e4);
  const glm::dvec3 f = glm::normalize(kYukonDir);
  auto behind = [&](const TerrainMesh& m) {
    size_t n = 0;
    for (size_t t = 0; t < m.indices.size(); t += 3) {
      bool all3 = true;
      for (int k = 0; k < 3; ++k)
        all3 &= glm::dot(glm::dvec3(m.positions[m.indices[t + k]]) - eye, f) < 0.0;
      n += all3;
    }
    return n;
  };
  std::printf("[ culling ] %zu triangles without, %zu with culling; fully behind the eye: %zu -> %zu\n",
              all.triangleCount(), cut.triangleCount(), behind(all), behind(cut));
  EXPECT_LT(cut.triangleCount(), all.triangleCount());
  EXPECT_GT(behind(all), 100u);
  EXPECT_LT(behind(cut) * 20, behind(all));  // only triangles of nodes straddling the eye plane remain
  // looking away from the map: (almost) nothing left
  TerrainMesh away = lod.build(kYukonEye, frustumPlanes(kYukonEye, glm::dvec3(1, 0.2, 0), glm::dvec3(0, 1, 0),
                                                        60, 1, 10, 10000), 1e4);
  EXPECT_EQ(away.triangleCount(), 0u);
}

TEST(TerrainLod, Deterministic) {
  HeightField map = proceduralTerrain(9, 700);
  HeightField fog = proceduralFogMap(map, 9, 257);
  TerrainDesc td = yukonTerrain();
  FogDesc fd = yukonFog();
  TerrainLod a(map, &fog, td, &fd), b(map, &fog, td, &fd);
  TerrainMesh m1 = a.build(kYukonEye, yukonFrustum(), 1e4);
  TerrainMesh m2 = a.build(kYukonEye, yukonFrustum(), 1e4);
  TerrainMesh m3 = b.build(kYukonEye, yukonFrustum(), 1e4);
  EXPECT_EQ(m1.indices, m2.indices);
  EXPECT_EQ(m1.indices, m3.indices);
  ASSERT_EQ(m1.positions.size(), m3.positions.size());
  EXPECT_EQ(0, std::memcmp(m1.positions.data(), m3.positions.data(), m1.positions.size() * sizeof(glm::vec3)));
  EXPECT_EQ(m1.fogThickness, m3.fogThickness);
}

TEST(TerrainLod, FastEnoughOn1025) {
  HeightField map = proceduralTerrain(4, 1025);
  HeightField fog = proceduralFogMap(map, 4, 257);
  TerrainDesc td = yukonTerrain();
  FogDesc fd = yukonFog();
  auto p0 = std::chrono::steady_clock::now();
  TerrainLod lod(map, &fog, td, &fd);
  auto p1 = std::chrono::steady_clock::now();
  double best = 1e9;
  size_t tris = 0;
  for (int k = 0; k < 5; ++k) {
    glm::dvec3 eye(750.0 * std::cos(0.3 * k), 250.0, 750.0 * std::sin(0.3 * k));
    glm::dvec3 dir = glm::dvec3(-2.0 * std::cos(0.3 * k), -1.0, -2.0 * std::sin(0.3 * k));
    auto planes = frustumPlanes(eye, dir, glm::dvec3(0, 1, 0), 60, 1, 10, 10000);
    auto t0 = std::chrono::steady_clock::now();
    TerrainMesh m = lod.build(eye, planes, 1e4);
    auto t1 = std::chrono::steady_clock::now();
    best = std::min(best, std::chrono::duration<double, std::milli>(t1 - t0).count());
    tris = m.triangleCount();
  }
  TerrainMesh allIn = lod.build(kYukonEye, TerrainLod::allInside(), 1e4);
  std::printf("[ timing ] 1025^2 preprocess %.1f ms; build %.2f ms best of 5 (%zu triangles; %zu unculled)\n",
              std::chrono::duration<double, std::milli>(p1 - p0).count(), best, tris, allIn.triangleCount());
  EXPECT_LT(best, 50.0);
}

// Step 9 (issue 14 item 1): the LOD grid is the smallest 2^n + 1 square covering the maps, at most
// 8193, and at most 16 points a map pixel: square and up-to-4:1 maps keep the covering square (every
// scene's images unchanged), a thin map gets a coarser one instead of a square of its long side (an
// 8193x3 map was an 8193^2 grid: 9.4 GB and a crash).
TEST(TerrainLod, GridSizeIsBoundedByTheMapsPixels) {
  EXPECT_EQ(lodGridSize(2, 2, 0, 0), 3);
  EXPECT_EQ(lodGridSize(1025, 1025, 0, 0), 1025);
  EXPECT_EQ(lodGridSize(1026, 1026, 0, 0), 2049);
  EXPECT_EQ(lodGridSize(16384, 16384, 0, 0), 8193);
  EXPECT_EQ(lodGridSize(1025, 257, 0, 0), 1025);   // 4:1
  EXPECT_EQ(lodGridSize(257, 1025, 0, 0), 1025);
  EXPECT_EQ(lodGridSize(8193, 3, 0, 0), 513);      // 24,579 pixels: at most 393 K points
  EXPECT_EQ(lodGridSize(3, 8193, 0, 0), 513);
  EXPECT_EQ(lodGridSize(65, 65, 1025, 1025), 1025);  // the larger map counts
  for (int w : {2, 3, 17, 100, 1000, 8193, 100000})
    for (int h : {2, 3, 17, 100, 1000, 8193}) {
      const int S = lodGridSize(w, h, 0, 0);
      EXPECT_LE(double(S) * S, std::max(16.0 * w * h, 9.0)) << w << "x" << h;
      EXPECT_LE(S, 8193);
      EXPECT_EQ((S - 1) & (S - 2), 0) << S;  // 2^n + 1
    }
  // And the LOD itself: a thin map builds its coarse grid.
  HeightField thin;
  thin.width = 8193;
  thin.height = 3;
  thin.values.assign(size_t(8193) * 3, 0.5f);
  TerrainDesc t = yukonTerrain();
  TerrainLod lod(thin, nullptr, t, nullptr);
  EXPECT_EQ(lod.gridSize(), 513);
}

TEST(TerrainLod, BadParametersAreUserErrors) {
  HeightField tiny{1, 1, {0.5f}};
  TerrainDesc td = yukonTerrain();
  td.heightMap = "tiny.pgm";
  EXPECT_THROW(TerrainLod(tiny, nullptr, td, nullptr), UserError);
  HeightField ok = proceduralTerrain(1, 9);
  td.lodMinRes = 1.0;
  EXPECT_THROW(TerrainLod(ok, nullptr, td, nullptr), UserError);
  td.lodMinRes = 9.0;
  td.sizeMetres = {0.0, 10.0};
  EXPECT_THROW(TerrainLod(ok, nullptr, td, nullptr), UserError);
}
