// GPU tests of the volume pipeline's building blocks, each against an exact CPU statement:
// 1. the pre-integration table built by glsl/preint_table.comp vs the double-precision quadrature
//    (buildPreintTableCpu), texel by texel;
// 2. the visibility order the GPU draws (cull + keys + radix sort) vs an exact geometric test on every
//    pair of face-adjacent tets, from many eyes (inside, outside, on lattice planes), on dense, sparse
//    and affinely distorted lattices; 3. for comparison, the same test on a centroid-distance sort;
// 4. determinism: the same frame rendered twice, in one renderer and in two, is byte-identical.
#include "gpu_test.h"
#include "volume_scenes.h"

#include "optics/preint.h"
#include "render/volume_renderer.h"
#include "volume/kuhn.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>
#include <vector>

using namespace nebel;
using test::boxMesh;

namespace {

// The pre-integration table of a volume, texel (i, j, k) at i + nSf (j + nSb k) like buildPreintTableCpu.
std::vector<glm::vec4> readTable(vk::Context& ctx, const VolumeRenderer& volume) {
  glm::ivec3 n = volume.preintParams().resolution;
  size_t count = size_t(n.x) * size_t(n.y) * size_t(n.z);
  vk::Buffer out(ctx, VkDeviceSize(count * sizeof(glm::vec4)), VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, "table readback");
  const vk::Image& table = volume.preintTable();
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    // Copy the stored floats bit for bit (x fastest, as buildPreintTableCpu), then back to sampling.
    vk::imageBarrier(cmd, table, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                     VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = table.extent();
    vkCmdCopyImageToBuffer(cmd, table.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, out.handle(), 1, &region);
    vk::imageBarrier(cmd, table, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT,
                     VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                      VK_ACCESS_2_HOST_READ_BIT);
  });
  std::vector<glm::vec4> texels(count);
  std::memcpy(texels.data(), out.mapped(), count * sizeof(glm::vec4));
  return texels;
}

struct TableError {
  double maxRel[4] = {0, 0, 0, 0};  // per channel (r, g, b, tau)
  size_t worst[4] = {0, 0, 0, 0};
  size_t nonFinite = 0;
  double max() const { return std::max({maxRel[0], maxRel[1], maxRel[2], maxRel[3]}); }
};

// |a - ref| / max(|ref|, 1e-6 x max |ref| of the channel over the table), per channel.
TableError compareTables(const std::vector<glm::vec4>& a, const std::vector<glm::vec4>& ref) {
  TableError e;
  double chanMax[4] = {0, 0, 0, 0};
  for (const glm::vec4& t : ref)
    for (int c = 0; c < 4; ++c) chanMax[c] = std::max(chanMax[c], std::abs(double(t[c])));
  for (size_t i = 0; i < std::min(a.size(), ref.size()); ++i)
    for (int c = 0; c < 4; ++c) {
      double g = a[i][c], r = ref[i][c];
      if (!std::isfinite(g)) {
        ++e.nonFinite;
        continue;
      }
      double floor = std::max(1e-6 * chanMax[c], 1e-30);
      double rel = std::abs(g - r) / std::max(std::abs(r), floor);
      if (rel > e.maxRel[c]) {
        e.maxRel[c] = rel;
        e.worst[c] = i;
      }
    }
  return e;
}

// A face-adjacent pair of tets: they share triangle (f0, f1, f2); a and b are their 4th vertices.
struct TetPair {
  uint32_t tetA, tetB;
  uint32_t f[3];
  uint32_t a, b;
};

uint32_t tetVertex(const LatticeMesh& mesh, uint32_t tet, int j) {
  return mesh.cells[tet / 6].corners[size_t(kuhnCorner(int(tet % 6), j))];
}

std::vector<TetPair> adjacentPairs(const LatticeMesh& mesh) {
  std::map<std::array<uint32_t, 3>, std::vector<std::pair<uint32_t, uint32_t>>> faces;  // face -> (tet, 4th vertex)
  for (uint32_t t = 0; t < uint32_t(mesh.tetCount()); ++t)
    for (int skip = 0; skip < 4; ++skip) {
      std::array<uint32_t, 3> f{};
      int k = 0;
      for (int j = 0; j < 4; ++j)
        if (j != skip) f[size_t(k++)] = tetVertex(mesh, t, j);
      std::sort(f.begin(), f.end());
      faces[f].push_back({t, tetVertex(mesh, t, skip)});
    }
  std::vector<TetPair> pairs;
  for (const auto& [f, tets] : faces) {
    EXPECT_LE(tets.size(), 2u) << "non-conforming mesh: a triangle shared by " << tets.size() << " tets";
    if (tets.size() == 2) pairs.push_back({tets[0].first, tets[1].first, {f[0], f[1], f[2]}, tets[0].second, tets[1].second});
  }
  return pairs;
}

struct OrderCheck {
  size_t pairsChecked = 0;
  size_t edgeOn = 0;
  size_t violations = 0;
};

// For every pair whose tets are both in `order` (drawing order: back to front), the tet on the far
// side of the shared face plane from the eye must come first. The near tet is the one whose 4th
// vertex lies on the eye's side of the plane (world space, double). Eyes within 1e-9 relative of
// the plane see the face edge-on: either order is right.
OrderCheck checkOrder(const LatticeMesh& mesh, const std::vector<TetPair>& pairs, const std::vector<uint32_t>& order,
                      const glm::dvec3& eye) {
  std::vector<int64_t> pos(mesh.tetCount(), -1);
  for (size_t i = 0; i < order.size(); ++i) pos[order[i]] = int64_t(i);
  OrderCheck c;
  for (const TetPair& p : pairs) {
    if (pos[p.tetA] < 0 || pos[p.tetB] < 0) continue;
    glm::dvec3 w0 = mesh.vertexWorld(p.f[0]), w1 = mesh.vertexWorld(p.f[1]), w2 = mesh.vertexWorld(p.f[2]);
    glm::dvec3 n = glm::cross(w1 - w0, w2 - w0);
    double nl = glm::length(n);
    double se = glm::dot(n, eye - w0) / nl;  // signed distance of the eye from the face plane
    double scale = std::max({glm::length(eye - w0), glm::length(w1 - w0), glm::length(w2 - w0)});
    if (std::abs(se) <= 1e-9 * scale) {
      ++c.edgeOn;
      continue;
    }
    double sa = glm::dot(n, mesh.vertexWorld(p.a) - w0);
    bool aNear = (sa > 0.0) == (se > 0.0);
    uint32_t nearTet = aNear ? p.tetA : p.tetB, farTet = aNear ? p.tetB : p.tetA;
    ++c.pairsChecked;
    if (pos[farTet] > pos[nearTet]) ++c.violations;
  }
  return c;
}

glm::dvec3 tetCentroid(const LatticeMesh& mesh, uint32_t tet) {
  glm::dvec3 s(0.0);
  for (int j = 0; j < 4; ++j) s += mesh.vertexWorld(tetVertex(mesh, tet, j));
  return 0.25 * s;
}

// The same tets in descending centroid distance from the eye (ties by id): the usual approximate order.
std::vector<uint32_t> centroidOrder(const LatticeMesh& mesh, std::vector<uint32_t> tets, const glm::dvec3& eye) {
  std::vector<std::pair<double, uint32_t>> d;
  d.reserve(tets.size());
  for (uint32_t t : tets) d.push_back({glm::length(tetCentroid(mesh, t) - eye), t});
  std::sort(d.begin(), d.end(), [](const auto& x, const auto& y) { return x.first != y.first ? x.first > y.first : x.second < y.second; });
  for (size_t i = 0; i < d.size(); ++i) tets[i] = d[i].second;
  return tets;
}

glm::dvec3 latticeCentre(const LatticeMesh& mesh) {
  glm::dvec3 lo, hi;
  mesh.worldBounds(lo, hi);
  return 0.5 * (lo + hi);
}

CameraDesc lookAtCamera(const glm::dvec3& eye, const glm::dvec3& target) {
  CameraDesc c;
  c.position = eye;
  c.lookAt = target;
  glm::dvec3 v = glm::normalize(target - eye);
  c.up = std::abs(v.y) > 0.95 ? glm::dvec3(0.0, 0.0, 1.0) : glm::dvec3(0.0, 1.0, 0.0);
  c.fovYDeg = 120.0;
  c.nearMetres = 1e-3;
  c.farMetres = 1e4;
  return c;
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

class GpuVolume : public test::GpuTest {};

// Tolerance: the GPU computes each texel with the float twin of the CPU quadrature
// (segmentIntegralExactF: the same closed-form pieces per knot interval, in float), so the GPU and
// the double reference differ by float rounding, accumulated over a handful of operations per knot
// interval and by expm1/exp of tau: a few float ulps (~1e-7 each), expected ~1e-5 relative at worst
// where cancellations (Sf close to Sb, tiny l) amplify it. The budget of 1e-4 leaves 10x margin over
// that and is still 40x below 1/255 (what any display could show); an indexing or axis-mapping
// error would be O(1). Values below 1e-6 of the channel's largest are judged absolutely (x that
// floor): the l = 0 row is exactly 0 and its neighbours on the log axis are tiny.
// Measured on lavapipe: <= 1.4e-6 for thin, medium, opaque (rho 1e4 / m) and 16x16x8; 1.0e-5 for the
// multi-knot functions at 33x17x9 (green), where the CPU float twin shows the same 1.0e-5 against the
// double reference and the GPU is within 6e-7 of the twin: the float quadrature, not the GPU.
TEST_F(GpuVolume, PreintTableMatchesCpuQuadrature) {
  const double kBudget = 1e-4;
  auto t0 = std::chrono::steady_clock::now();
  LatticeMesh mesh = boxMesh({4, 4, 4}, 0.25, [](int x, int y, int z) { return 0.2f + 0.8f * test::hashNoise(x, y, z, 3); });

  struct Case {
    const char* name;
    TransferRGB e;
    TransferScalar rho;
  };
  TransferRGB multiE;
  multiE.knots = {0.0f, 0.2f, 0.35f, 0.6f, 0.8f, 1.0f};
  multiE.values = {glm::vec3(0.0f), glm::vec3(1.2f, 0.3f, 0.1f), glm::vec3(0.1f, 2.0f, 0.4f), glm::vec3(0.4f, 0.8f, 1.5f),
                   glm::vec3(3.0f, 0.0f, 0.5f), glm::vec3(2.0f)};
  TransferScalar multiRho;
  multiRho.knots = {0.0f, 0.3f, 0.5f, 0.7f, 1.0f};
  multiRho.values = {0.0f, 2.0f, 0.5f, 40.0f, 8.0f};
  std::vector<Case> cases = {
      {"thin", test::rampEmission({0.5f, 0.3f, 0.2f}), test::rampAbsorption(1e-3f)},
      {"medium", test::rampEmission({0.9f, 0.6f, 0.4f}), test::rampAbsorption(2.0f)},
      {"opaque", test::rampEmission({1e4f, 5e3f, 2.5e3f}), test::rampAbsorption(1e4f)},
      {"multi-knot", multiE, multiRho},
  };
  for (glm::ivec3 res : {glm::ivec3(16, 16, 8), glm::ivec3(33, 17, 9)})
    for (const Case& c : cases) {
      SceneDesc s = test::volumeScene({2.0, 1.5, 2.5}, {0.5, 0.5, 0.5}, c.e, c.rho, VolumeMethod::Preintegrated);
      s.quality.preintTable = res;
      Renderer renderer(*ctx, s, 32, 24, {mesh});
      const VolumeRenderer& v = renderer.volume(0);
      const PreintParams& p = v.preintParams();
      ASSERT_EQ(p.resolution, res);
      std::vector<glm::vec4> gpu = readTable(*ctx, v);
      std::vector<glm::vec4> cpu = buildPreintTableCpu(c.e, c.rho, p);
      std::vector<glm::vec4> emu = buildPreintTableFloatEmulation(c.e, c.rho, p);
      ASSERT_EQ(gpu.size(), cpu.size());
      TableError err = compareTables(gpu, cpu);
      TableError errEmu = compareTables(gpu, emu);
      TableError emuVsCpu = compareTables(emu, cpu);
      std::string label = std::string(c.name) + " " + std::to_string(res.x) + "x" + std::to_string(res.y) + "x" + std::to_string(res.z);
      size_t w = err.worst[0];
      for (int ch = 1; ch < 4; ++ch)
        if (err.maxRel[ch] > err.maxRel[0]) w = err.worst[ch];
      std::printf("table %-20s %s lScale %.3g lMax %.3g | gpu vs cpu: rgb %.2e %.2e %.2e tau %.2e (worst texel %zu,%zu,%zu)"
                  " | gpu vs float twin %.2e | twin vs cpu %.2e\n",
                  label.c_str(), p.axis == PreintAxis::Log1p ? "log1p " : "linear", p.lScale, p.lMax, err.maxRel[0],
                  err.maxRel[1], err.maxRel[2], err.maxRel[3], w % size_t(res.x), (w / size_t(res.x)) % size_t(res.y),
                  w / (size_t(res.x) * size_t(res.y)), errEmu.max(), emuVsCpu.max());
      EXPECT_EQ(err.nonFinite, 0u) << label;
      EXPECT_LE(err.max(), kBudget) << label;
    }
  std::printf("table test: %.2f s\n", secondsSince(t0));
}

namespace {

struct OrderMesh {
  std::string name;
  LatticeMesh mesh;
};

std::vector<OrderMesh> orderMeshes() {
  std::vector<OrderMesh> m;
  m.push_back({"dense-4x4x4", boxMesh({4, 4, 4}, 0.25, [](int x, int y, int z) { return 0.3f + 0.7f * test::hashNoise(x, y, z, 1); })});
  // ~40% of the voxels are 0: all-zero tets are skipped by the cull, so the order has holes.
  m.push_back({"sparse-7x7x7", boxMesh({7, 7, 7}, 0.2, [](int x, int y, int z) {
                 return test::hashNoise(x, y, z, 11) < 0.4f ? 0.0f : 0.2f + 0.8f * test::hashNoise(x, y, z, 12);
               })});
  // Rotated, non-uniformly scaled and sheared lattice (the mesh keeps lattice coordinates).
  OrderMesh sheared{"rot-scale-shear-5x4x6", boxMesh({5, 4, 6}, 1.0, [](int x, int y, int z) { return 0.2f + 0.8f * test::hashNoise(x, y, z, 5); })};
  glm::dmat4 shear(1.0);
  shear[1][0] = 0.4;   // x += 0.4 y
  shear[2][1] = -0.3;  // y -= 0.3 z
  shear[2][0] = 0.25;  // x += 0.25 z
  sheared.mesh.worldFromLattice = glm::translate(glm::dmat4(1.0), glm::dvec3(1.5, -0.5, 2.0)) *
                                  glm::rotate(glm::dmat4(1.0), 0.7, glm::normalize(glm::dvec3(1.0, 2.0, 0.5))) * shear *
                                  glm::scale(glm::dmat4(1.0), glm::dvec3(0.3, 0.7, 0.45));
  m.push_back(std::move(sheared));
  // Mirrored (negative determinant) and 1:12 anisotropic.
  OrderMesh mirrored{"mirrored-aniso-6x3x4", boxMesh({6, 3, 4}, 1.0, [](int x, int y, int z) { return 0.2f + 0.8f * test::hashNoise(x, y, z, 9); })};
  mirrored.mesh.worldFromLattice = glm::rotate(glm::dmat4(1.0), -1.1, glm::normalize(glm::dvec3(0.3, -1.0, 0.8))) *
                                   glm::scale(glm::dmat4(1.0), glm::dvec3(-0.05, 0.6, 0.2));
  m.push_back(std::move(mirrored));
  return m;
}

// Eyes in lattice coordinates: inside, around and far from the lattice, and exactly on lattice
// planes (x = integer, ...) and on the cells' inner planes u_i = u_j (x - y = integer).
std::vector<glm::dvec3> latticeEyes(const glm::ivec3& dims, int count, uint32_t seed) {
  std::mt19937 rng(seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  glm::dvec3 hi = glm::dvec3(dims - 1);
  glm::dvec3 mid = 0.5 * hi;
  std::vector<glm::dvec3> eyes;
  for (int i = 0; i < count; ++i) {
    glm::dvec3 e;
    switch (i % 6) {
      case 0:  // inside
        e = {uni(0.0, hi.x), uni(0.0, hi.y), uni(0.0, hi.z)};
        break;
      case 1:  // around (inside or just outside)
        e = {uni(-3.0, hi.x + 3.0), uni(-3.0, hi.y + 3.0), uni(-3.0, hi.z + 3.0)};
        break;
      case 2: {  // far away
        glm::dvec3 d = glm::normalize(glm::dvec3(uni(-1, 1), uni(-1, 1), uni(-1, 1)) + 1e-3);
        e = mid + d * uni(10.0, 60.0) * std::max({hi.x, hi.y, hi.z, 1.0});
        break;
      }
      case 3:
      case 4: {  // on 1, 2 or 3 lattice planes
        e = {uni(-2.0, hi.x + 2.0), uni(-2.0, hi.y + 2.0), uni(-2.0, hi.z + 2.0)};
        int snapped = 1 + int(rng() % 3);
        int first = int(rng() % 3);
        for (int k = 0; k < snapped; ++k) e[(first + k) % 3] = std::round(e[(first + k) % 3]);
        break;
      }
      default: {  // on an inner plane u_a = u_b of the cells (and sometimes also on a lattice plane)
        e = {uni(-1.0, hi.x + 1.0), uni(-1.0, hi.y + 1.0), uni(-1.0, hi.z + 1.0)};
        int a = int(rng() % 3), b = (a + 1 + int(rng() % 2)) % 3;
        e[b] = e[a] + std::round(e[b] - e[a]);
        if (rng() % 2) e[3 - a - b] = std::round(e[3 - a - b]);
        break;
      }
    }
    eyes.push_back(e);
  }
  return eyes;
}

}  // namespace

// The GPU's drawing order (cull + keys + radix sort) is back to front by an exact geometric test on
// every pair of face-adjacent tets both drawn: 0 violations from every eye. For comparison the same
// count for the descending centroid-distance order of the same tets is printed (no assertion).
TEST_F(GpuVolume, DrawOrderIsExactBackToFront) {
  auto t0 = std::chrono::steady_clock::now();
  const int kEyes = 60;
  uint32_t seed = 2024;
  for (OrderMesh& om : orderMeshes()) {
    const LatticeMesh& mesh = om.mesh;
    std::vector<TetPair> pairs = adjacentPairs(mesh);
    glm::dvec3 centre = latticeCentre(mesh);
    glm::dvec3 lo, hi;
    mesh.worldBounds(lo, hi);
    double size = glm::length(hi - lo);
    SceneDesc s = test::volumeScene({0.0, 0.0, 10.0}, centre, test::rampEmission({0.8f, 0.6f, 0.4f}),
                                    test::rampAbsorption(1.0f), VolumeMethod::Exact);
    Renderer renderer(*ctx, s, 32, 24, {mesh});
    // Tets with a non-zero corner: the cull skips the others (zero is empty for these ramps).
    size_t nonEmpty = 0;
    for (uint32_t t = 0; t < uint32_t(mesh.tetCount()); ++t) {
      bool any = false;
      for (int j = 0; j < 4; ++j) any = any || mesh.values[tetVertex(mesh, t, j)] != 0.0f;
      nonEmpty += any ? 1 : 0;
    }
    OrderCheck exact, centroid;
    size_t drawn = 0, centroidFrames = 0, partialFrames = 0;
    size_t frames = 0;
    for (const glm::dvec3& eyeLattice : latticeEyes(mesh.vertexDims, kEyes, seed++)) {
      glm::dvec3 eye = glm::dvec3(mesh.worldFromLattice * glm::dvec4(eyeLattice, 1.0));
      if (glm::length(eye - centre) < 1e-3 * size) {
        continue;  // looking at the centre needs a direction
      }
      FrameStats stats;
      renderer.renderFrame(lookAtCamera(eye, centre), stats);
      std::vector<uint32_t> order = renderer.volume(0).readDrawOrder();
      ++frames;
      ASSERT_FALSE(order.empty()) << om.name << " eye (lattice) " << eyeLattice.x << " " << eyeLattice.y << " " << eyeLattice.z;
      std::vector<uint8_t> seen(mesh.tetCount(), 0);
      size_t duplicates = 0, outOfRange = 0;
      for (uint32_t t : order) {
        if (t >= mesh.tetCount()) {
          ++outOfRange;
          continue;
        }
        if (seen[t]++) ++duplicates;
      }
      ASSERT_EQ(outOfRange, 0u) << om.name;
      ASSERT_EQ(duplicates, 0u) << om.name;
      EXPECT_LE(order.size(), nonEmpty) << om.name << ": all-zero tets drawn";
      if (order.size() < nonEmpty) ++partialFrames;
      drawn += order.size();
      OrderCheck e = checkOrder(mesh, pairs, order, eye);
      EXPECT_EQ(e.violations, 0u) << om.name << ": " << e.violations << " of " << e.pairsChecked
                                  << " pairs out of order, eye (lattice) " << eyeLattice.x << " " << eyeLattice.y << " "
                                  << eyeLattice.z;
      if (frames == 1) {
        // The checker itself: the reversed order must violate every pair that is not edge-on.
        std::vector<uint32_t> reversed(order.rbegin(), order.rend());
        OrderCheck r = checkOrder(mesh, pairs, reversed, eye);
        EXPECT_EQ(r.violations, e.pairsChecked) << om.name << ": the order check misses reversed pairs";
      }
      OrderCheck c = checkOrder(mesh, pairs, centroidOrder(mesh, order, eye), eye);
      exact.pairsChecked += e.pairsChecked;
      exact.edgeOn += e.edgeOn;
      exact.violations += e.violations;
      centroid.pairsChecked += c.pairsChecked;
      centroid.violations += c.violations;
      if (c.violations) ++centroidFrames;
    }
    EXPECT_GE(frames, size_t(50)) << om.name;
    EXPECT_GT(exact.pairsChecked, 0u) << om.name;
    std::printf("order %-22s tets %5zu (%zu non-empty) pairs %5zu | %zu eyes (%zu with tets culled by the frustum), %zu tets "
                "drawn, %zu pair checks, %zu edge-on | violations: exact %zu, centroid %zu (%.2f%%, in %zu of %zu frames)\n",
                om.name.c_str(), mesh.tetCount(), nonEmpty, pairs.size(), frames, partialFrames, drawn, exact.pairsChecked,
                exact.edgeOn, exact.violations, centroid.violations,
                100.0 * double(centroid.violations) / double(std::max<size_t>(centroid.pairsChecked, 1)), centroidFrames,
                frames);
  }
  std::printf("order test: %.2f s\n", secondsSince(t0));
}

// The same frame twice in one renderer (with another frame between) and once in a second renderer:
// byte-identical images. The cull appends in a varying order, but the sort and equal keys never
// meeting on a ray make the image independent of it.
TEST_F(GpuVolume, FramesAreDeterministic) {
  auto t0 = std::chrono::steady_clock::now();
  LatticeMesh mesh = boxMesh({10, 10, 10}, 0.1, [](int x, int y, int z) { return test::noiseBlob(x, y, z, 4.5, 10.0); });
  TransferRGB e;
  TransferScalar rho;
  test::noiseBlobTransfer(e, rho);
  for (VolumeMethod method : {VolumeMethod::Preintegrated, VolumeMethod::Exact}) {
    const char* name = method == VolumeMethod::Preintegrated ? "preintegrated" : "exact";
    SceneDesc s = test::volumeScene({1.8, 1.3, 2.0}, {0.45, 0.45, 0.45}, e, rho, method);
    s.image.width = 32;
    s.image.height = 24;
    s.quality.preintTable = {32, 32, 16};
    CameraDesc inside = lookAtCamera({0.5, 0.42, 0.47}, {0.9, 0.6, 0.3});
    FrameStats stats;
    Renderer r1(*ctx, s, 32, 24, {mesh});
    r1.renderFrame(s.camera, stats);
    ImageRGBA a = r1.readback();
    test::dumpImage(a);
    r1.renderFrame(inside, stats);
    ImageRGBA between = r1.readback();
    test::dumpImage(between);
    r1.renderFrame(s.camera, stats);
    ImageRGBA b = r1.readback();
    test::dumpImage(b);
    Renderer r2(*ctx, s, 32, 24, {mesh});
    r2.renderFrame(s.camera, stats);
    ImageRGBA c = r2.readback();
    test::dumpImage(c);
    ASSERT_EQ(a.pixels.size(), size_t(32 * 24 * 4));
    ASSERT_EQ(b.pixels.size(), a.pixels.size());
    ASSERT_EQ(c.pixels.size(), a.pixels.size());
    double maxAlpha = 0.0;
    for (size_t i = 3; i < a.pixels.size(); i += 4) maxAlpha = std::max(maxAlpha, double(a.pixels[i]));
    EXPECT_GT(maxAlpha, 0.05) << name << ": the volume should be visible";
    EXPECT_NE(std::memcmp(a.pixels.data(), between.pixels.data(), a.pixels.size() * sizeof(float)), 0)
        << name << ": the frame in between should differ";
    EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)), 0)
        << name << ": same renderer, same camera, different bytes";
    EXPECT_EQ(std::memcmp(a.pixels.data(), c.pixels.data(), a.pixels.size() * sizeof(float)), 0)
        << name << ": two renderers, same camera, different bytes";
    std::printf("determinism %-13s max alpha %.3f, tets %llu: identical\n", name, maxAlpha, (unsigned long long)stats.tets);
  }
  std::printf("determinism test: %.2f s\n", secondsSince(t0));
}

// quality.sort_key centroid: the cull keys each tet by its centroid's eye distance (VTK's approximate
// order). The Kuhn tets of a cell differ in shape, so that order must misorder adjacent pairs from
// most eyes; the exact key of the same frames misorders none. The GPU's centroid order and the CPU's
// (double, ties by id) agree up to the pairs whose two centroid distances lie within two key steps
// (the 20-bit quantisation, 1e-6 of the farthest distance, plus float rounding of the distance far
// below one step): those pairs may go either way, so the counts may differ by at most their number.
TEST_F(GpuVolume, CentroidSortKeyMisordersWhereTheExactKeyDoesNot) {
  LatticeMesh mesh = boxMesh({6, 5, 4}, 0.25, [](int x, int y, int z) { return 0.2f + 0.1f * float((x + y + z) % 4); });
  std::vector<TetPair> pairs = adjacentPairs(mesh);
  glm::dvec3 centre = latticeCentre(mesh);
  SceneDesc s = test::volumeScene({0.0, 0.0, 10.0}, centre, test::rampEmission({0.8f, 0.6f, 0.4f}),
                                  test::rampAbsorption(1.0f), VolumeMethod::Exact);
  Renderer exactRenderer(*ctx, s, 32, 24, {mesh});
  s.quality.sortKey = SortKey::Centroid;
  Renderer centroidRenderer(*ctx, s, 32, 24, {mesh});
  glm::dvec3 lo, hi;
  mesh.worldBounds(lo, hi);
  OrderCheck exact, gpuCentroid, cpuCentroid;
  size_t nearTies = 0;
  for (const glm::dvec3& eyeLattice : latticeEyes(mesh.vertexDims, 24, 11)) {
    glm::dvec3 eye = glm::dvec3(mesh.worldFromLattice * glm::dvec4(eyeLattice, 1.0));
    if (glm::length(eye - centre) < 1e-2) continue;
    FrameStats stats;
    exactRenderer.renderFrame(lookAtCamera(eye, centre), stats);
    centroidRenderer.renderFrame(lookAtCamera(eye, centre), stats);
    std::vector<uint32_t> order = centroidRenderer.volume(0).readDrawOrder();
    OrderCheck e = checkOrder(mesh, pairs, exactRenderer.volume(0).readDrawOrder(), eye);
    OrderCheck g = checkOrder(mesh, pairs, order, eye);
    OrderCheck c = checkOrder(mesh, pairs, centroidOrder(mesh, order, eye), eye);
    exact.violations += e.violations;
    exact.pairsChecked += e.pairsChecked;
    gpuCentroid.violations += g.violations;
    cpuCentroid.violations += c.violations;
    double keyStep = (glm::length(eye - 0.5 * (lo + hi)) + 0.5 * glm::length(hi - lo)) / double((1u << 20) - 1u);
    for (const TetPair& p : pairs)
      if (std::abs(glm::length(tetCentroid(mesh, p.tetA) - eye) - glm::length(tetCentroid(mesh, p.tetB) - eye)) <= 2.0 * keyStep)
        ++nearTies;
  }
  std::printf("centroid sort key: %zu pair checks, violations exact %zu, centroid GPU %zu, CPU %zu (%zu near-tie pairs)\n",
              exact.pairsChecked, exact.violations, gpuCentroid.violations, cpuCentroid.violations, nearTies);
  EXPECT_GT(exact.pairsChecked, 0u);
  EXPECT_EQ(exact.violations, 0u);
  EXPECT_GT(gpuCentroid.violations, 0u) << "the centroid order should misorder some adjacent tets";
  EXPECT_LE(std::abs(double(gpuCentroid.violations) - double(cpuCentroid.violations)), double(nearTies));
}
