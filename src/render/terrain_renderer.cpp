// Terrain and PCP fog: per frame the LOD mesh and one convex prism per fogged triangle (bottom =
// terrain + displace, top = bottom + thickness; its sides are vertical, so the 5 faces are planar).
#include "render/terrain_renderer.h"

#include "core/error.h"
#include "render/gpu_types.h"
#include "render/renderer.h"
#include "terrain/heightmap.h"

#include <cmath>
#include <cstring>

namespace nebel {
namespace {

struct FogPush {
  glm::vec4 emission;
};

struct PrismPlanes {
  glm::vec4 planes[5];
};

// Plane through p with unit normal n: (n, -n.p), inside where n.x + w <= 0.
glm::vec4 plane(const glm::dvec3& n, const glm::dvec3& p) { return glm::vec4(glm::vec3(n), float(-glm::dot(n, p))); }

}  // namespace

TerrainRenderer::TerrainRenderer(vk::Context& ctx, const SceneDesc& scene, VkFormat colorFormat, VkFormat depthFormat,
                                 int width, int height)
    : ctx_(ctx), terrain_(scene.terrain), fog_(scene.fog), fogEnabled_(scene.fog.enabled),
      linear_(ctx, VK_FILTER_LINEAR), nearest_(ctx, VK_FILTER_NEAREST) {
  heights_ = terrain_.procedural ? proceduralTerrain(terrain_.seed, terrain_.proceduralResolution)
                                 : readHeightMap(terrain_.heightMap);
  const HeightField& heights = heights_;
  HeightField fogMap;
  if (fogEnabled_)
    fogMap = fog_.procedural ? proceduralFogMap(heights, fog_.seed, std::max(heights.width, heights.height))
                             : readHeightMap(fog_.thicknessMap);
  lod_ = std::make_unique<TerrainLod>(heights, fogEnabled_ ? &fogMap : nullptr, terrain_, fogEnabled_ ? &fog_ : nullptr);

  if (!terrain_.texture.empty()) {
    ColorImage tex = readColorImage(terrain_.texture);
    std::vector<uint8_t> rgba(size_t(tex.w) * tex.h * 4);
    for (size_t i = 0; i < size_t(tex.w) * tex.h; ++i) {
      for (int c = 0; c < 3; ++c) rgba[i * 4 + c] = tex.rgb[i * 3 + c];
      rgba[i * 4 + 3] = 255;
    }
    texture_ = vk::uploadImage2D(ctx, VK_FORMAT_R8G8B8A8_SRGB, uint32_t(tex.w), uint32_t(tex.h), rgba.data(), rgba.size(),
                                 "terrain texture");
  } else {
    glm::vec4 albedo(terrain_.albedo, 1.0f);  // linear albedo: a 1x1 float texture
    texture_ = vk::uploadImage2D(ctx, VK_FORMAT_R32G32B32A32_SFLOAT, 1, 1, &albedo, sizeof albedo, "terrain albedo");
  }

  vk::GraphicsPipelineDesc t;
  t.vertexShader = "opaque.vert";
  t.fragmentShader = "terrain.frag";
  t.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
  t.vertexBindings = {{0, sizeof(gpu::OpaqueVertex), VK_VERTEX_INPUT_RATE_VERTEX}};
  t.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, position)},
                        {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, normal)},
                        {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, albedo)}};
  t.cullMode = VK_CULL_MODE_BACK_BIT;
  t.colorFormat = colorFormat;
  t.depthFormat = depthFormat;
  t.depthTest = true;
  t.depthWrite = true;
  terrainPipeline_ = vk::makeGraphicsPipeline(ctx, t);

  if (fogEnabled_) {
    vk::GraphicsPipelineDesc f;
    f.vertexShader = "fog.vert";
    f.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
    f.pushConstantBytes = sizeof(FogPush);
    f.vertexBindings = {{0, sizeof(glm::vec4), VK_VERTEX_INPUT_RATE_VERTEX}};
    f.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0}};
    f.colorFormat = colorFormat;
    f.depthFormat = depthFormat;
    if (fog_.method == FogMethod::PcpMultipass) {
      // Pass 1 draws every face into a float target of signed depths; pass 2 turns that into colour.
      fogDepth_ = vk::Image(ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R32G32_SFLOAT, {uint32_t(width), uint32_t(height), 1},
                            VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_ASPECT_COLOR_BIT,
                            "fog depths");
      f.fragmentShader = "fog_depth.frag";
      f.colorFormat = VK_FORMAT_R32G32_SFLOAT;
      f.cullMode = VK_CULL_MODE_NONE;
      f.blend = vk::Blend::AdditiveAll;
      fogPipeline_ = vk::makeGraphicsPipeline(ctx, f);
      vk::GraphicsPipelineDesc r;
      r.vertexShader = "fullscreen.vert";
      r.fragmentShader = "fog_resolve.frag";
      r.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
      r.pushConstantBytes = sizeof(FogPush);
      r.colorFormat = colorFormat;
      r.depthFormat = depthFormat;
      r.blend = vk::Blend::Additive;
      fogResolvePipeline_ = vk::makeGraphicsPipeline(ctx, r);
    } else {
      if (fog_.method == FogMethod::Pcp) f.bindings.push_back(VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
      f.fragmentShader = fog_.method == FogMethod::Mip ? "fog_mip.frag" : "fog_pcp.frag";
      f.cullMode = VK_CULL_MODE_FRONT_BIT;  // back faces: exactly one fragment per pixel ray through a convex prism
      f.blend = fog_.method == FogMethod::Mip ? vk::Blend::Max : vk::Blend::Additive;
      fogPipeline_ = vk::makeGraphicsPipeline(ctx, f);
    }
  }
}

void TerrainRenderer::ensureCapacity(vk::Buffer& buffer, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name) {
  if (buffer.handle() && buffer.size() >= bytes) return;
  // The previous frame has completed (one frame in flight), so the old buffer can go.
  buffer = vk::Buffer(ctx_, std::max<VkDeviceSize>(bytes + bytes / 2, 4096), usage, true, name);
}

std::array<glm::dvec4, 6> TerrainRenderer::planesOf(const Camera& camera) const {
  return frustumPlanes(camera.eye, camera.forward, camera.up, 2.0 * std::atan(camera.tanHalfFovY) * 180.0 / M_PI,
                       camera.aspect, camera.nearMetres, camera.farMetres);
}

void TerrainRenderer::prefetch(const Camera& next) {
  if (pending_.valid()) pending_.wait();
  pendingEye_ = next.eye;
  pendingPlanes_ = planesOf(next);
  // TerrainLod::build is const and deterministic: the mesh is the same as one built in prepare().
  pending_ = std::async(std::launch::async, [this, eye = pendingEye_, planes = pendingPlanes_] {
    return lod_->build(eye, planes, terrain_.lodRes);
  });
}

void TerrainRenderer::prepare(const Camera& camera, FrameStats& stats, bool measureLodError) {
  std::array<glm::dvec4, 6> planes = planesOf(camera);
  TerrainMesh mesh;
  if (pending_.valid()) {
    TerrainMesh prefetched = pending_.get();
    if (pendingEye_ == camera.eye && pendingPlanes_ == planes) mesh = std::move(prefetched);
    else mesh = lod_->build(camera.eye, planes, terrain_.lodRes);
  } else {
    mesh = lod_->build(camera.eye, planes, terrain_.lodRes);
  }
  size_t nv = mesh.positions.size();
  glm::dvec3 rel = mesh.origin - camera.eye;  // camera-relative, in double

  // Vertex normals: area-weighted face normals.
  std::vector<glm::dvec3> normals(nv, glm::dvec3(0.0));
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    glm::dvec3 n = glm::cross(glm::dvec3(mesh.positions[b] - mesh.positions[a]), glm::dvec3(mesh.positions[c] - mesh.positions[a]));
    normals[a] += n, normals[b] += n, normals[c] += n;
  }
  ensureCapacity(vertices_, std::max<size_t>(nv, 1) * sizeof(gpu::OpaqueVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, "terrain");
  auto* out = static_cast<gpu::OpaqueVertex*>(vertices_.mapped());
  for (size_t v = 0; v < nv; ++v) {
    glm::dvec3 n = glm::length(normals[v]) > 0 ? glm::normalize(normals[v]) : glm::dvec3(0, 1, 0);
    if (n.y < 0) n = -n;
    out[v].position = glm::vec4(glm::vec3(glm::dvec3(mesh.positions[v]) + rel), 1.0f);
    out[v].normal = glm::vec4(glm::vec3(n), 0.0f);
    out[v].albedo = glm::vec4(mesh.uv[v], 0.0f, 0.0f);
  }
  ensureCapacity(indices_, std::max<size_t>(mesh.indices.size(), 1) * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT, "terrain indices");
  std::memcpy(indices_.mapped(), mesh.indices.data(), mesh.indices.size() * 4);
  indexCount_ = uint32_t(mesh.indices.size());
  stats.triangles += mesh.triangleCount();
  if (measureLodError) {
    ScreenSpaceErrorStats e;
    screenSpaceError(mesh, heights_, terrain_, camera.eye, 2.0 * std::atan(camera.tanHalfFovY) * 180.0 / M_PI,
                     camera.height, &e);
    stats.lodErrorMeasured = true;
    stats.lodErrorMaxPixels = e.maxPixels;
    stats.lodErrorMeanPixels = e.meanPixels;
  }

  prismCount_ = 0;
  if (!fogEnabled_) return;
  // One prism per triangle with fog at any corner; its back faces drawn, its planes in a buffer.
  size_t tris = mesh.triangleCount();
  ensureCapacity(prismVertices_, std::max<size_t>(tris, 1) * 24 * sizeof(glm::vec4), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, "prisms");
  ensureCapacity(prismPlanes_, std::max<size_t>(tris, 1) * sizeof(PrismPlanes), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "prism planes");
  auto* pv = static_cast<glm::vec4*>(prismVertices_.mapped());
  auto* pp = static_cast<PrismPlanes*>(prismPlanes_.mapped());
  const glm::dvec3 up(0.0, 1.0, 0.0);
  for (size_t t = 0; t < tris; ++t) {
    uint32_t idx[3] = {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
    float f[3] = {mesh.fogThickness[idx[0]], mesh.fogThickness[idx[1]], mesh.fogThickness[idx[2]]};
    if (!(f[0] > 0.0f || f[1] > 0.0f || f[2] > 0.0f)) continue;
    glm::dvec3 lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = glm::dvec3(mesh.positions[idx[k]]) + rel + up * fog_.displaceMetres;
      hi[k] = lo[k] + up * double(std::max(f[k], 0.0f));
    }
    glm::dvec3 centre = (lo[0] + lo[1] + lo[2] + hi[0] + hi[1] + hi[2]) / 6.0;
    // Faces as (a, b, c) triangles; each oriented so its normal points away from the centre.
    const glm::dvec3* faces[8][3] = {{&lo[0], &lo[1], &lo[2]}, {&hi[0], &hi[1], &hi[2]},
                                     {&lo[0], &lo[1], &hi[1]}, {&lo[0], &hi[1], &hi[0]},
                                     {&lo[1], &lo[2], &hi[2]}, {&lo[1], &hi[2], &hi[1]},
                                     {&lo[2], &lo[0], &hi[0]}, {&lo[2], &hi[0], &hi[2]}};
    glm::vec4* v = pv + size_t(prismCount_) * 24;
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
    PrismPlanes& P = pp[prismCount_];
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
    ++prismCount_;
  }
  stats.prisms += prismCount_;
}

void TerrainRenderer::recordTerrain(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms) {
  if (indexCount_ == 0) return;
  vk::bindPipeline(ctx, cmd, terrainPipeline_,
                   {vk::Descriptor::uniformBuffer(frameUniforms), vk::Descriptor::sampledImage(linear_.handle(), texture_.view())});
  VkDeviceSize offset = 0;
  VkBuffer vb = vertices_.handle();
  vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
  vkCmdBindIndexBuffer(cmd, indices_.handle(), 0, VK_INDEX_TYPE_UINT32);
  vkCmdDrawIndexed(cmd, indexCount_, 1, 0, 0, 0);
}

void TerrainRenderer::recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color,
                                const vk::Image& depth) {
  FogPush push{glm::vec4(fog_.emission, 0.0f)};
  vk::Descriptor frame = vk::Descriptor::uniformBuffer(frameUniforms);
  vk::Descriptor opaqueDepth =
      vk::Descriptor::sampledImage(nearest_.handle(), depth.view(), VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL);
  VkDeviceSize offset = 0;
  VkBuffer vb = prismVertices_.handle();
  if (fog_.method == FogMethod::PcpMultipass) {
    // Pass 1: signed depths of all faces into the float target (last frame's contents discarded).
    vk::imageBarrier(cmd, fogDepth_, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
    VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
    vk::beginRendering(cmd, fogDepth_, &zero, depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
    if (prismCount_ > 0) {
      vk::bindPipeline(ctx, cmd, fogPipeline_, {frame, opaqueDepth});
      vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
      vkCmdDraw(cmd, prismCount_ * 24, 1, 0, 0);
    }
    vkCmdEndRendering(cmd);
    // Pass 2 samples what pass 1 accumulated.
    vk::imageBarrier(cmd, fogDepth_, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
    vk::beginRendering(cmd, color, nullptr, depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
    vk::bindPipeline(ctx, cmd, fogResolvePipeline_,
                     {frame, vk::Descriptor::sampledImage(nearest_.handle(), fogDepth_.view())}, &push, sizeof push);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    vkCmdEndRendering(cmd);
    return;
  }
  vk::beginRendering(cmd, color, nullptr, depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  if (prismCount_ > 0) {
    std::vector<vk::Descriptor> d = {frame, opaqueDepth};
    if (fog_.method == FogMethod::Pcp) d.push_back(vk::Descriptor::storageBuffer(prismPlanes_.handle()));
    vk::bindPipeline(ctx, cmd, fogPipeline_, d, &push, sizeof push);
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdDraw(cmd, prismCount_ * 24, 1, 0, 0);
  }
  vkCmdEndRendering(cmd);
}

}  // namespace nebel
