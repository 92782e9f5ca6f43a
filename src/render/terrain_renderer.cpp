// Terrain and fog. Each fog layer is drawn by the row of its method in kFogMethods below: the geometry
// prepare() builds for it on the CPU (src/terrain: prisms, their union's boundary surface, or tets),
// the pipeline made from the fog pipelines' common description, and where and how it is recorded
// (inside the fog pass's shared rendering of colour, as signed depths then a resolve, or by the
// layer's own VolumeRenderer in the volume stage). A new fog method is a row here and a shader.
#include "render/terrain_renderer.h"

#include "core/error.h"
#include "render/gpu_types.h"
#include "render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <span>

namespace nebel {
namespace {

using FogPush = gpu::FogPush;  // glsl/shared.h

// Method preintegrated: the l axis of the fog's table, and the most prisms a frame (x 3 tets, 80
// bytes each: 16 MiB of tet list and 31 MiB of fans at most; Yukon's view has ~3,500).
constexpr int kFogTableLTexels = 1024;
constexpr size_t kMaxPreintegratedPrisms = size_t(1) << 16;

// What prepare() builds for a layer each frame (src/terrain/fog_prisms.h, fog_tets.h).
enum class FogGeometry {
  Prisms,           // 24 vertices and 5 planes a prism (prismVertices_, prismPlanes_)
  BoundarySurface,  // the prisms' union's boundary, triangles (surfaceVertices_)
  Tets,             // 3 tets a prism, back to front, handed to the layer's VolumeRenderer
};

// Where a layer is recorded.
enum class FogStage {
  SharedRendering,  // in the fog pass, inside one rendering of colour with its neighbours of this stage
  SignedDepths,     // in the fog pass, renderings of its own: signed depths into fogDepth_, then a resolve
  VolumeEngine,     // by its own VolumeRenderer, after the fog pass (recordPreintegratedFog)
};

// What a fog-pass method's record function draws with: one layer's geometry and the method's pipeline.
struct FogDraw {
  vk::Context& ctx;
  VkCommandBuffer cmd;
  const vk::Descriptor& frame;        // the frame's uniforms
  const vk::Descriptor& opaqueDepth;  // the depth target, sampled
  const vk::Image& color;
  const vk::Image& depth;             // DEPTH_READ_ONLY_OPTIMAL
  const vk::Pipeline& pipeline;       // the method's
  VkBuffer vertices;                  // the layer's geometry: vertices [firstVertex, firstVertex + vertexCount)
  uint32_t firstVertex, vertexCount;
  VkBuffer prismPlanes;               // Prisms geometry: the planes of prism gl_VertexIndex / 24
  glm::vec3 emission;
  const VkRect2D* area;   // the scissor of every rendering (null: the whole image)
  // SignedDepths: the float target and the resolve.
  const vk::Image& fogDepth;
  const vk::Pipeline& resolve;
  VkSampler nearest;
};

struct FogMethodRow {
  FogMethod method;
  FogMethod withHaze;  // drawn instead when the scene has haze (itself, or a method that attenuates per segment)
  FogGeometry geometry;
  FogStage stage;
  // The method's pipeline from `common` (fog.vert, bindings frame + sampled depth, FogPush, one vec4
  // vertex attribute, back faces only, the colour and depth formats); null: none (VolumeEngine).
  void (*pipeline)(vk::GraphicsPipelineDesc& common, bool depthClampSupported);
  void (*record)(const FogDraw&);  // null: not in the fog pass (VolumeEngine)
};

void drawGeometry(const FogDraw& d) {
  VkDeviceSize offset = 0;
  vkCmdBindVertexBuffers(d.cmd, 0, 1, &d.vertices, &offset);
  vkCmdDraw(d.cmd, d.vertexCount, 1, d.firstVertex, 0);
}

// Pcp and pcp_multipass, pass 1 draws faces (pcp: the boundary's, pcp_multipass: every prism's) into a
// float target of signed depths. Faces beyond the far plane are drawn at a clamped depth (their fragments
// clip the segment at far), so fog straddling the far plane keeps its part before it (without the device
// feature that part is lost: the exit is clipped away); also faces nearer than `near`: fog_depth.frag
// clamps them to it.
void signedDepthPipeline(vk::GraphicsPipelineDesc& d, bool depthClampSupported) {
  d.fragmentShader = "fog_depth.frag";
  d.colorFormat = VK_FORMAT_R32G32_SFLOAT;
  d.cullMode = VK_CULL_MODE_NONE;
  d.blend = vk::Blend::AdditiveAll;
  d.depthClamp = depthClampSupported;
}

// Pass 1: signed depths of the layer's faces into the float target (earlier contents discarded);
// pass 2: colour += emission x the path length.
void recordSignedDepths(const FogDraw& d) {
  vk::imageBarrier(d.cmd, d.fogDepth, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
  vk::beginRendering(d.cmd, d.fogDepth, &zero, d.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  if (d.area) vkCmdSetScissor(d.cmd, 0, 1, d.area);
  vk::bindPipeline(d.ctx, d.cmd, d.pipeline, {d.frame, d.opaqueDepth});
  drawGeometry(d);
  vkCmdEndRendering(d.cmd);
  // Pass 2 samples what pass 1 accumulated.
  vk::imageBarrier(d.cmd, d.fogDepth, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                   VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  vk::beginRendering(d.cmd, d.color, nullptr, d.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  if (d.area) vkCmdSetScissor(d.cmd, 0, 1, d.area);
  FogPush push{glm::vec4(d.emission, 0.0f)};
  vk::bindPipeline(d.ctx, d.cmd, d.resolve, {d.frame, vk::Descriptor::sampledImage(d.nearest, d.fogDepth.view())}, &push,
                   sizeof push);
  vkCmdDraw(d.cmd, 3, 1, 0, 0);
  vkCmdEndRendering(d.cmd);
}

// Pcp_prisms: each prism's back face intersects the pixel's ray with the prism's 5 planes (which the
// vertex shader reads: fragments get them flat); clamped depth as for the signed depths.
void planesPipeline(vk::GraphicsPipelineDesc& p, bool depthClampSupported) {
  p.bindings.push_back(VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
  p.vertexShader = "fog_pcp.vert";
  p.fragmentShader = "fog_pcp.frag";
  p.blend = vk::Blend::AdditiveAll;  // alpha: the slices' depth moments (the frame's: 0, its alpha kept)
  p.depthClamp = depthClampSupported;
}

void recordWithPlanes(const FogDraw& d) {
  FogPush push{glm::vec4(d.emission, 0.0f)};
  vk::bindPipeline(d.ctx, d.cmd, d.pipeline, {d.frame, d.opaqueDepth, vk::Descriptor::storageBuffer(d.prismPlanes)}, &push,
                   sizeof push);
  drawGeometry(d);
}

void mipPipeline(vk::GraphicsPipelineDesc& m, bool) {
  m.fragmentShader = "fog_mip.frag";
  m.blend = vk::Blend::Max;
}

void recordPlain(const FogDraw& d) {
  FogPush push{glm::vec4(d.emission, 0.0f)};
  vk::bindPipeline(d.ctx, d.cmd, d.pipeline, {d.frame, d.opaqueDepth}, &push, sizeof push);
  drawGeometry(d);
}

// One row per FogMethod, in its order. With haze, pcp and pcp_multipass layers are drawn per prism: their
// segments are attenuated by the haze in front of them, which a sum of depths cannot do.
constexpr FogMethodRow kFogMethods[] = {
    {FogMethod::Pcp, FogMethod::PcpPrisms, FogGeometry::BoundarySurface, FogStage::SignedDepths, signedDepthPipeline,
     recordSignedDepths},
    {FogMethod::PcpPrisms, FogMethod::PcpPrisms, FogGeometry::Prisms, FogStage::SharedRendering, planesPipeline,
     recordWithPlanes},
    {FogMethod::PcpMultipass, FogMethod::PcpPrisms, FogGeometry::Prisms, FogStage::SignedDepths, signedDepthPipeline,
     recordSignedDepths},
    {FogMethod::Mip, FogMethod::Mip, FogGeometry::Prisms, FogStage::SharedRendering, mipPipeline, recordPlain},
    {FogMethod::Preintegrated, FogMethod::Preintegrated, FogGeometry::Tets, FogStage::VolumeEngine, nullptr, nullptr},
};
constexpr size_t kFogMethodCount = std::size(kFogMethods);

constexpr bool rowsInEnumOrder() {
  for (size_t i = 0; i < kFogMethodCount; ++i)
    if (size_t(kFogMethods[i].method) != i) return false;
  return true;
}
static_assert(rowsInEnumOrder(), "kFogMethods: one row per FogMethod, in its order");

const FogMethodRow& rowOf(FogMethod m) {
  NEBEL_CHECK(size_t(m) < kFogMethodCount, "fog method {} has no row", int(m));
  return kFogMethods[size_t(m)];
}

// pcp and pcp_multipass: per pixel (sum of signed depths, sum of signs), RG32F. The only size-dependent
// image.
constexpr VkFormat kFogDepthFormat = VK_FORMAT_R32G32_SFLOAT;
vk::Image fogDepthTarget(vk::Context& ctx, int width, int height) {
  return vk::Image(ctx, VK_IMAGE_TYPE_2D, kFogDepthFormat, {uint32_t(width), uint32_t(height), 1},
                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_ASPECT_COLOR_BIT,
                   "fog depths");
}

}  // namespace

TerrainRenderer::TerrainRenderer(vk::Context& ctx, const SceneDesc& scene, std::shared_ptr<const TerrainData> data,
                                 VkFormat colorFormat, VkFormat depthFormat, int width, int height)
    : ctx_(ctx),
      terrain_(scene.terrain),
      data_(std::move(data)),
      linear_(ctx, VK_FILTER_LINEAR),
      nearest_(ctx, VK_FILTER_NEAREST),
      haze_(scene.haze.enabled && scene.haze.density > 0.0) {
  NEBEL_CHECK(data_ && data_->lod, "no terrain data");
  // The data's fog layers are the scene's: the ground fog first, then fog.layers.
  const bool ground = scene.fog.hasGround();
  const size_t sceneLayers = (ground ? 1 : 0) + (scene.fog.enabled ? scene.fog.layers.size() : 0);
  NEBEL_CHECK(data_->fogLayers.size() == sceneLayers, "terrain data with {} fog layers for a scene with {}",
              data_->fogLayers.size(), sceneLayers);
  for (size_t i = 0; i < sceneLayers; ++i) {
    const FogLayerData& d = data_->fogLayers[i];
    const bool isGround = ground && i == 0;
    const FogLayerDesc& desc = isGround ? scene.fog : scene.fog.layers[i - (ground ? 1 : 0)];
    NEBEL_CHECK((d.lod == nullptr) == isGround && d.name == (isGround ? std::string("ground") : desc.name),
                "terrain data's fog layer {} '{}' is not the scene's", i, d.name);
    FogLayer l;
    l.desc = desc;
    l.name = d.name;
    l.lod = d.lod.get();
    l.lodRes = isGround ? terrain_.lodRes : terrain_.lodRes * desc.lodResFactor;
    l.thicknessMaxMetres = d.thicknessMaxMetres;
    l.drawn = haze_ ? rowOf(desc.method).withHaze : desc.method;
    layers_.push_back(std::move(l));
  }

  const TerrainTexture& tex = data_->texture;
  if (!tex.rgba.empty()) {
    // Here the key and the file are known: vk::Image's own check would name only the allocation.
    vk::checkImageFits(ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R8G8B8A8_SRGB, {tex.width, tex.height, 1},
                       VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                       fmt::format("terrain.texture: {}", scene.terrain.texture.string()));
    texture_ = vk::uploadImage2D(ctx, VK_FORMAT_R8G8B8A8_SRGB, tex.width, tex.height, tex.rgba.data(), tex.rgba.size(),
                                 "terrain texture");
  } else {
    glm::vec4 albedo(terrain_.albedo, 1.0f);  // linear albedo: a 1x1 float texture
    texture_ = vk::uploadImage2D(ctx, VK_FORMAT_R32G32B32A32_SFLOAT, 1, 1, &albedo, sizeof albedo, "terrain albedo");
  }
  // The terrain's shadow: the sun's horizon over its grid (terrain/sun_horizon.h), once; none without a
  // sun, with the sun overhead or with terrain.shadows off (a 1 x 1 stand-in, never read: the frame's
  // terrainShadowParams.z is 0).
  if (scene.sun.enabled && scene.terrain.shadows) horizon_ = sunHorizon(*data_->lod, glm::dvec3(scene.sun.direction));
  if (!horizon_.empty()) {
    const uint32_t S = uint32_t(horizon_.size);
    vk::checkImageFits(ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R32G32_SFLOAT, {S, S, 1},
                       VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "terrain shadows (terrain.shadows)");
    horizonImage_ = vk::uploadImage2D(ctx, VK_FORMAT_R32G32_SFLOAT, S, S, horizon_.texels.data(),
                                      horizon_.texels.size() * sizeof(glm::vec2), "sun horizon");
  } else {
    const glm::vec2 none(kSunHorizonNone, 0.0f);
    horizonImage_ = vk::uploadImage2D(ctx, VK_FORMAT_R32G32_SFLOAT, 1, 1, &none, sizeof none, "sun horizon");
  }

  vk::GraphicsPipelineDesc t;
  t.vertexShader = "opaque.vert";
  t.fragmentShader = "terrain.frag";
  t.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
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
  makeFogPipelines(scene, colorFormat, depthFormat, width, height);
}

void TerrainRenderer::makeFogPipelines(const SceneDesc& scene, VkFormat colorFormat, VkFormat depthFormat, int width,
                                       int height) {
  // Volume-engine layers: a homogeneous medium. A segment in one tet is at most the diameter of its
  // prism: within the map's diagonal and the thickest fog. The table's s axes are constant (every vertex
  // has s = 1): 2 texels each; the l axis gets 1024 (the closed form's error from its interpolation is
  // stated in tests/gpu/test_fog.cpp).
  QualityDesc fogQuality = scene.quality;
  fogQuality.preintTable = {2, 2, kFogTableLTexels};  // precision and l axis as the scene asks
  for (FogLayer& l : layers_) {
    if (rowOf(l.drawn).stage != FogStage::VolumeEngine) continue;
    HomogeneousMedium medium;
    medium.emission = l.desc.emission;
    medium.absorption = l.desc.absorption;
    medium.longestSegmentMetres =
        std::hypot(terrain_.sizeMetres.x, terrain_.sizeMetres.y, std::max(l.thicknessMaxMetres, 1e-3));
    size_t fullTriangles = (l.lod ? *l.lod : *data_->lod).fullResolutionTriangles();
    medium.maxTets = uint32_t(3 * std::min<size_t>(fullTriangles, kMaxPreintegratedPrisms));
    medium.label = "fog layer " + l.name;
    // It mixes with the haze, and with the PCP fog in front of it (the fog slices: Renderer's media box
    // holds these layers' boxes).
    l.volume = std::make_unique<VolumeRenderer>(ctx_, medium, fogQuality, true, "fog ", haze_ || hasFogPassLayers());
  }
  // The fog-pass methods' pipelines, one for each method a layer draws.
  vk::GraphicsPipelineDesc common;
  common.vertexShader = "fog.vert";
  common.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
  common.pushConstantBytes = sizeof(FogPush);
  common.vertexBindings = {{0, sizeof(glm::vec4), VK_VERTEX_INPUT_RATE_VERTEX}};
  common.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0}};
  common.colorFormat = colorFormat;
  common.depthFormat = depthFormat;
  common.cullMode = VK_CULL_MODE_FRONT_BIT;  // back faces: exactly one fragment per pixel ray through a convex prism
  fogPipelines_.resize(kFogMethodCount);
  fogFrontPipelines_.resize(kFogMethodCount);
  // With volumes or preintegrated layers the fog-pass layers are also drawn in slices (Renderer: fog
  // slices, the media box): in front of the box by each layer's method (NEBEL_FOG_SLICE_FRONT, a
  // specialization constant), and inside its depth range every one by its prisms (fog_pcp_slices.frag:
  // the parts of a prism's segment in each part of the range, and their depth moments), in one pass
  // into all the parts' targets.
  slices_ = !scene.volumes.empty() || std::any_of(layers_.begin(), layers_.end(), [](const FogLayer& l) {
    return rowOf(l.drawn).stage == FogStage::VolumeEngine;
  });
  if (slices_ && hasFogPassLayers()) {
    vk::GraphicsPipelineDesc d = common;
    planesPipeline(d, ctx_.depthClampSupported);
    d.fragmentShader = "fog_pcp_slices.frag";
    d.colorFormat = colorFormat;
    d.colorAttachments = NEBEL_FOG_MID_SLICES + 1;
    fogSlicesPipeline_ = vk::makeGraphicsPipeline(ctx_, d);
  }
  bool signedDepths = false;
  for (const FogLayer& l : layers_) {
    const FogMethodRow& row = rowOf(l.drawn);
    vk::Pipeline& p = fogPipelines_[size_t(row.method)];
    if (!row.pipeline || p.handle()) continue;
    vk::GraphicsPipelineDesc d = common;
    row.pipeline(d, ctx_.depthClampSupported);
    p = vk::makeGraphicsPipeline(ctx_, d);
    signedDepths = signedDepths || row.stage == FogStage::SignedDepths;
    if (slices_ && row.method != FogMethod::Mip) {  // a maximum mixes with nothing: not in the slices
      d.fragmentConstants = {uint32_t(NEBEL_FOG_SLICE_FRONT)};
      fogFrontPipelines_[size_t(row.method)] = vk::makeGraphicsPipeline(ctx_, d);
    }
  }
  if (signedDepths) {
    fogDepth_ = fogDepthTarget(ctx_, width, height);
    vk::GraphicsPipelineDesc r;
    r.vertexShader = "fullscreen.vert";
    r.fragmentShader = "fog_resolve.frag";
    r.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
    r.pushConstantBytes = sizeof(FogPush);
    r.colorFormat = colorFormat;
    r.depthFormat = depthFormat;
    r.blend = vk::Blend::Additive;
    fogResolvePipeline_ = vk::makeGraphicsPipeline(ctx_, r);
  }
}

uint32_t TerrainRenderer::prismCount() const {
  uint32_t n = 0;
  for (const FogLayer& l : layers_) n += l.prismCount;
  return n;
}

void TerrainRenderer::ensureCapacity(vk::Buffer& buffer, VkDeviceSize bytes, VkBufferUsageFlags usage, const char* name) {
  if (buffer.handle() && buffer.size() >= bytes) return;
  // The previous frame has completed (one frame in flight), so the old buffer can go.
  buffer = vk::Buffer(ctx_, std::max<VkDeviceSize>(bytes + bytes / 2, 4096), usage, true, name);
}

TerrainRenderer::FrameMeshes TerrainRenderer::buildMeshes(const glm::dvec3& eye,
                                                          const std::array<glm::dvec4, 6>& planes) const {
  // TerrainLod::build is const and deterministic: the same meshes on a worker thread or here.
  FrameMeshes m;
  m.terrain = data_->lod->build(eye, planes, terrain_.lodRes);
  m.layers.resize(layers_.size());
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].lod) m.layers[i] = layers_[i].lod->build(eye, planes, layers_[i].lodRes);
  return m;
}

void TerrainRenderer::prefetch(const Camera& next) {
  if (pending_.valid()) pending_.wait();
  pendingEye_ = next.eye;
  pendingPlanes_ = next.frustumPlanes();
  pending_ = std::async(std::launch::async, [this, eye = pendingEye_, planes = pendingPlanes_] { return buildMeshes(eye, planes); });
}

void TerrainRenderer::resize(int width, int height) {
  if (fogDepth_.handle()) fogDepth_ = fogDepthTarget(ctx_, width, height);
}

void TerrainRenderer::prepare(const Camera& camera, FrameStats& stats, bool measureLodError) {
  std::array<glm::dvec4, 6> planes = camera.frustumPlanes();
  FrameMeshes meshes;
  if (pending_.valid()) {
    FrameMeshes prefetched = pending_.get();
    if (pendingEye_ == camera.eye && pendingPlanes_ == planes) meshes = std::move(prefetched);
    else meshes = buildMeshes(camera.eye, planes);
  } else {
    meshes = buildMeshes(camera.eye, planes);
  }
  uploadTerrainMesh(meshes.terrain, camera, stats, measureLodError);
  if (!layers_.empty()) buildFogGeometry(meshes, camera, stats);
}

void TerrainRenderer::uploadTerrainMesh(const TerrainMesh& mesh, const Camera& camera, FrameStats& stats,
                                        bool measureLodError) {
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
  if (!mesh.indices.empty())  // all culled: nothing to copy (memcpy from an empty vector's null data is UB)
    std::memcpy(indices_.mapped(), mesh.indices.data(), mesh.indices.size() * 4);
  indexCount_ = uint32_t(mesh.indices.size());
  stats.triangles += mesh.triangleCount();  // the layers' base meshes are not drawn: not counted
  if (measureLodError) {
    ScreenSpaceErrorStats e;
    screenSpaceError(mesh, data_->heights, terrain_, camera.eye, camera.fovYDeg(), camera.height, &e);
    stats.lodErrorMeasured = true;
    stats.lodErrorMaxPixels = e.maxPixels;
    stats.lodErrorMeanPixels = e.meanPixels;
  }
}

void TerrainRenderer::buildFogGeometry(const FrameMeshes& meshes, const Camera& camera, FrameStats& stats) {
  auto meshOf = [&](size_t i) -> const TerrainMesh& { return layers_[i].lod ? meshes.layers[i] : meshes.terrain; };
  // Prisms: one per triangle with fog at any corner, every such layer's in one buffer (its faces, and
  // its planes in a second), each layer a range of it; boundary surfaces in a third. The fog slices draw
  // every fog-pass layer but mip by its prisms (recordFogSlices): a boundary surface's layer then has
  // its prisms too.
  auto slicePrisms = [&](const FogLayer& l) {
    return slices_ && slicesInside_ && rowOf(l.drawn).stage != FogStage::VolumeEngine && l.drawn != FogMethod::Mip;
  };
  size_t tris = 0;
  for (size_t i = 0; i < layers_.size(); ++i)
    if (rowOf(layers_[i].drawn).geometry == FogGeometry::Prisms || slicePrisms(layers_[i])) tris += meshOf(i).triangleCount();
  if (tris > 0) {
    ensureCapacity(prismVertices_, tris * kPrismVertices * sizeof(glm::vec4), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, "prisms");
    ensureCapacity(prismPlanes_, tris * sizeof(PrismPlanes), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "prism planes");
  }
  surfaceScratch_.clear();
  uint32_t nextPrism = 0;
  for (size_t i = 0; i < layers_.size(); ++i) {
    FogLayer& l = layers_[i];
    const TerrainMesh& m = meshOf(i);
    const glm::dvec3 rel = m.origin - camera.eye;
    // This layer's prisms into the next range of the prism buffers: their vertex range.
    auto appendPrisms = [&](uint32_t& first, uint32_t& count) {
      std::span<glm::vec4> vertices(static_cast<glm::vec4*>(prismVertices_.mapped()) + size_t(nextPrism) * kPrismVertices,
                                    (tris - nextPrism) * kPrismVertices);
      std::span<PrismPlanes> planes(static_cast<PrismPlanes*>(prismPlanes_.mapped()) + nextPrism, tris - nextPrism);
      const uint32_t prisms = writePrisms(m, rel, l.desc.displaceMetres, vertices, planes);
      first = nextPrism * kPrismVertices;
      count = prisms * kPrismVertices;
      nextPrism += prisms;
      return prisms;
    };
    l.sliceFirstVertex = l.sliceVertexCount = 0;
    switch (rowOf(l.drawn).geometry) {
      case FogGeometry::Prisms:
        l.prismCount = appendPrisms(l.firstVertex, l.vertexCount);
        if (slicePrisms(l)) l.sliceFirstVertex = l.firstVertex, l.sliceVertexCount = l.vertexCount;
        break;
      case FogGeometry::BoundarySurface:
        l.firstVertex = uint32_t(surfaceScratch_.size());
        l.prismCount = appendBoundarySurface(m, rel, l.desc.displaceMetres, surfaceScratch_, edgeScratch_);
        l.vertexCount = uint32_t(surfaceScratch_.size()) - l.firstVertex;
        if (slicePrisms(l)) appendPrisms(l.sliceFirstVertex, l.sliceVertexCount);
        break;
      case FogGeometry::Tets:
        l.prismCount = fogTetsBackToFront(m, rel, l.desc.displaceMetres, tetScratch_);
        l.volume->setExplicitTets(tetScratch_);
        stats.tets += tetScratch_.size();
        break;
    }
    stats.prisms += l.prismCount;
    stats.fogLayerPrisms.emplace_back(l.name, l.prismCount);
  }
  if (!surfaceScratch_.empty()) {
    ensureCapacity(surfaceVertices_, surfaceScratch_.size() * sizeof(glm::vec4), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
                   "fog surfaces");
    std::memcpy(surfaceVertices_.mapped(), surfaceScratch_.data(), surfaceScratch_.size() * sizeof(glm::vec4));
  }
}

void TerrainRenderer::recordTerrain(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms,
                                    const vk::Descriptor& volumeShadow, const vk::Descriptor& skyShadow) {
  if (indexCount_ == 0) return;
  vk::bindPipeline(ctx, cmd, terrainPipeline_,
                   {vk::Descriptor::uniformBuffer(frameUniforms), vk::Descriptor::sampledImage(linear_.handle(), texture_.view()),
                    vk::Descriptor::sampledImage(linear_.handle(), horizonImage_.view()), volumeShadow, skyShadow});
  VkDeviceSize offset = 0;
  VkBuffer vb = vertices_.handle();
  vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
  vkCmdBindIndexBuffer(cmd, indices_.handle(), 0, VK_INDEX_TYPE_UINT32);
  vkCmdDrawIndexed(cmd, indexCount_, 1, 0, 0, 0);
}

void TerrainRenderer::recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color,
                                const vk::Image& depth, bool front, const VkRect2D* area) {
  vk::Descriptor frame = vk::Descriptor::uniformBuffer(frameUniforms);
  vk::Descriptor opaqueDepth =
      vk::Descriptor::sampledImage(nearest_.handle(), depth.view(), VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL);
  // Shared-rendering layers draw inside one rendering of `color`; a signed-depth layer ends it. A later
  // rendering's blending reads what an earlier one wrote: a barrier between them.
  bool open = false, written = false;
  auto colorWritten = [&] {
    if (written) vk::colorFeedbackBarrier(cmd);
  };
  for (const FogLayer& l : layers_) {
    const FogMethodRow& row = rowOf(l.drawn);
    if (l.prismCount == 0 || row.stage == FogStage::VolumeEngine) continue;  // nothing to add, or not here
    if (front && row.method == FogMethod::Mip) continue;  // a maximum mixes with nothing
    const VkBuffer vertices =
        row.geometry == FogGeometry::BoundarySurface ? surfaceVertices_.handle() : prismVertices_.handle();
    const FogDraw draw{.ctx = ctx,
                       .cmd = cmd,
                       .frame = frame,
                       .opaqueDepth = opaqueDepth,
                       .color = color,
                       .depth = depth,
                       .pipeline = front ? fogFrontPipelines_[size_t(row.method)] : fogPipelines_[size_t(row.method)],
                       .vertices = vertices,
                       .firstVertex = l.firstVertex,
                       .vertexCount = l.vertexCount,
                       .prismPlanes = prismPlanes_.handle(),
                       .emission = l.desc.emission,
                       .area = area,
                       .fogDepth = fogDepth_,
                       .resolve = fogResolvePipeline_,
                       .nearest = nearest_.handle()};
    if (row.stage == FogStage::SignedDepths) {
      if (open) vkCmdEndRendering(cmd), open = false, written = true;
      colorWritten();
      row.record(draw);
      written = true;
      continue;
    }
    if (!open) {
      colorWritten();
      vk::beginRendering(cmd, color, nullptr, depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
      if (area) vkCmdSetScissor(cmd, 0, 1, area);
      open = true;
    }
    row.record(draw);
  }
  if (open) vkCmdEndRendering(cmd);
}

void TerrainRenderer::recordFogSlices(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& depth,
                                      const VkRect2D& area) {
  if (!fogSlicesPipeline_.handle()) return;  // no fog-pass layer
  const vk::Descriptor frame = vk::Descriptor::uniformBuffer(frameUniforms);
  const vk::Descriptor opaqueDepth =
      vk::Descriptor::sampledImage(nearest_.handle(), depth.view(), VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL);
  vkCmdSetScissor(cmd, 0, 1, &area);
  for (const FogLayer& l : layers_) {
    if (l.sliceVertexCount == 0) continue;
    FogPush push{glm::vec4(l.desc.emission, 0.0f)};
    vk::bindPipeline(ctx, cmd, fogSlicesPipeline_, {frame, opaqueDepth, vk::Descriptor::storageBuffer(prismPlanes_.handle())},
                     &push, sizeof push);
    VkDeviceSize offset = 0;
    VkBuffer vb = prismVertices_.handle();
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdDraw(cmd, l.sliceVertexCount, 1, l.sliceFirstVertex, 0);
  }
}

glm::dvec2 TerrainRenderer::fogPassHeightRange() const {
  glm::dvec2 r(std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest());
  for (const FogLayer& l : layers_) {
    if (rowOf(l.drawn).stage == FogStage::VolumeEngine) continue;
    const glm::dvec2 h = (l.lod ? l.lod : data_->lod.get())->fogHeightRange() + l.desc.displaceMetres;
    r = glm::dvec2(std::min(r.x, h.x), std::max(r.y, h.y));
  }
  return r;
}

void TerrainRenderer::shadowUniforms(const Camera& camera, gpu::FrameUniforms& f) const {
  if (horizon_.empty()) return;
  f.terrainShadow = glm::vec4(float(horizon_.origin.x - camera.eye.x), float(horizon_.origin.y - camera.eye.z),
                              float(1.0 / horizon_.spacing.x), float(1.0 / horizon_.spacing.y));
  f.terrainShadowParams = glm::vec4(float(horizon_.size), 0.0f, 1.0f, 0.0f);
}

bool TerrainRenderer::hasFogPassLayers() const {
  return std::any_of(layers_.begin(), layers_.end(),
                     [](const FogLayer& l) { return rowOf(l.drawn).stage != FogStage::VolumeEngine; });
}

std::vector<TerrainRenderer::EngineLayer> TerrainRenderer::engineLayers(bool all) const {
  std::vector<EngineLayer> out;
  for (const FogLayer& l : layers_) {
    if (rowOf(l.drawn).stage != FogStage::VolumeEngine || (l.prismCount == 0 && !all)) continue;
    const glm::dvec2 h = (l.lod ? l.lod : data_->lod.get())->fogHeightRange() + l.desc.displaceMetres;
    const glm::dvec2 half = 0.5 * glm::dvec2(terrain_.sizeMetres);
    out.push_back({l.volume.get(), glm::dvec3(-half.x, h.x, -half.y), glm::dvec3(half.x, h.y, half.y)});
  }
  return out;
}

bool TerrainRenderer::recordPreintegratedFog(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                                             vk::PassTimer& timer) {
  bool drawn = false;
  for (const FogLayer& l : layers_) {
    if (rowOf(l.drawn).stage != FogStage::VolumeEngine || l.prismCount == 0) continue;
    if (drawn) vk::colorFeedbackBarrier(cmd);  // this layer's blending reads what the previous one wrote
    l.volume->record(cmd, camera, targets, timer);
    drawn = true;
  }
  return drawn;
}

}  // namespace nebel
