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

// The table image is created with STORAGE | SAMPLED usage only (no TRANSFER_SRC), so a
// vkCmdCopyImageToBuffer from it would be a validation error; this compute shader reads it instead
// with texelFetch (no filtering: the stored floats bit for bit) into a buffer, x fastest.
// GLSL source (compiled with glslangValidator -V, SPIR-V 1.0):
//   #version 450
//   layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;
//   layout(set = 0, binding = 0) uniform sampler3D table;
//   layout(std430, set = 0, binding = 1) writeonly buffer Texels { vec4 texels[]; };
//   layout(push_constant) uniform Push { ivec4 n; } pc;
//   void main() {
//     ivec3 id = ivec3(gl_GlobalInvocationID);
//     if (any(greaterThanEqual(id, pc.n.xyz))) return;
//     texels[id.x + pc.n.x * (id.y + pc.n.y * id.z)] = texelFetch(table, id, 0);
//   }
const uint32_t kReadTableSpv[] = {
    0x07230203, 0x00010000, 0x0008000b, 0x00000046, 0x00000000, 0x00020011, 0x00000001, 0x0006000b,
    0x00000001, 0x4c534c47, 0x6474732e, 0x3035342e, 0x00000000, 0x0003000e, 0x00000000, 0x00000001,
    0x0006000f, 0x00000005, 0x00000004, 0x6e69616d, 0x00000000, 0x0000000d, 0x00060010, 0x00000004,
    0x00000011, 0x00000004, 0x00000004, 0x00000004, 0x00030003, 0x00000002, 0x000001c2, 0x00040005,
    0x00000004, 0x6e69616d, 0x00000000, 0x00030005, 0x00000009, 0x00006469, 0x00080005, 0x0000000d,
    0x475f6c67, 0x61626f6c, 0x766e496c, 0x7461636f, 0x496e6f69, 0x00000044, 0x00040005, 0x00000012,
    0x68737550, 0x00000000, 0x00040006, 0x00000012, 0x00000000, 0x0000006e, 0x00030005, 0x00000014,
    0x00006370, 0x00040005, 0x00000024, 0x65786554, 0x0000736c, 0x00050006, 0x00000024, 0x00000000,
    0x65786574, 0x0000736c, 0x00030005, 0x00000026, 0x00000000, 0x00040005, 0x0000003d, 0x6c626174,
    0x00000065, 0x00040047, 0x0000000d, 0x0000000b, 0x0000001c, 0x00050048, 0x00000012, 0x00000000,
    0x00000023, 0x00000000, 0x00030047, 0x00000012, 0x00000002, 0x00040047, 0x00000023, 0x00000006,
    0x00000010, 0x00040048, 0x00000024, 0x00000000, 0x00000019, 0x00050048, 0x00000024, 0x00000000,
    0x00000023, 0x00000000, 0x00030047, 0x00000024, 0x00000003, 0x00040047, 0x00000026, 0x00000022,
    0x00000000, 0x00040047, 0x00000026, 0x00000021, 0x00000001, 0x00040047, 0x0000003d, 0x00000022,
    0x00000000, 0x00040047, 0x0000003d, 0x00000021, 0x00000000, 0x00040047, 0x00000045, 0x0000000b,
    0x00000019, 0x00020013, 0x00000002, 0x00030021, 0x00000003, 0x00000002, 0x00040015, 0x00000006,
    0x00000020, 0x00000001, 0x00040017, 0x00000007, 0x00000006, 0x00000003, 0x00040020, 0x00000008,
    0x00000007, 0x00000007, 0x00040015, 0x0000000a, 0x00000020, 0x00000000, 0x00040017, 0x0000000b,
    0x0000000a, 0x00000003, 0x00040020, 0x0000000c, 0x00000001, 0x0000000b, 0x0004003b, 0x0000000c,
    0x0000000d, 0x00000001, 0x00040017, 0x00000011, 0x00000006, 0x00000004, 0x0003001e, 0x00000012,
    0x00000011, 0x00040020, 0x00000013, 0x00000009, 0x00000012, 0x0004003b, 0x00000013, 0x00000014,
    0x00000009, 0x0004002b, 0x00000006, 0x00000015, 0x00000000, 0x00040020, 0x00000016, 0x00000009,
    0x00000011, 0x00020014, 0x0000001a, 0x00040017, 0x0000001b, 0x0000001a, 0x00000003, 0x00030016,
    0x00000021, 0x00000020, 0x00040017, 0x00000022, 0x00000021, 0x00000004, 0x0003001d, 0x00000023,
    0x00000022, 0x0003001e, 0x00000024, 0x00000023, 0x00040020, 0x00000025, 0x00000002, 0x00000024,
    0x0004003b, 0x00000025, 0x00000026, 0x00000002, 0x0004002b, 0x0000000a, 0x00000027, 0x00000000,
    0x00040020, 0x00000028, 0x00000007, 0x00000006, 0x00040020, 0x0000002b, 0x00000009, 0x00000006,
    0x0004002b, 0x0000000a, 0x0000002e, 0x00000001, 0x0004002b, 0x0000000a, 0x00000033, 0x00000002,
    0x00090019, 0x0000003a, 0x00000021, 0x00000002, 0x00000000, 0x00000000, 0x00000000, 0x00000001,
    0x00000000, 0x0003001b, 0x0000003b, 0x0000003a, 0x00040020, 0x0000003c, 0x00000000, 0x0000003b,
    0x0004003b, 0x0000003c, 0x0000003d, 0x00000000, 0x00040020, 0x00000042, 0x00000002, 0x00000022,
    0x0004002b, 0x0000000a, 0x00000044, 0x00000004, 0x0006002c, 0x0000000b, 0x00000045, 0x00000044,
    0x00000044, 0x00000044, 0x00050036, 0x00000002, 0x00000004, 0x00000000, 0x00000003, 0x000200f8,
    0x00000005, 0x0004003b, 0x00000008, 0x00000009, 0x00000007, 0x0004003d, 0x0000000b, 0x0000000e,
    0x0000000d, 0x0004007c, 0x00000007, 0x0000000f, 0x0000000e, 0x0003003e, 0x00000009, 0x0000000f,
    0x0004003d, 0x00000007, 0x00000010, 0x00000009, 0x00050041, 0x00000016, 0x00000017, 0x00000014,
    0x00000015, 0x0004003d, 0x00000011, 0x00000018, 0x00000017, 0x0008004f, 0x00000007, 0x00000019,
    0x00000018, 0x00000018, 0x00000000, 0x00000001, 0x00000002, 0x000500af, 0x0000001b, 0x0000001c,
    0x00000010, 0x00000019, 0x0004009a, 0x0000001a, 0x0000001d, 0x0000001c, 0x000300f7, 0x0000001f,
    0x00000000, 0x000400fa, 0x0000001d, 0x0000001e, 0x0000001f, 0x000200f8, 0x0000001e, 0x000100fd,
    0x000200f8, 0x0000001f, 0x00050041, 0x00000028, 0x00000029, 0x00000009, 0x00000027, 0x0004003d,
    0x00000006, 0x0000002a, 0x00000029, 0x00060041, 0x0000002b, 0x0000002c, 0x00000014, 0x00000015,
    0x00000027, 0x0004003d, 0x00000006, 0x0000002d, 0x0000002c, 0x00050041, 0x00000028, 0x0000002f,
    0x00000009, 0x0000002e, 0x0004003d, 0x00000006, 0x00000030, 0x0000002f, 0x00060041, 0x0000002b,
    0x00000031, 0x00000014, 0x00000015, 0x0000002e, 0x0004003d, 0x00000006, 0x00000032, 0x00000031,
    0x00050041, 0x00000028, 0x00000034, 0x00000009, 0x00000033, 0x0004003d, 0x00000006, 0x00000035,
    0x00000034, 0x00050084, 0x00000006, 0x00000036, 0x00000032, 0x00000035, 0x00050080, 0x00000006,
    0x00000037, 0x00000030, 0x00000036, 0x00050084, 0x00000006, 0x00000038, 0x0000002d, 0x00000037,
    0x00050080, 0x00000006, 0x00000039, 0x0000002a, 0x00000038, 0x0004003d, 0x0000003b, 0x0000003e,
    0x0000003d, 0x0004003d, 0x00000007, 0x0000003f, 0x00000009, 0x00040064, 0x0000003a, 0x00000040,
    0x0000003e, 0x0007005f, 0x00000022, 0x00000041, 0x00000040, 0x0000003f, 0x00000002, 0x00000015,
    0x00060041, 0x00000042, 0x00000043, 0x00000026, 0x00000015, 0x00000039, 0x0003003e, 0x00000043,
    0x00000041, 0x000100fd, 0x00010038,
};

vk::Pipeline makeReadTablePipeline(vk::Context& ctx) {
  VkDescriptorSetLayoutBinding b[2] = {
      {0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
      {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr}};
  VkDescriptorSetLayoutCreateInfo dl{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  dl.flags = VK_DESCRIPTOR_SET_LAYOUT_CREATE_PUSH_DESCRIPTOR_BIT_KHR;
  dl.bindingCount = 2;
  dl.pBindings = b;
  VkDescriptorSetLayout setLayout;
  VK_CHECK(vkCreateDescriptorSetLayout(ctx.device, &dl, nullptr, &setLayout));
  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, 16};
  VkPipelineLayoutCreateInfo pl{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  pl.setLayoutCount = 1;
  pl.pSetLayouts = &setLayout;
  pl.pushConstantRangeCount = 1;
  pl.pPushConstantRanges = &range;
  VkPipelineLayout layout;
  VK_CHECK(vkCreatePipelineLayout(ctx.device, &pl, nullptr, &layout));
  VkShaderModuleCreateInfo mi{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  mi.codeSize = sizeof kReadTableSpv;
  mi.pCode = kReadTableSpv;
  VkShaderModule module;
  VK_CHECK(vkCreateShaderModule(ctx.device, &mi, nullptr, &module));
  VkComputePipelineCreateInfo ci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  ci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO, nullptr, 0, VK_SHADER_STAGE_COMPUTE_BIT, module, "main", nullptr};
  ci.layout = layout;
  VkPipeline pipeline;
  VkResult r = vkCreateComputePipelines(ctx.device, VK_NULL_HANDLE, 1, &ci, nullptr, &pipeline);
  vkDestroyShaderModule(ctx.device, module, nullptr);
  VK_CHECK(r);
  return vk::Pipeline(ctx, pipeline, layout, setLayout, VK_PIPELINE_BIND_POINT_COMPUTE);
}

// The pre-integration table of a volume, texel (i, j, k) at i + nSf (j + nSb k) like buildPreintTableCpu.
std::vector<glm::vec4> readTable(vk::Context& ctx, const VolumeRenderer& volume) {
  glm::ivec3 n = volume.preintParams().resolution;
  size_t count = size_t(n.x) * size_t(n.y) * size_t(n.z);
  vk::Buffer out(ctx, VkDeviceSize(count * sizeof(glm::vec4)), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true, "table readback");
  vk::Pipeline pipeline = makeReadTablePipeline(ctx);
  VkSamplerCreateInfo si{VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO};
  si.magFilter = si.minFilter = VK_FILTER_NEAREST;
  si.addressModeU = si.addressModeV = si.addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE;
  VkSampler sampler;
  VK_CHECK(vkCreateSampler(ctx.device, &si, nullptr, &sampler));
  glm::ivec4 push(n, 0);
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    // The build's writes (an earlier submission) made visible to this compute read; layout unchanged.
    vk::imageBarrier(cmd, volume.preintTable(), VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                     VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                     VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
    vk::bindPipeline(ctx, cmd, pipeline,
                     {vk::Descriptor::sampledImage(sampler, volume.preintTable().view()),
                      vk::Descriptor::storageBuffer(out.handle())},
                     &push, sizeof push);
    vkCmdDispatch(cmd, uint32_t((n.x + 3) / 4), uint32_t((n.y + 3) / 4), uint32_t((n.z + 3) / 4));
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_HOST_BIT, VK_ACCESS_2_HOST_READ_BIT);
  });
  vkDestroySampler(ctx.device, sampler, nullptr);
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
  LatticeMesh mesh = boxMesh({10, 10, 10}, 0.1, [](int x, int y, int z) {
    double r2 = (x - 4.5) * (x - 4.5) + (y - 4.5) * (y - 4.5) + (z - 4.5) * (z - 4.5);
    float v = float(std::exp(-r2 / 10.0)) * (0.6f + 0.4f * test::hashNoise(x, y, z, 7));
    return v < 0.08f ? 0.0f : v;
  });
  TransferRGB e;
  e.knots = {0.0f, 0.3f, 0.6f, 1.0f};
  e.values = {glm::vec3(0.0f), glm::vec3(1.2f, 0.3f, 0.1f), glm::vec3(0.4f, 0.8f, 1.5f), glm::vec3(2.0f)};
  TransferScalar rho;
  rho.knots = {0.0f, 0.5f, 1.0f};
  rho.values = {0.0f, 2.0f, 8.0f};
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
    r1.renderFrame(inside, stats);
    ImageRGBA between = r1.readback();
    r1.renderFrame(s.camera, stats);
    ImageRGBA b = r1.readback();
    Renderer r2(*ctx, s, 32, 24, {mesh});
    r2.renderFrame(s.camera, stats);
    ImageRGBA c = r2.readback();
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
