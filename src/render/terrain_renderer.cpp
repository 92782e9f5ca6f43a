// Terrain and PCP fog: per frame the LOD meshes and one convex prism per fogged triangle of each fog
// layer's mesh (bottom = base + displace, top = bottom + thickness; its sides are vertical, so the 5
// faces are planar). The ground fog's base is the terrain mesh; an extra layer's is its own LOD mesh.
// Method pcp draws only the boundary of the prisms' union: the path length in a closed solid is the
// sum over its boundary crossings of +depth (exits) and -depth (entries), so the walls two prisms share
// (which cancel) and every prism's own faces need not be drawn: 2 triangles a prism instead of 8.
#include "render/terrain_renderer.h"

#include "core/error.h"
#include "render/gpu_types.h"
#include "render/renderer.h"
#include "terrain/fog_tets.h"
#include "terrain/heightmap.h"

#include <algorithm>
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

// Method preintegrated: the l axis of the fog's table, and the most prisms a frame (x 3 tets, 80
// bytes each: 16 MiB of tet list and 31 MiB of fans at most; Yukon's view has ~3,500).
constexpr int kFogTableLTexels = 1024;
constexpr size_t kMaxPreintegratedPrisms = size_t(1) << 16;

double maxThickness(const HeightField& map, const FogLayerDesc& d) {
  float m = 0.0f;
  for (float v : map.values) m = std::max(m, v);
  return double(m) * d.thicknessScale;
}

// Plane through p with unit normal n: (n, -n.p), inside where n.x + w <= 0.
glm::vec4 plane(const glm::dvec3& n, const glm::dvec3& p) { return glm::vec4(glm::vec3(n), float(-glm::dot(n, p))); }

// pcp and pcp_multipass: per pixel (sum of signed depths, sum of signs); the only size-dependent image.
vk::Image fogDepthTarget(vk::Context& ctx, int width, int height) {
  return vk::Image(ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R32G32_SFLOAT, {uint32_t(width), uint32_t(height), 1},
                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_ASPECT_COLOR_BIT, "fog depths");
}

}  // namespace

TerrainRenderer::TerrainRenderer(vk::Context& ctx, const SceneDesc& scene, VkFormat colorFormat, VkFormat depthFormat,
                                 int width, int height)
    : ctx_(ctx),
      terrain_(scene.terrain),
      linear_(ctx, VK_FILTER_LINEAR),
      nearest_(ctx, VK_FILTER_NEAREST),
      haze_(scene.haze.enabled && scene.haze.density > 0.0) {
  heights_ = terrain_.procedural ? proceduralTerrain(terrain_.seed, terrain_.proceduralResolution)
                                 : readHeightMap(terrain_.heightMap);
  const HeightField& heights = heights_;
  auto thicknessOf = [](const FogLayerDesc& f, const HeightField& base) {
    return f.procedural ? proceduralFogMap(base, f.seed, std::max(base.width, base.height)) : readHeightMap(f.thicknessMap);
  };
  // The ground fog: its roughness merged into the terrain's own LOD, its prisms on the terrain mesh.
  const bool ground = scene.fog.hasGround();
  HeightField fogMap;
  if (ground) {
    fogMap = thicknessOf(scene.fog, heights);
    FogLayer g;
    g.thicknessMaxMetres = maxThickness(fogMap, scene.fog);
    g.desc = scene.fog;
    g.name = "ground";
    g.lodRes = terrain_.lodRes;
    layers_.push_back(std::move(g));
  }
  lod_ = std::make_unique<TerrainLod>(heights, ground ? &fogMap : nullptr, terrain_, ground ? &scene.fog : nullptr);
  // Extra layers: each its own LOD over its base (the terrain's map or its own), spanning the terrain.
  if (scene.fog.enabled) {
    for (const FogLayerDesc& d : scene.fog.layers) {
      FogLayer l;
      l.desc = d;
      l.name = d.name;
      l.lodRes = terrain_.lodRes * d.lodResFactor;
      TerrainDesc base = terrain_;
      HeightField own;
      if (!d.baseIsTerrain) {
        own = readHeightMap(d.baseHeightMap);
        base.heightMap = d.baseHeightMap;
        base.heightScale = d.baseHeightScale;
        base.procedural = false;
      }
      const HeightField& baseHeights = d.baseIsTerrain ? heights : own;
      HeightField thickness = thicknessOf(d, baseHeights);
      l.thicknessMaxMetres = maxThickness(thickness, d);
      l.lod = std::make_unique<TerrainLod>(baseHeights, &thickness, base, &d);
      layers_.push_back(std::move(l));
    }
  }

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

  // The fog pipelines of the methods the layers use, one each. With haze, pcp layers are drawn per
  // prism: their segments are attenuated by the haze in front of them, which a sum of depths cannot do.
  for (FogLayer& l : layers_) l.drawn = l.desc.method == FogMethod::Pcp && haze_ ? FogMethod::PcpPrisms : l.desc.method;
  auto uses = [&](FogMethod m) {
    return std::any_of(layers_.begin(), layers_.end(), [&](const FogLayer& l) { return l.drawn == m; });
  };
  // Preintegrated layers: a homogeneous medium in the volume engine. A segment in one tet is at most the
  // diameter of its prism: within the map's diagonal and the thickest fog. The table's s axes are
  // constant (every vertex has s = 1): 2 texels each; the l axis gets 1024 (the closed form's error
  // from its interpolation is stated in tests/gpu/test_fog.cpp).
  QualityDesc fogQuality = scene.quality;
  fogQuality.preintTable = {2, 2, kFogTableLTexels};  // precision and l axis as the scene asks
  for (FogLayer& l : layers_) {
    if (l.drawn != FogMethod::Preintegrated) continue;
    HomogeneousMedium medium;
    medium.emission = l.desc.emission;
    medium.absorption = l.desc.absorption;
    medium.longestSegmentMetres =
        std::hypot(terrain_.sizeMetres.x, terrain_.sizeMetres.y, std::max(l.thicknessMaxMetres, 1e-3));
    size_t fullTriangles = (l.lod ? *l.lod : *lod_).fullResolutionTriangles();
    medium.maxTets = uint32_t(3 * std::min<size_t>(fullTriangles, kMaxPreintegratedPrisms));
    medium.label = "fog layer " + l.name;
    l.volume = std::make_unique<VolumeRenderer>(ctx, medium, fogQuality, true, "fog ");
  }
  vk::GraphicsPipelineDesc f;
  f.vertexShader = "fog.vert";
  f.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
  f.pushConstantBytes = sizeof(FogPush);
  f.vertexBindings = {{0, sizeof(glm::vec4), VK_VERTEX_INPUT_RATE_VERTEX}};
  f.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0}};
  f.colorFormat = colorFormat;
  f.depthFormat = depthFormat;
  f.cullMode = VK_CULL_MODE_FRONT_BIT;  // back faces: exactly one fragment per pixel ray through a convex prism
  // pcp forms: faces beyond the far plane are drawn at a clamped depth (their fragments clip the
  // segment at far), so fog straddling the far plane keeps its part before it (without the device
  // feature that part is lost: the exit is clipped away).
  const bool clampDepth = ctx.depthClampSupported;
  if (uses(FogMethod::PcpPrisms)) {
    vk::GraphicsPipelineDesc p = f;
    p.bindings.push_back(VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    p.vertexShader = "fog_pcp.vert";  // reads the planes: fragments get them flat
    p.fragmentShader = "fog_pcp.frag";
    p.blend = vk::Blend::Additive;
    p.depthClamp = clampDepth;
    fogPcpPipeline_ = vk::makeGraphicsPipeline(ctx, p);
  }
  if (uses(FogMethod::Mip)) {
    vk::GraphicsPipelineDesc m = f;
    m.fragmentShader = "fog_mip.frag";
    m.blend = vk::Blend::Max;
    fogMipPipeline_ = vk::makeGraphicsPipeline(ctx, m);
  }
  if (uses(FogMethod::Pcp) || uses(FogMethod::PcpMultipass)) {
    // Pass 1 draws faces (pcp: the boundary's, pcp_multipass: every prism's) into a float target of
    // signed depths; pass 2 turns that into colour.
    fogDepth_ = fogDepthTarget(ctx, width, height);
    vk::GraphicsPipelineDesc d = f;
    d.fragmentShader = "fog_depth.frag";
    d.colorFormat = VK_FORMAT_R32G32_SFLOAT;
    d.cullMode = VK_CULL_MODE_NONE;
    d.blend = vk::Blend::AdditiveAll;
    d.depthClamp = clampDepth;  // also faces nearer than `near`: fog_depth.frag clamps them to it
    fogDepthPipeline_ = vk::makeGraphicsPipeline(ctx, d);
    vk::GraphicsPipelineDesc r;
    r.vertexShader = "fullscreen.vert";
    r.fragmentShader = "fog_resolve.frag";
    r.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
    r.pushConstantBytes = sizeof(FogPush);
    r.colorFormat = colorFormat;
    r.depthFormat = depthFormat;
    r.blend = vk::Blend::Additive;
    fogResolvePipeline_ = vk::makeGraphicsPipeline(ctx, r);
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

std::array<glm::dvec4, 6> TerrainRenderer::planesOf(const Camera& camera) const {
  return frustumPlanes(camera.eye, camera.forward, camera.up, 2.0 * std::atan(camera.tanHalfFovY) * 180.0 / M_PI,
                       camera.aspect, camera.nearMetres, camera.farMetres);
}

TerrainRenderer::FrameMeshes TerrainRenderer::buildMeshes(const glm::dvec3& eye,
                                                          const std::array<glm::dvec4, 6>& planes) const {
  // TerrainLod::build is const and deterministic: the same meshes on a worker thread or here.
  FrameMeshes m;
  m.terrain = lod_->build(eye, planes, terrain_.lodRes);
  m.layers.resize(layers_.size());
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].lod) m.layers[i] = layers_[i].lod->build(eye, planes, layers_[i].lodRes);
  return m;
}

void TerrainRenderer::prefetch(const Camera& next) {
  if (pending_.valid()) pending_.wait();
  pendingEye_ = next.eye;
  pendingPlanes_ = planesOf(next);
  pending_ = std::async(std::launch::async, [this, eye = pendingEye_, planes = pendingPlanes_] { return buildMeshes(eye, planes); });
}

uint32_t TerrainRenderer::writePrisms(const TerrainMesh& mesh, const glm::dvec3& rel, double displace, uint32_t first) {
  auto* pv = static_cast<glm::vec4*>(prismVertices_.mapped());
  auto* pp = static_cast<PrismPlanes*>(prismPlanes_.mapped());
  const glm::dvec3 up(0.0, 1.0, 0.0);
  uint32_t count = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    uint32_t idx[3] = {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
    float f[3] = {mesh.fogThickness[idx[0]], mesh.fogThickness[idx[1]], mesh.fogThickness[idx[2]]};
    if (!(f[0] > 0.0f || f[1] > 0.0f || f[2] > 0.0f)) continue;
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
    const uint32_t prism = first + count;
    glm::vec4* v = pv + size_t(prism) * 24;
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
    PrismPlanes& P = pp[prism];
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

uint32_t TerrainRenderer::appendSurfaces(const TerrainMesh& mesh, const glm::dvec3& rel, double displace) {
  const glm::dvec3 up(0.0, 1.0, 0.0);
  auto fogged = [&](const uint32_t* idx) {
    return mesh.fogThickness[idx[0]] > 0.0f || mesh.fogThickness[idx[1]] > 0.0f || mesh.fogThickness[idx[2]] > 0.0f;
  };
  auto edgeKey = [](uint32_t a, uint32_t b) { return uint64_t(std::min(a, b)) << 32 | std::max(a, b); };
  // The fogged triangles' edges: one that occurs once bounds the union (the mesh is conforming: fans
  // without T-junctions). One shared with an unfogged triangle has thickness 0 at both ends: no wall.
  edgeScratch_.clear();
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* idx = &mesh.indices[3 * t];
    if (!fogged(idx)) continue;
    for (int k = 0; k < 3; ++k) edgeScratch_.push_back(edgeKey(idx[k], idx[(k + 1) % 3]));
  }
  std::sort(edgeScratch_.begin(), edgeScratch_.end());
  auto shared = [&](uint64_t key) {
    auto r = std::equal_range(edgeScratch_.begin(), edgeScratch_.end(), key);
    return r.second - r.first > 1;
  };
  uint32_t count = 0;
  for (size_t t = 0; t < mesh.triangleCount(); ++t) {
    const uint32_t* idx = &mesh.indices[3 * t];
    if (!fogged(idx)) continue;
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
    for (const glm::dvec3* p : {&hi[0], &hi[b], &hi[c], &lo[0], &lo[c], &lo[b]})
      surfaceScratch_.emplace_back(glm::vec3(*p), 0.0f);
    for (int k = 0; k < 3; ++k) {
      int i = k, j = (k + 1) % 3;
      if (f[i] == 0.0f && f[j] == 0.0f) continue;  // no height: nothing to close
      if (shared(edgeKey(idx[i], idx[j]))) continue;  // the neighbour's wall cancels it
      // Outward: n = (e x up) away from the third corner; then (lo_i, lo_j, hi_j) and (lo_i, hi_j, hi_i)
      // have normals f_j n and f_i n.
      if (glm::dot(glm::cross(lo[j] - lo[i], up), lo[3 - i - j] - lo[i]) > 0.0) std::swap(i, j);
      for (const glm::dvec3* p : {&lo[i], &lo[j], &hi[j], &lo[i], &hi[j], &hi[i]})
        surfaceScratch_.emplace_back(glm::vec3(*p), 0.0f);
    }
    ++count;
  }
  return count;
}

void TerrainRenderer::resize(int width, int height) {
  if (fogDepth_.handle()) fogDepth_ = fogDepthTarget(ctx_, width, height);
}

void TerrainRenderer::prepare(const Camera& camera, FrameStats& stats, bool measureLodError) {
  std::array<glm::dvec4, 6> planes = planesOf(camera);
  FrameMeshes meshes;
  if (pending_.valid()) {
    FrameMeshes prefetched = pending_.get();
    if (pendingEye_ == camera.eye && pendingPlanes_ == planes) meshes = std::move(prefetched);
    else meshes = buildMeshes(camera.eye, planes);
  } else {
    meshes = buildMeshes(camera.eye, planes);
  }
  const TerrainMesh& mesh = meshes.terrain;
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
    screenSpaceError(mesh, heights_, terrain_, camera.eye, 2.0 * std::atan(camera.tanHalfFovY) * 180.0 / M_PI,
                     camera.height, &e);
    stats.lodErrorMeasured = true;
    stats.lodErrorMaxPixels = e.maxPixels;
    stats.lodErrorMeanPixels = e.meanPixels;
  }

  if (layers_.empty()) return;
  // One prism per triangle with fog at any corner, every layer's in one buffer (its faces, and its
  // planes in a second buffer), each layer a range of it; pcp layers' boundary surfaces in a third.
  size_t tris = 0;
  for (size_t i = 0; i < layers_.size(); ++i)
    if (layers_[i].drawn != FogMethod::Pcp && layers_[i].drawn != FogMethod::Preintegrated) tris += (layers_[i].lod ? meshes.layers[i] : mesh).triangleCount();
  if (tris > 0) {
    ensureCapacity(prismVertices_, tris * 24 * sizeof(glm::vec4), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, "prisms");
    ensureCapacity(prismPlanes_, tris * sizeof(PrismPlanes), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "prism planes");
  }
  surfaceScratch_.clear();
  uint32_t next = 0;
  for (size_t i = 0; i < layers_.size(); ++i) {
    FogLayer& l = layers_[i];
    const TerrainMesh& m = l.lod ? meshes.layers[i] : mesh;
    if (l.drawn == FogMethod::Pcp) {
      l.firstSurfaceVertex = uint32_t(surfaceScratch_.size());
      l.prismCount = appendSurfaces(m, m.origin - camera.eye, l.desc.displaceMetres);
      l.surfaceVertexCount = uint32_t(surfaceScratch_.size()) - l.firstSurfaceVertex;
    } else if (l.drawn == FogMethod::Preintegrated) {
      l.prismCount = fogTetsBackToFront(m, m.origin - camera.eye, l.desc.displaceMetres, tetScratch_);
      l.volume->setExplicitTets(tetScratch_);
      stats.tets += tetScratch_.size();
    } else {
      l.firstPrism = next;
      l.prismCount = writePrisms(m, m.origin - camera.eye, l.desc.displaceMetres, next);
      next += l.prismCount;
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

void TerrainRenderer::recordAccumulateResolve(vk::Context& ctx, VkCommandBuffer cmd, const FogTargets& t, VkBuffer vertices,
                                              uint32_t firstVertex, uint32_t vertexCount, const glm::vec3& emission) {
  // Pass 1: signed depths of the faces into the float target (earlier contents discarded).
  vk::imageBarrier(cmd, fogDepth_, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
  vk::beginRendering(cmd, fogDepth_, &zero, t.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  vk::bindPipeline(ctx, cmd, fogDepthPipeline_, {t.frame, t.opaqueDepth});
  VkDeviceSize offset = 0;
  vkCmdBindVertexBuffers(cmd, 0, 1, &vertices, &offset);
  vkCmdDraw(cmd, vertexCount, 1, firstVertex, 0);
  vkCmdEndRendering(cmd);
  // Pass 2 samples what pass 1 accumulated.
  vk::imageBarrier(cmd, fogDepth_, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                   VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                   VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  vk::beginRendering(cmd, t.color, nullptr, t.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  FogPush push{glm::vec4(emission, 0.0f)};
  vk::bindPipeline(ctx, cmd, fogResolvePipeline_, {t.frame, vk::Descriptor::sampledImage(nearest_.handle(), fogDepth_.view())},
                   &push, sizeof push);
  vkCmdDraw(cmd, 3, 1, 0, 0);
  vkCmdEndRendering(cmd);
}

void TerrainRenderer::recordFog(vk::Context& ctx, VkCommandBuffer cmd, VkBuffer frameUniforms, const vk::Image& color,
                                const vk::Image& depth) {
  vk::Descriptor frame = vk::Descriptor::uniformBuffer(frameUniforms);
  vk::Descriptor opaqueDepth =
      vk::Descriptor::sampledImage(nearest_.handle(), depth.view(), VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL);
  VkDeviceSize offset = 0;
  VkBuffer vb = prismVertices_.handle();
  // pcp_prisms and mip layers draw inside one rendering of `color`; a pcp or pcp_multipass layer ends
  // it. A later rendering's blending reads what an earlier one wrote: a barrier between them.
  bool open = false, written = false;
  auto colorWritten = [&] {
    if (written)
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                        VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  };
  for (const FogLayer& l : layers_) {
    if (l.prismCount == 0 || l.drawn == FogMethod::Preintegrated) continue;  // nothing to add, or not here
    const uint32_t firstVertex = l.firstPrism * 24, vertexCount = l.prismCount * 24;  // gl_VertexIndex / 24: the prism
    if (l.drawn == FogMethod::Pcp || l.drawn == FogMethod::PcpMultipass) {
      if (open) vkCmdEndRendering(cmd), open = false, written = true;
      colorWritten();
      const FogTargets targets{frame, opaqueDepth, color, depth};
      if (l.drawn == FogMethod::Pcp)
        recordAccumulateResolve(ctx, cmd, targets, surfaceVertices_.handle(), l.firstSurfaceVertex, l.surfaceVertexCount,
                                l.desc.emission);
      else
        recordAccumulateResolve(ctx, cmd, targets, vb, firstVertex, vertexCount, l.desc.emission);
      written = true;
      continue;
    }
    if (!open) {
      colorWritten();
      vk::beginRendering(cmd, color, nullptr, depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
      open = true;
    }
    FogPush push{glm::vec4(l.desc.emission, 0.0f)};
    if (l.drawn == FogMethod::PcpPrisms)
      vk::bindPipeline(ctx, cmd, fogPcpPipeline_, {frame, opaqueDepth, vk::Descriptor::storageBuffer(prismPlanes_.handle())},
                       &push, sizeof push);
    else
      vk::bindPipeline(ctx, cmd, fogMipPipeline_, {frame, opaqueDepth}, &push, sizeof push);
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdDraw(cmd, vertexCount, 1, firstVertex, 0);
  }
  if (open) vkCmdEndRendering(cmd);
}

bool TerrainRenderer::hasFogPassLayers() const {
  return std::any_of(layers_.begin(), layers_.end(), [](const FogLayer& l) { return l.drawn != FogMethod::Preintegrated; });
}

bool TerrainRenderer::recordPreintegratedFog(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                                             vk::PassTimer& timer) {
  bool drawn = false;
  for (const FogLayer& l : layers_) {
    if (l.drawn != FogMethod::Preintegrated || l.prismCount == 0) continue;
    if (drawn)  // this layer's blending reads what the previous one wrote
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                        VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
    l.volume->record(cmd, camera, targets, timer);
    drawn = true;
  }
  return drawn;
}

}  // namespace nebel
