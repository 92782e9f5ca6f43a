// The frame as an ordered list of passes (recordFrame), each a function with its inputs and outputs.
#include "render/renderer.h"

#include "core/error.h"
#include "render/gpu_types.h"
#include "render/terrain_renderer.h"
#include "render/volume_renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <set>

namespace nebel {
namespace {

// A lit cloud's voxels deeper than this many free paths (extinction x density x the longest voxel edge)
// get a notice with `quality.walks` (the accurate lighting): "refine" them.
constexpr double kThickVoxelFreePaths = 3.0;

gpu::FrameUniforms frameUniforms(const SceneDesc& scene, const Camera& cam) {
  gpu::FrameUniforms f{};
  glm::dmat4 clipFromView = cam.clipFromView();
  glm::dmat4 viewFromWorld = cam.viewFromWorldRelative();
  f.clipFromView = glm::mat4(clipFromView);
  f.viewFromWorld = glm::mat4(viewFromWorld);
  f.clipFromWorld = glm::mat4(clipFromView * viewFromWorld);  // product in double, then rounded
  f.eyeWorld = glm::vec4(glm::vec3(cam.eye), 1.0f);
  f.cameraRight = glm::vec4(glm::vec3(cam.right), float(cam.tanHalfFovY * cam.aspect));
  f.cameraUp = glm::vec4(glm::vec3(cam.up), float(cam.tanHalfFovY));
  f.cameraForward = glm::vec4(glm::vec3(cam.forward), float(cam.nearMetres));
  f.viewport = glm::vec4(float(cam.width), float(cam.height), 1.0f / float(cam.width), 1.0f / float(cam.height));
  f.depthRange = glm::vec4(float(cam.nearMetres), float(cam.farMetres), 0.0f, 0.0f);
  f.background = glm::vec4(scene.image.background, 1.0f);
  f.skyZenith = glm::vec4(scene.sky.zenith, scene.sky.enabled ? 1.0f : 0.0f);
  f.skyHorizon = glm::vec4(scene.sky.horizon, 0.0f);
  f.sunDirection = glm::vec4(scene.sun.direction, scene.sun.enabled ? 1.0f : 0.0f);
  f.sunRadiance = glm::vec4(scene.sun.color * scene.sun.intensity, 0.0f);
  f.ambient = glm::vec4(scene.ambient, 0.0f);
  f.ground = glm::vec4(float(scene.ground.heightMetres - cam.eye.y), float(scene.ground.checkerMetres),
                       scene.ground.enabled ? 1.0f : 0.0f, 0.0f);
  if (scene.haze.enabled && scene.haze.density > 0.0) {
    // Extinction at the eye's height, in double (exp of a large height difference underflows to no haze).
    const HazeDesc& h = scene.haze;
    glm::dvec3 atEye = h.density * h.rayleigh * std::exp(-(cam.eye.y - h.seaLevelMetres) / h.scaleHeightMetres);
    f.hazeEye = glm::vec4(glm::vec3(atEye), float(1.0 / h.scaleHeightMetres));
  }
  return f;
}

// The ground plane as one quad under the camera, large enough to reach the far plane anywhere in the
// frustum (points beyond planar depth `far` are clipped by the projection, as on the CPU).
void groundQuad(const SceneDesc& scene, const Camera& cam, gpu::OpaqueVertex out[4]) {
  double tanHalfDiag = cam.tanHalfFovY * std::sqrt(1.0 + cam.aspect * cam.aspect);
  double radius = cam.farMetres * std::sqrt(1.0 + tanHalfDiag * tanHalfDiag) * 1.01;
  float y = float(scene.ground.heightMetres - cam.eye.y);
  const float r = float(radius);
  const glm::vec2 corners[4] = {{-r, -r}, {-r, r}, {r, -r}, {r, r}};  // strip order, counter-clockwise seen from above
  for (int i = 0; i < 4; ++i) {
    out[i].position = glm::vec4(corners[i].x, y, corners[i].y, 1.0f);
    out[i].normal = glm::vec4(0.0f, 1.0f, 0.0f, 0.0f);
    out[i].albedo = glm::vec4(scene.ground.albedo, 1.0f);
  }
}

// The size-dependent targets (Renderer::resize remakes them): colour, sampled by the viewer's present
// pass and copied out by readback; depth, sampled by the fog and volume passes.
vk::Image makeColorTarget(vk::Context& ctx, int width, int height) {
  return vk::Image(ctx, VK_IMAGE_TYPE_2D, kColorFormat, {uint32_t(width), uint32_t(height), 1},
                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                   VK_IMAGE_ASPECT_COLOR_BIT, "color");
}

// The fog's slices for the volumes (Renderer::fogMix_): drawn by the fog pass, sampled by the volumes.
vk::Image makeFogSliceTarget(vk::Context& ctx, int width, int height, const char* name) {
  return vk::Image(ctx, VK_IMAGE_TYPE_2D, kColorFormat, {uint32_t(width), uint32_t(height), 1},
                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_ASPECT_COLOR_BIT, name);
}

vk::Image makeDepthTarget(vk::Context& ctx, int width, int height) {
  return vk::Image(ctx, VK_IMAGE_TYPE_2D, kDepthFormat, {uint32_t(width), uint32_t(height), 1},
                   VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, VK_IMAGE_ASPECT_DEPTH_BIT, "depth");
}

}  // namespace

void Renderer::checkFitsDevice(vk::Context& ctx, const SceneDesc& scene, int width, int height) {
  const VkExtent3D target{uint32_t(width), uint32_t(height), 1};
  const std::string size = fmt::format("--width/--height (image.width x image.height) {}x{}", target.width, target.height);
  vk::checkImageFits(ctx, VK_IMAGE_TYPE_2D, kColorFormat, target,
                     VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                     size + ", the colour target");
  vk::checkImageFits(ctx, VK_IMAGE_TYPE_2D, kDepthFormat, target,
                     VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT, size + ", the depth target");
  if (scene.volumes.empty()) return;
  const glm::ivec3 t = glm::min(scene.quality.preintTable, glm::ivec3(int(std::min<uint32_t>(ctx.properties.limits.maxImageDimension3D, 1u << 30))));
  vk::checkImageFits(ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R32G32B32A32_SFLOAT, {uint32_t(t.x), uint32_t(t.y), uint32_t(t.z)},
                     VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                     fmt::format("quality.preint_table [{}, {}, {}]", t.x, t.y, t.z));
}

Renderer::Renderer(vk::Context& ctx, const SceneDesc& scene, int width, int height,
                   const std::vector<LatticeMesh>& meshes, std::shared_ptr<const TerrainData> terrain)
    : ctx_(ctx), scene_(scene), width_(width), height_(height), timer_(ctx, 512), submitter_(ctx) {
  NEBEL_CHECK(meshes.size() == scene.volumes.size(), "{} meshes for {} volumes", meshes.size(), scene.volumes.size());
  checkFitsDevice(ctx, scene, width, height);  // every caller, nebel view's too
  color_ = makeColorTarget(ctx, width, height);
  depth_ = makeDepthTarget(ctx, width, height);
  frameUniforms_ = vk::Buffer(ctx, sizeof(gpu::FrameUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true, "frame");

  // The volumes' shadow: their sun-space maps of optical depth, once (CPU), where something receives it
  // (the terrain, the ground, another volume).
  if (sceneHasVolumeShadows(scene_)) {
    const int maxDim = int(std::min<uint32_t>(ctx.properties.limits.maxImageDimension3D, 1u << 30));
    QualityDesc& q = scene_.quality;
    if (q.shadowMap > maxDim || q.shadowSlices + 2 > maxDim) {
      notices_.push_back(fmt::format("quality.shadow_map {} x shadow_slices {} exceeds maxImageDimension3D {}: clamped",
                                     q.shadowMap, q.shadowSlices, maxDim));
      q.shadowMap = std::min(q.shadowMap, maxDim);
      q.shadowSlices = std::min(q.shadowSlices, maxDim - 2);
    }
    const size_t maxMaps = std::min(kMaxVolumeShadowMaps, size_t(maxDim / (q.shadowSlices + 2)));
    const auto t0 = std::chrono::steady_clock::now();
    volumeShadows_ = buildVolumeShadows(scene_, meshes, maxMaps, &notices_);
    volumeShadowMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  // The volumes' occlusion of the sky: the same maps along the lighting's sky directions (on the CPU:
  // the clouds' radiance passes and the surfaces' visibility grid below read them).
  const int skyK = LightingParams{}.skyDirections;
  if (sceneHasSkyShadows(scene_) && skyK >= 1 && skyK <= kMaxSkyDirectionsOutside) {
    const auto t0 = std::chrono::steady_clock::now();
    skyShadows_ = buildSkyShadows(scene_, meshes, skyK, kMaxVolumeShadowMaps, &notices_);
    skyShadowMs_ = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  volumeShadowSampler_ = vk::Sampler(ctx, VK_FILTER_LINEAR);
  if (volumeShadows_.empty()) {
    const float none = 0.0f;
    volumeShadowImage_ = vk::uploadImage3D(ctx, VK_FORMAT_R32_SFLOAT, {1, 1, 1}, &none, sizeof none, "volume shadow");
  } else {
    // Per map K + 2 slices (shading.glsl volumeShadowDepth): t_in, t_out, then tau.
    const uint32_t res = uint32_t(scene_.quality.shadowMap), K = uint32_t(scene_.quality.shadowSlices);
    std::vector<float> texels;
    texels.reserve(volumeShadows_.bytes() / sizeof(float));
    for (const VolumeShadowMap& m : volumeShadows_.maps) {
      for (int e = 0; e < 2; ++e)
        for (const glm::vec2& x : m.extent) texels.push_back(x[e]);
      texels.insert(texels.end(), m.tau.begin(), m.tau.end());
    }
    volumeShadowImage_ = vk::uploadImage3D(ctx, VK_FORMAT_R32_SFLOAT, {res, res, (K + 2) * uint32_t(volumeShadows_.maps.size())},
                                           texels.data(), texels.size() * sizeof(float), "volume shadow");
  }

  if (scene_.sky.enabled) {
    vk::GraphicsPipelineDesc d;
    d.vertexShader = "fullscreen.vert";
    d.fragmentShader = "sky.frag";
    d.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER};
    d.colorFormat = kColorFormat;
    d.depthFormat = kDepthFormat;
    skyPipeline_ = vk::makeGraphicsPipeline(ctx, d);
  }
  if (scene_.ground.enabled) {
    groundVertices_ = vk::Buffer(ctx, 4 * sizeof(gpu::OpaqueVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, true, "ground");
    vk::GraphicsPipelineDesc d;
    d.vertexShader = "opaque.vert";
    d.fragmentShader = "ground.frag";
    d.bindings = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                  VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER};
    d.vertexBindings = {{0, sizeof(gpu::OpaqueVertex), VK_VERTEX_INPUT_RATE_VERTEX}};
    d.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, position)},
                          {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, normal)},
                          {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::OpaqueVertex, albedo)}};
    d.topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_STRIP;
    d.cullMode = VK_CULL_MODE_BACK_BIT;  // one-sided: from below the plane there is nothing
    d.colorFormat = kColorFormat;
    d.depthFormat = kDepthFormat;
    d.depthTest = true;
    d.depthWrite = true;
    opaquePipeline_ = vk::makeGraphicsPipeline(ctx, d);
  }

  if (scene_.terrain.enabled) {
    if (!terrain) terrain = std::make_shared<const TerrainData>(loadTerrain(scene_));
    terrain_ = std::make_unique<TerrainRenderer>(ctx, scene_, std::move(terrain), kColorFormat, kDepthFormat, width, height);
  }
  // The surfaces' visibility of the sky past the volumes: V on a grid over where the sky maps reach the
  // terrain (the LOD's grid heights) or the ground plane (the higher of the two where both are).
  if (!skyShadows_.empty() && (terrain_ || scene_.ground.enabled)) {
    const auto t0 = std::chrono::steady_clock::now();
    const TerrainLod* lod = terrain_ ? &terrain_->lod() : nullptr;
    const bool ground = scene_.ground.enabled;
    const double groundY = scene_.ground.heightMetres;
    glm::dvec2 lodLo(0.0), lodHi(0.0);
    double lowest = ground ? groundY : std::numeric_limits<double>::infinity();
    if (lod) {
      const std::vector<float>& h = lod->gridHeights();
      lowest = std::min(lowest, double(*std::min_element(h.begin(), h.end())));
      lodLo = lod->gridOrigin();
      lodHi = lodLo + lod->gridSpacing() * double(lod->gridSize() - 1);
    }
    auto height = [&](double x, double z) {
      const bool onTerrain = lod && x >= lodLo.x && x <= lodHi.x && z >= lodLo.y && z <= lodHi.y;
      if (!onTerrain) return ground ? groundY : lod->heightAt(x, z);  // (off the terrain without ground: unseen)
      const double t = lod->heightAt(x, z);
      return ground ? std::max(t, groundY) : t;
    };
    skyVisibility_ = skyVisibilityGrid(skyShadows_, meshes, lowest, height, skyVisibilityGridSize(scene_.quality));
    skyShadowMs_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  if (skyVisibility_.empty()) {
    const float none = 1.0f;
    skyVisibilityImage_ = vk::uploadImage2D(ctx, VK_FORMAT_R32_SFLOAT, 1, 1, &none, sizeof none, "sky visibility");
  } else {
    const uint32_t S = uint32_t(skyVisibility_.size);
    vk::checkImageFits(ctx, VK_IMAGE_TYPE_2D, VK_FORMAT_R32_SFLOAT, {S, S, 1},
                       VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, "the sky's visibility (quality.sky_map)");
    skyVisibilityImage_ = vk::uploadImage2D(ctx, VK_FORMAT_R32_SFLOAT, S, S, skyVisibility_.texels.data(),
                                            skyVisibility_.texels.size() * sizeof(float), "sky visibility");
  }
  bool opaqueSurfaces = scene_.ground.enabled || scene_.terrain.enabled;
  // PCP fog (the fog pass's methods) with volumes: the fog in front of each volume piece is drawn too;
  // with it or haze the volumes mix with what lies in front of them.
  // The same for the preintegrated fog layers (they give back the PCP fog in front of them: their boxes
  // are in the media box too).
  const std::vector<TerrainRenderer::EngineLayer> engineLayers =
      terrain_ ? terrain_->engineLayers(true) : std::vector<TerrainRenderer::EngineLayer>{};
  fogMix_ = terrain_ && terrain_->hasFogPassLayers() && (!meshes.empty() || !engineLayers.empty());
  const bool mixing = fogMix_ || (scene_.haze.enabled && scene_.haze.density > 0.0);
  // A table axis beyond maxImageDimension3D is clamped to it.
  const int maxImage3D = int(std::min<uint32_t>(ctx.properties.limits.maxImageDimension3D, 1u << 30));
  glm::ivec3& table = scene_.quality.preintTable;
  if (!scene_.volumes.empty() && glm::any(glm::greaterThan(table, glm::ivec3(maxImage3D)))) {
    notices_.push_back(fmt::format("quality.preint_table [{}, {}, {}] exceeds maxImageDimension3D {}: clamped", table.x,
                                   table.y, table.z, maxImage3D));
    table = glm::min(table, glm::ivec3(maxImage3D));
  }
  // A mesh beyond one storage buffer (16 B a vertex, 36 B a cell, 4 B a tet's sort key: VolumeRenderer)
  // is drawn as slabs; with LOD or bricks the mesh is not uploaded, so it never needs them.
  const size_t range = ctx.properties.limits.maxStorageBufferRange;
  const size_t maxVertices = range / 16, maxCells = range / 36;
  for (size_t i = 0; i < meshes.size(); ++i) {
    const VolumeDesc& v = scene_.volumes[i];
    const LatticeMesh& mesh = meshes[i];
    LightingParams lighting = cloudLighting(scene_, v);
    if (terrain_) lighting.terrainShadow = &terrain_->horizon();  // the terrain's shadow on the cloud
    lighting.volumeShadows = &volumeShadows_;                       // and the other volumes'
    lighting.skyShadows = &skyShadows_;                             // and their occlusion of the sky
    lighting.shadowSelf = int(i);
    const LightingParams* lit = v.optics == VolumeOptics::Cloud ? &lighting : nullptr;
    glm::dvec3 lo, hi;
    mesh.worldBounds(lo, hi);
    DrawnVolume d{i, {0, std::max(mesh.vertexDims.z - 1, 1)}, glm::inverse(mesh.worldFromLattice), lo, hi};
    // Bricks hold the values in a 3D image (each axis within maxImageDimension3D) and a lit cloud's g at
    // every lattice point (16 B a point in one storage buffer); a volume beyond either is drawn as cells.
    QualityDesc quality = scene_.quality;
    const std::string name = v.file.empty() ? "volumes." + std::to_string(i) : v.file.string();
    // The accurate lighting is per lattice point, linear between them: across voxels many free paths
    // deep it is coarse (docs/lighting.md "Random walks": at 5.6 a voxel the front-lit view at g = 0.85
    // is 4.8% too dark, 6.1% per pixel; refined to 2.8, 1.4% and 3.8%). Said where a user who asked for
    // accuracy can act on it.
    if (lit && scene_.quality.walks > 0) {
      const glm::dmat3 axes(mesh.worldFromLattice);
      const double voxel = std::max({glm::length(axes[0]), glm::length(axes[1]), glm::length(axes[2])});
      const double paths = v.cloudExtinction * double(mesh.maxValue()) * voxel;
      if (paths > kThickVoxelFreePaths)
        notices_.push_back(fmt::format("{}: its densest voxels are {:.3g} free paths across (extinction {:g} x density {:g} x "
                                       "{:.3g} m), over which the lighting is linear between lattice points: "
                                       "\"refine\": {} brings them to {:.3g} (docs/lighting.md)",
                                       name, paths, v.cloudExtinction, mesh.maxValue(), voxel,
                                       int(std::ceil(paths / kThickVoxelFreePaths)), paths / std::ceil(paths / kThickVoxelFreePaths)));
    }
    if (quality.primitive == VolumePrimitive::Bricks && !(quality.lodErrorPixels > 0.0)) {
      const uint32_t side = ctx.properties.limits.maxImageDimension3D;
      const glm::ivec3 n = mesh.vertexDims;
      const size_t points = size_t(n.x) * size_t(n.y) * size_t(n.z);
      const char* why = uint32_t(std::max({n.x, n.y, n.z})) > side ? "exceeds maxImageDimension3D"
                        : (lit && points * 16 > range)               ? "needs g at more lattice points than one storage buffer holds"
                                                                      : nullptr;
      if (why) {
        notices_.push_back(fmt::format("{}: its {}x{}x{} lattice {} ({} texels a side, {} bytes): drawn as cells", name,
                                       n.x, n.y, n.z, why, side, range));
        quality.primitive = VolumePrimitive::Cells;
      }
    }
    std::vector<LatticeSlab> slabs{d.slab};
    if (!(quality.lodErrorPixels > 0.0) && quality.primitive != VolumePrimitive::Bricks) {
      try {
        slabs = planSlabs(mesh, maxVertices, maxCells);
      } catch (const UserError& e) {
        fail("{}: {}", name, e.what());
      }
    }
    if (slabs.size() > 1)
      notices_.push_back(fmt::format("{}: {} vertices and {} cells exceed one storage buffer ({} bytes): drawn as {} slabs",
                                     name,
                                     mesh.values.size(), mesh.cells.size(), range, slabs.size()));
    for (const LatticeSlab& slab : slabs) {
      d.slab = slab;
      drawn_.push_back(d);
      if (slabs.size() == 1) {
        volumes_.push_back(
            std::make_unique<VolumeRenderer>(ctx, v, mesh, quality, opaqueSurfaces, lit, nullptr, &tables_, mixing));
      } else {
        LatticeMesh part = slabOf(mesh, slab);
        volumes_.push_back(
            std::make_unique<VolumeRenderer>(ctx, v, part, quality, opaqueSurfaces, lit, &mesh, &tables_, mixing));
      }
      if (&slab == &slabs.front())  // the slabs of one volume say the same
        notices_.insert(notices_.end(), volumes_.back()->notices().begin(), volumes_.back()->notices().end());
    }
    mediaLo_ = i == 0 ? lo : glm::min(mediaLo_, lo);
    mediaHi_ = i == 0 ? hi : glm::max(mediaHi_, hi);
  }
  for (size_t i = 0; i < engineLayers.size(); ++i) {
    const bool first = meshes.empty() && i == 0;
    mediaLo_ = first ? engineLayers[i].lo : glm::min(mediaLo_, engineLayers[i].lo);
    mediaHi_ = first ? engineLayers[i].hi : glm::max(mediaHi_, engineLayers[i].hi);
  }
  if (fogMix_) {  // fog wholly below or above the media box: none inside it, the parts of its range 0
    const glm::dvec2 fog = terrain_->fogPassHeightRange();
    fogInMediaBox_ = fog.y >= mediaLo_.y && fog.x <= mediaHi_.y;
    terrain_->setFogSlicesInside(fogInMediaBox_);
  }
  makeFogSliceTargets(fogMix_ ? width : 1, fogMix_ ? height : 1);
}

void Renderer::setLightingFollowsEye(bool on) {
  for (auto& v : volumes_) v->setLightingFollowsEye(on);
}

void Renderer::makeFogSliceTargets(int width, int height) {
  static const char* const names[NEBEL_FOG_SLICE_TARGETS] = {"fog front", "fog mid 0", "fog mid 1",
                                                             "fog mid 2", "fog mid 3", "fog mid moments"};
  for (size_t k = 0; k < fogSlices_.size(); ++k) fogSlices_[k] = makeFogSliceTarget(ctx_, width, height, names[k]);
}

gpu::FrameUniforms Renderer::uniformsFor(const Camera& camera) const {
  gpu::FrameUniforms f = frameUniforms(scene_, camera);
  if (fogMix_) {  // camera-relative, subtracted in double
    f.mediaBoxMin = glm::vec4(glm::vec3(mediaLo_ - camera.eye), 1.0f);
    f.mediaBoxMax = glm::vec4(glm::vec3(mediaHi_ - camera.eye), 0.0f);
  }
  if (terrain_) terrain_->shadowUniforms(camera, f);
  // The volumes' maps: column and slice coordinates of camera-relative points (offsets in double).
  const std::vector<VolumeShadowMap>& maps = volumeShadows_.maps;
  if (!maps.empty()) {
    f.volumeShadowParams = glm::vec4(float(maps.size()), float(scene_.quality.shadowMap), float(scene_.quality.shadowSlices), 0.0f);
    for (size_t m = 0; m < maps.size(); ++m) {
      const VolumeShadowMap& sm = maps[m];
      const glm::dvec3 scale((sm.res - 1) / (sm.hi.x - sm.lo.x), (sm.res - 1) / (sm.hi.y - sm.lo.y), -1.0);
      const glm::dvec3 axes[3] = {sm.u, sm.v, sm.s};
      const double origin[3] = {sm.lo.x, sm.lo.y, sm.hi.z};
      for (int r = 0; r < 3; ++r) {
        const glm::dvec3 row = scale[r] * axes[r];
        f.volumeShadowRows[3 * m + r] = glm::vec4(glm::vec3(row), float(glm::dot(row, camera.eye) - scale[r] * origin[r]));
      }
    }
  }
  if (!skyVisibility_.empty()) {
    const SkyVisibilityGrid& v = skyVisibility_;
    f.skyVisibility = glm::vec4(float(v.origin.x - camera.eye.x), float(v.origin.y - camera.eye.z), float(1.0 / v.spacing.x),
                                float(1.0 / v.spacing.y));
    f.skyVisibilityParams = glm::vec4(float(v.size), 0.0f, 1.0f, 0.0f);
  }
  return f;
}

// The media box's corners projected (a pixel wider), or the whole image when one lies nearer than
// `near`: the fog slices are drawn there only (a cloud covering 5% of the view pays 5% of them).
VkRect2D Renderer::mediaBoxRect(const Camera& camera) const { return boxRect(camera, mediaLo_, mediaHi_); }

VkRect2D Renderer::boxRect(const Camera& camera, const glm::dvec3& lo, const glm::dvec3& hi) const {
  const VkRect2D whole{{0, 0}, {uint32_t(width_), uint32_t(height_)}};
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (int k = 0; k < 8; ++k) {
    const glm::dvec3 p((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z);
    const glm::dvec3 rel = p - camera.eye;
    const double z = glm::dot(rel, camera.forward);
    if (!(z > camera.nearMetres)) return whole;
    const double x = (glm::dot(rel, camera.right) / (z * camera.tanHalfFovY * camera.aspect) + 1.0) * 0.5 * width_;
    const double y = (1.0 - glm::dot(rel, camera.up) / (z * camera.tanHalfFovY)) * 0.5 * height_;
    x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  }
  const int ix0 = int(std::clamp(std::floor(x0) - 1.0, 0.0, double(width_))), iy0 = int(std::clamp(std::floor(y0) - 1.0, 0.0, double(height_)));
  const int ix1 = int(std::clamp(std::ceil(x1) + 1.0, 0.0, double(width_))), iy1 = int(std::clamp(std::ceil(y1) + 1.0, 0.0, double(height_)));
  return {{ix0, iy0}, {uint32_t(std::max(ix1 - ix0, 0)), uint32_t(std::max(iy1 - iy0, 0))}};
}

// The fog slices (glsl/shared.h NEBEL_FOG_SLICE_TARGETS): the fog in front of the media box by each
// layer's method, and, where the fog's heights reach the box's, in the parts of its depth range in one
// pass of every layer's prisms; without fog and volumes together, once: the 1 x 1 images cleared to black.
void Renderer::fogSlicesPass(VkCommandBuffer cmd, const Camera& camera) {
  if (!fogMix_ && fogSlicesReady_) return;
  if (fogMix_) timer_.begin(cmd, "fog slices");
  std::array<const vk::Image*, NEBEL_FOG_SLICE_TARGETS> images;
  for (size_t k = 0; k < images.size(); ++k) {
    images[k] = &fogSlices_[k];
    vk::imageBarrier(cmd, fogSlices_[k], VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  }
  VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
  vk::beginRendering(cmd, images, &zero, depth_, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
  vkCmdEndRendering(cmd);
  const VkRect2D area = fogMix_ ? mediaBoxRect(camera) : VkRect2D{};
  if (area.extent.width > 0 && area.extent.height > 0) {
    vk::colorFeedbackBarrier(cmd);  // the fog's blending reads the cleared targets
    terrain_->recordFog(ctx_, cmd, frameUniforms_.handle(), fogSlices_[0], depth_, /*front=*/true, &area);
    if (fogInMediaBox_) {
      vk::beginRendering(cmd, std::span(images).subspan(1), nullptr, depth_, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
      terrain_->recordFogSlices(ctx_, cmd, frameUniforms_.handle(), depth_, area);
      vkCmdEndRendering(cmd);
    }
  }
  for (const vk::Image& image : fogSlices_)
    vk::imageBarrier(cmd, image, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  if (fogMix_) timer_.end(cmd);
  fogSlicesReady_ = true;
}

Renderer::~Renderer() { vkDeviceWaitIdle(ctx_.device); }

// Only the targets depend on the size: the terrain's LOD and the volumes' are chosen per frame from the
// camera, and everything else (tables, meshes, pipelines) is size-free. The new targets are made before
// the old ones go, so a failed allocation leaves the renderer as it was.
void Renderer::resize(int width, int height) {
  NEBEL_CHECK(width > 0 && height > 0, "resize to {}x{}", width, height);
  if (width == width_ && height == height_) return;
  checkFitsDevice(ctx_, scene_, width, height);
  VK_CHECK(vkDeviceWaitIdle(ctx_.device));  // a present pass may still sample the old colour target
  vk::Image color = makeColorTarget(ctx_, width, height);
  vk::Image depth = makeDepthTarget(ctx_, width, height);
  if (terrain_) terrain_->resize(width, height);
  if (fogMix_) makeFogSliceTargets(width, height);
  color_ = std::move(color);
  depth_ = std::move(depth);
  layerTarget_ = vk::Image();  // renderLayers makes one of the new size
  width_ = width;
  height_ = height;
  scene_.image.width = width;
  scene_.image.height = height;
  colorWritten_ = false;
}

void Renderer::renderFrame(const CameraDesc& cameraDesc, FrameStats& stats, bool measureLodError,
                           const CameraDesc* next) {
  Camera camera = Camera::fromDesc(cameraDesc, width_, height_);
  lastCamera_ = cameraDesc;
  stats = FrameStats{};
  gpu::FrameUniforms f = uniformsFor(camera);
  frameUniforms_.write(&f, 1);
  if (scene_.ground.enabled) {
    gpu::OpaqueVertex quad[4];
    groundQuad(scene_, camera, quad);
    groundVertices_.write(quad, 4);
  }
  if (terrain_) terrain_->prepare(camera, stats, measureLodError);  // the LOD mesh and fog prisms of this view (CPU)
  submitter_.submit([&](VkCommandBuffer cmd) { recordFrame(cmd, camera, stats); });
  if (terrain_ && next) terrain_->prefetch(Camera::fromDesc(*next, width_, height_));
  submitter_.wait();
  stats.passMs = timer_.read();
  for (const auto& v : volumes_) stats.tets += v->lastVisibleTets();
  colorWritten_ = true;
}

// The frame, pass by pass.
void Renderer::recordFrame(VkCommandBuffer cmd, const Camera& camera, FrameStats& stats) {
  timer_.reset(cmd);
  // The last frame's reads of buffers this frame rewrites (uniforms aside) are complete.
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
  // 1. opaque: sky (or background), ground plane and terrain, writing colour and reversed-Z depth.
  opaquePass(cmd, camera, stats, color_, glm::vec4(scene_.image.background, 0.0f));
  bool fog = terrain_ && terrain_->hasFog();
  if (fog || !volumes_.empty()) mediaBarrier(cmd);
  // The fog in front of the volumes, for their pieces (glsl/media_box.glsl), before the fog itself.
  if (fog || !volumes_.empty()) fogSlicesPass(cmd, camera);
  // 2. ground fog and fog layers: PCP adds emission along each pixel's path through the prisms;
  // preintegrated layers composite their prisms' tets back to front (the volume engine's passes).
  if (fog) fogPass(cmd, camera, color_, true, volumes_.empty());
  // 3. volumes (and the preintegrated fog layers with them) in visibility order, those that overlap
  // interleaved: cull, sort, classify, rasterise, composited over the image so far.
  if (!volumes_.empty()) volumePasses(cmd, camera, color_, &stats, true);
}

void Renderer::fogPass(VkCommandBuffer cmd, const Camera& camera, const vk::Image& target, bool additive,
                       bool preintegrated) {
  // The volumes' blending (and the preintegrated fog's) reads what the fog added.
  if (additive && terrain_->hasFogPassLayers()) {
    timer_.begin(cmd, "fog");
    terrain_->recordFog(ctx_, cmd, frameUniforms_.handle(), target, depth_);
    timer_.end(cmd);
    vk::colorFeedbackBarrier(cmd);
  }
  // Preintegrated layers after the additive ones: they attenuate all of those, in front of them too
  // (docs/scene-format.md `fog.method`). With volumes the volume passes draw them (`preintegrated` off).
  VolumeTargets targets{target, depth_, frameUniforms_.handle(), fogSlices_};
  if (preintegrated && terrain_->recordPreintegratedFog(cmd, camera, targets, timer_)) vk::colorFeedbackBarrier(cmd);
}

void Renderer::mediaBarrier(VkCommandBuffer cmd) {
  // Depth becomes read-only: tested by the fans and sampled to clip every segment against it.
  vk::imageBarrier(cmd, depth_, VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL,
                   VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT, VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
                   VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT |
                       VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                   VK_ACCESS_2_SHADER_SAMPLED_READ_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT);
  // The opaque pass's colour writes come before the blending that reads them.
  vk::colorFeedbackBarrier(cmd);
}

// What volumePasses orders: a scene volume (its slabs, in their order) or a `preintegrated` fog layer,
// with its world bounds, their planar depth range [z0, z1] (z0 no nearer than `near`) and the pixels
// they may cover.
struct MediumPart {
  std::vector<VolumeRenderer*> draws;
  glm::dvec3 lo{0.0}, hi{0.0};
  double centreDistance = 0.0;
  double z0 = 0.0, z1 = 0.0;
  VkRect2D rect{};
  bool seen() const { return z1 > z0 && rect.extent.width > 0 && rect.extent.height > 0; }
};

namespace {

// Whether some ray from the eye meets both: their pixels and depth ranges overlap.
bool meetOnARay(const MediumPart& a, const MediumPart& b) {
  auto apart = [](int32_t lo0, uint32_t n0, int32_t lo1, uint32_t n1) {
    return lo0 + int64_t(n0) <= lo1 || lo1 + int64_t(n1) <= lo0;
  };
  return a.seen() && b.seen() && std::min(a.z1, b.z1) > std::max(a.z0, b.z0) &&
         !apart(a.rect.offset.x, a.rect.extent.width, b.rect.offset.x, b.rect.extent.width) &&
         !apart(a.rect.offset.y, a.rect.extent.height, b.rect.offset.y, b.rect.extent.height);
}

bool boxesIntersect(const MediumPart& a, const MediumPart& b) {
  for (int k = 0; k < 3; ++k)
    if (a.hi[k] <= b.lo[k] || b.hi[k] <= a.lo[k]) return false;
  return true;
}

// For boxes apart: +1 when every ray meeting both meets a first (a is nearer: drawn after b), -1 when
// b first, 0 when no ray meets both. A plane between them along an axis splits space: the box on the
// eye's side is in front along every ray through both; with the eye between the planes no ray is.
int nearerOf(const MediumPart& a, const MediumPart& b, const glm::dvec3& eye) {
  for (int k = 0; k < 3; ++k) {
    if (a.hi[k] <= b.lo[k]) return eye[k] <= a.hi[k] ? 1 : (eye[k] >= b.lo[k] ? -1 : 0);
    if (b.hi[k] <= a.lo[k]) return eye[k] >= a.lo[k] ? 1 : (eye[k] <= b.hi[k] ? -1 : 0);
  }
  return 0;
}

// A topological order of the nodes in `preference`: each after every j with it in after[j], and among
// those free to go the earliest in `preference`; a cycle (possible for three boxes or more) is broken at
// the earliest left.
std::vector<size_t> constrainedOrder(const std::vector<std::vector<size_t>>& after, const std::vector<size_t>& preference) {
  const size_t n = after.size();
  std::vector<size_t> rank(n, n), waiting(n, 0), order;
  for (size_t k = 0; k < preference.size(); ++k) rank[preference[k]] = k;
  for (const std::vector<size_t>& a : after)
    for (size_t i : a) ++waiting[i];
  std::set<std::pair<size_t, size_t>> free;  // (rank, node)
  for (size_t i : preference)
    if (waiting[i] == 0) free.insert({rank[i], i});
  std::vector<bool> done(n, false);
  while (order.size() < preference.size()) {
    size_t next = n;
    if (!free.empty()) {
      next = free.begin()->second;
      free.erase(free.begin());
    } else {
      next = *std::find_if(preference.begin(), preference.end(), [&](size_t i) { return !done[i]; });
    }
    done[next] = true;
    order.push_back(next);
    for (size_t i : after[next])
      if (--waiting[i] == 0 && !done[i]) free.insert({rank[i], i});
  }
  return order;
}

}  // namespace

void Renderer::volumePasses(VkCommandBuffer cmd, const Camera& camera, const vk::Image& target, FrameStats* stats,
                            bool fogLayers) {
  // The parts: each scene volume with its slabs by the number of cell layers between them and the eye,
  // most first (two slabs on one side of the eye are then in visibility order, and no ray meets slabs
  // on both sides), and the `preintegrated` fog layers when they are drawn here (fogLayers).
  std::vector<MediumPart> parts(scene_.volumes.size());
  {
    std::vector<double> layersAway(drawn_.size());
    std::vector<size_t> slabs(drawn_.size());
    for (size_t k = 0; k < drawn_.size(); ++k) {
      const DrawnVolume& d = drawn_[k];
      double ez = (d.latticeFromWorld * glm::dvec4(camera.eye, 1.0)).z;
      layersAway[k] = std::max({double(d.slab.zBegin) - ez, ez - double(d.slab.zEnd), 0.0});
      slabs[k] = k;
      parts[d.sceneVolume].lo = d.lo, parts[d.sceneVolume].hi = d.hi;
    }
    std::stable_sort(slabs.begin(), slabs.end(), [&](size_t a, size_t b) { return layersAway[a] > layersAway[b]; });
    for (size_t k : slabs) parts[drawn_[k].sceneVolume].draws.push_back(volumes_[k].get());
  }
  if (fogLayers && terrain_)
    for (const TerrainRenderer::EngineLayer& l : terrain_->engineLayers()) parts.push_back({{l.volume}, l.lo, l.hi});
  for (MediumPart& p : parts) {
    p.centreDistance = glm::length(0.5 * (p.lo + p.hi) - camera.eye);
    p.z0 = 1e300, p.z1 = -1e300;
    for (int c = 0; c < 8; ++c) {
      const glm::dvec3 q((c & 1) ? p.hi.x : p.lo.x, (c & 2) ? p.hi.y : p.lo.y, (c & 4) ? p.hi.z : p.lo.z);
      const double z = glm::dot(q - camera.eye, camera.forward);
      p.z0 = std::min(p.z0, z), p.z1 = std::max(p.z1, z);
    }
    p.z0 = std::max(p.z0, camera.nearMetres);
    p.rect = boxRect(camera, p.lo, p.hi);
  }
  // Groups: parts whose boxes intersect where a ray meets both (transitively, by union-find), drawn
  // interleaved (overlappingMedia). Boxes apart have a plane between them, which orders them exactly.
  const size_t n = parts.size();
  std::vector<size_t> group(n);
  for (size_t i = 0; i < n; ++i) group[i] = i;
  auto root = [&](size_t i) {
    while (group[i] != i) i = group[i] = group[group[i]];
    return i;
  };
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j)
      if (meetOnARay(parts[i], parts[j]) && boxesIntersect(parts[i], parts[j])) group[root(i)] = root(j);
  std::vector<std::vector<size_t>> members(n);  // per group root, its parts farthest centre first
  std::vector<size_t> byDistance(n);
  for (size_t i = 0; i < n; ++i) byDistance[i] = i;
  std::stable_sort(byDistance.begin(), byDistance.end(),
                   [&](size_t a, size_t b) { return parts[a].centreDistance > parts[b].centreDistance; });
  for (size_t i : byDistance) members[root(i)].push_back(i);
  // The groups in visibility order: each after the groups behind it (nearerOf over the pairs of parts
  // that meet on a ray), and among those free to go the farthest centre first.
  std::vector<size_t> roots;  // farthest centre first
  std::vector<bool> listed(n, false);
  for (size_t i : byDistance)
    if (!listed[root(i)]) listed[root(i)] = true, roots.push_back(root(i));
  std::vector<std::vector<size_t>> after(n);  // per root: the roots in front of it, drawn after it
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j)
      if (root(i) != root(j) && meetOnARay(parts[i], parts[j]) && nearerOf(parts[i], parts[j], camera.eye) > 0)
        after[root(j)].push_back(root(i));
  VolumeTargets targets{target, depth_, frameUniforms_.handle(), fogSlices_};
  bool first = true;
  for (size_t next : constrainedOrder(after, roots)) {
    if (!first) vk::colorFeedbackBarrier(cmd);  // the blending reads the draws before it
    first = false;
    std::vector<const MediumPart*> group;
    for (size_t i : members[next]) group.push_back(&parts[i]);
    if (group.size() == 1) {
      for (VolumeRenderer* v : group.front()->draws) {
        if (v != group.front()->draws.front()) vk::colorFeedbackBarrier(cmd);
        v->record(cmd, camera, targets, timer_);
      }
    } else {
      overlappingMedia(cmd, camera, targets, group, stats);
    }
  }
}

// Parts whose boxes intersect interleave: each is drawn once per planar depth slice of the overlap,
// its segments clipped to it (glsl/volume_raster.glsl rasterPush), the slices far to near and the
// parts inside a slice farthest first and nearest first in turn (but in their exact order where their
// boxes are apart). Inside a slice the one drawn later
// wrongly attenuates the other, by h^2 / 2 (e_b rho_a - e_a rho_b) to first order for slices h thick;
// the alternation cancels that from one slice to the next, leaving an error that falls as 1 / slices^2
// (docs/architecture.md "One atmosphere"). The parts of the range where only one lies are one slice each.
void Renderer::overlappingMedia(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                                const std::vector<const MediumPart*>& parts, FrameStats* stats) {
  for (const MediumPart* p : parts)
    for (VolumeRenderer* v : p->draws) v->prepare(cmd, camera, targets, timer_);
  // The overlap [o0, o1]: from the nearest start to the farthest end of the common depth range of any
  // two parts whose boxes intersect (two apart keep their exact order in every slice, below: two fog
  // layers around a cloud, each terrain-wide, would otherwise slice the whole terrain's depth).
  double o0 = 1e300, o1 = -1e300, u0 = 1e300, u1 = -1e300;
  for (size_t i = 0; i < parts.size(); ++i) {
    u0 = std::min(u0, parts[i]->z0), u1 = std::max(u1, parts[i]->z1);
    for (size_t j = i + 1; j < parts.size(); ++j) {
      if (!boxesIntersect(*parts[i], *parts[j])) continue;
      const double lo = std::max(parts[i]->z0, parts[j]->z0), hi = std::min(parts[i]->z1, parts[j]->z1);
      if (hi > lo) o0 = std::min(o0, lo), o1 = std::max(o1, hi);
    }
  }
  if (!(o1 > o0)) o0 = o1 = u0;  // on screen apart where they overlap in depth: one slice
  // Slice boundaries, far to near: the far end, the overlap in `overlapSlices` equal parts, the near end.
  std::vector<double> bounds{NEBEL_NO_CLIP};
  if (u1 > o1) bounds.push_back(o1);
  const int slices = o1 > o0 ? scene_.quality.overlapSlices : 0;
  for (int s = 1; s < slices; ++s) bounds.push_back(o1 - (o1 - o0) * double(s) / slices);
  if (o0 > u0) bounds.push_back(o0);
  bounds.push_back(0.0);
  if (stats) stats->interleavedVolumes += parts.size(), stats->interleavedSlices += bounds.size() - 1;
  // Inside a slice, two parts whose boxes are apart keep their exact order (nearerOf: two fog layers
  // around a cloud that meets both); only those whose boxes intersect alternate.
  const size_t n = parts.size();
  std::vector<std::vector<size_t>> after(n);  // after[j]: the parts in front of j, drawn after it
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < n; ++j)
      if (i != j && !boxesIntersect(*parts[i], *parts[j]) && nearerOf(*parts[i], *parts[j], camera.eye) > 0)
        after[j].push_back(i);
  std::vector<size_t> farFirst(n), nearFirst(n);
  for (size_t i = 0; i < n; ++i) farFirst[i] = i, nearFirst[i] = n - 1 - i;
  const std::vector<size_t> orders[2] = {constrainedOrder(after, farFirst), constrainedOrder(after, nearFirst)};
  for (size_t s = 0; s + 1 < bounds.size(); ++s) {
    const glm::vec2 clip(float(bounds[s + 1]), float(bounds[s]));
    for (size_t next : orders[s % 2]) {  // farthest centre first in even slices, nearest first in odd ones
      const MediumPart& part = *parts[next];
      if (!(part.z1 > bounds[s + 1] && part.z0 < bounds[s])) continue;
      for (VolumeRenderer* v : part.draws) {
        vk::colorFeedbackBarrier(cmd);  // the blending reads the draws before it
        v->draw(cmd, targets, timer_, clip);
      }
    }
  }
}

size_t Renderer::slabCount(size_t sceneVolume) const {
  return size_t(std::count_if(drawn_.begin(), drawn_.end(), [&](const DrawnVolume& d) { return d.sceneVolume == sceneVolume; }));
}

size_t Renderer::volumeGpuBytes() const {
  size_t bytes = 0;
  for (const auto& v : volumes_) bytes += v->gpuBytes();
  return bytes;
}

void Renderer::opaquePass(VkCommandBuffer cmd, const Camera&, FrameStats& stats, const vk::Image& target,
                          const glm::vec4& clearColor) {
  timer_.begin(cmd, "opaque");
  // The previous frame's contents are discarded (UNDEFINED); colour is cleared to the background.
  vk::imageBarrier(cmd, target, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                   VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT);
  vk::imageBarrier(cmd, depth_, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL,
                   VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, 0,
                   VK_PIPELINE_STAGE_2_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_2_LATE_FRAGMENT_TESTS_BIT,
                   VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT | VK_ACCESS_2_DEPTH_STENCIL_ATTACHMENT_READ_BIT);
  VkClearColorValue clear{{clearColor.r, clearColor.g, clearColor.b, clearColor.a}};
  vk::beginRendering(cmd, target, &clear, depth_, VK_IMAGE_LAYOUT_DEPTH_ATTACHMENT_OPTIMAL, true);
  std::vector<vk::Descriptor> frame = {vk::Descriptor::uniformBuffer(frameUniforms_.handle())};
  if (skyPipeline_) {
    vk::bindPipeline(ctx_, cmd, skyPipeline_, frame);
    vkCmdDraw(cmd, 3, 1, 0, 0);
  }
  const vk::Descriptor volumeShadow = vk::Descriptor::sampledImage(volumeShadowSampler_.handle(), volumeShadowImage_.view());
  const vk::Descriptor skyShadow = vk::Descriptor::sampledImage(volumeShadowSampler_.handle(), skyVisibilityImage_.view());
  if (opaquePipeline_) {
    vk::bindPipeline(ctx_, cmd, opaquePipeline_, {frame[0], volumeShadow, skyShadow});
    VkDeviceSize offset = 0;
    VkBuffer vb = groundVertices_.handle();
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdDraw(cmd, 4, 1, 0, 0);
    stats.triangles += 2;
  }
  if (terrain_) terrain_->recordTerrain(ctx_, cmd, frameUniforms_.handle(), volumeShadow, skyShadow);
  vkCmdEndRendering(cmd);
  timer_.end(cmd);
}

ImageRGBA Renderer::readback() {
  NEBEL_CHECK(colorWritten_, "readback before any frame");
  return readTarget(color_);
}

ImageRGBA Renderer::readTarget(const vk::Image& target) {
  ImageRGBA img;
  img.width = width_;
  img.height = height_;
  size_t bytes = size_t(width_) * size_t(height_) * 4 * sizeof(float);
  vk::Buffer staging(ctx_, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, "readback");
  ctx_.submitOnce([&](VkCommandBuffer cmd) {
    // The last pass left the target as a colour attachment; copy it out after its writes.
    vk::imageBarrier(cmd, target, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {uint32_t(width_), uint32_t(height_), 1};
    vkCmdCopyImageToBuffer(cmd, target.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, staging.handle(), 1, &region);
    vk::imageBarrier(cmd, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COPY_BIT, 0, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                     VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
  });
  img.pixels.resize(size_t(width_) * size_t(height_) * 4);
  std::memcpy(img.pixels.data(), staging.mapped(), bytes);
  return img;
}

Renderer::Layers Renderer::renderLayers() {
  NEBEL_CHECK(colorWritten_, "renderLayers before any frame");
  const Camera camera = Camera::fromDesc(lastCamera_, width_, height_);
  if (!layerTarget_.handle()) layerTarget_ = makeColorTarget(ctx_, width_, height_);
  const gpu::FrameUniforms frame = uniformsFor(camera);
  // One layer: the opaque pass with the frame's uniforms changed by `adjust`, then `media` (fog or
  // volumes) into the layer's target cleared to nothing, read back. Each waits for the last.
  auto layer = [&](auto adjust, const glm::vec4& clear, auto media) {
    gpu::FrameUniforms f = frame;
    adjust(f);
    frameUniforms_.write(&f, 1);
    FrameStats ignored;
    submitter_.submit([&](VkCommandBuffer cmd) {
      timer_.reset(cmd);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT, VK_ACCESS_2_MEMORY_READ_BIT | VK_ACCESS_2_MEMORY_WRITE_BIT);
      opaquePass(cmd, camera, ignored, layerTarget_, clear);
      media(cmd);
    });
    submitter_.wait();
    (void)timer_.read();
    return readTarget(layerTarget_);
  };
  auto none = [](VkCommandBuffer) {};
  auto same = [](gpu::FrameUniforms&) {};
  // The media passes draw over a target cleared to nothing, after the opaque pass's depth.
  auto clearedFor = [&](VkCommandBuffer cmd) {
    mediaBarrier(cmd);
    VkClearColorValue zero{{0.0f, 0.0f, 0.0f, 0.0f}};
    vk::beginRendering(cmd, layerTarget_, &zero, depth_, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
    vkCmdEndRendering(cmd);
    vk::colorFeedbackBarrier(cmd);
  };
  const bool haze = frame.hazeEye.w != 0.0f;
  Layers out;
  out.surfaces = layer([](gpu::FrameUniforms& f) { f.hazeEye = glm::vec4(0.0f); }, glm::vec4(scene_.image.background, 0.0f), none);
  for (size_t i = 3; i < out.surfaces.pixels.size(); i += 4) out.surfaces.pixels[i] = 1.0f;
  auto mode = [](int m) { return [m](gpu::FrameUniforms& f) { f.layer.x = float(m); }; };
  const glm::vec4 nothing(0.0f);
  if (haze) {
    out.hazeAlpha = layer(mode(NEBEL_LAYER_HAZE_ALPHA), nothing, none);
    out.hazeScatter = layer(mode(NEBEL_LAYER_HAZE_SCATTER), nothing, none);
    for (size_t i = 0; i < out.hazeAlpha.pixels.size(); i += 4)
      out.hazeAlpha.pixels[i + 3] = (out.hazeAlpha.pixels[i] + out.hazeAlpha.pixels[i + 1] + out.hazeAlpha.pixels[i + 2]) / 3.0f;
  } else {
    out.hazeAlpha = out.hazeScatter = ImageRGBA{width_, height_, std::vector<float>(size_t(width_) * size_t(height_) * 4, 0.0f)};
  }
  out.distance = layer(mode(NEBEL_LAYER_DISTANCE), glm::vec4(NEBEL_NO_SURFACE, 0.0f, 0.0f, 0.0f), none);
  const bool fog = terrain_ && terrain_->hasFog();
  // With volumes the `preintegrated` fog layers are drawn with them, interleaved as in the frame, so
  // they are in the volumes layer (the fog layer holds the PCP fog, which the volumes' pieces give back
  // where they would hide it): volumes over fog is then the beauty.
  const bool volumes = !volumes_.empty();
  out.fog = layer(same, nothing, [&](VkCommandBuffer cmd) {
    clearedFor(cmd);
    if (fog) fogPass(cmd, camera, layerTarget_, true, !volumes);
  });
  out.volumes = layer(same, nothing, [&](VkCommandBuffer cmd) {
    clearedFor(cmd);
    if (volumes) volumePasses(cmd, camera, layerTarget_, nullptr, true);
  });
  out.mediaDistance = layer(mode(NEBEL_LAYER_MEDIA_DEPTH), nothing, [&](VkCommandBuffer cmd) {
    clearedFor(cmd);
    if (fog) fogPass(cmd, camera, layerTarget_, /*additive=*/false, !volumes);
    if (volumes) volumePasses(cmd, camera, layerTarget_, nullptr, true);
  });
  out.transmittance = out.surfaces;
  for (size_t i = 0; i < out.transmittance.pixels.size(); i += 4)
    for (size_t c = 0; c < 4; ++c)
      out.transmittance.pixels[i + c] = c == 3 ? 1.0f
                                               : (1.0f - out.volumes.pixels[i + 3]) * (1.0f - out.fog.pixels[i + 3]) *
                                                     (1.0f - out.hazeAlpha.pixels[i + c]);
  for (size_t i = 0; i < out.mediaDistance.pixels.size(); i += 4) {
    float* p = &out.mediaDistance.pixels[i];
    p[0] = p[3] > 0.0f ? p[0] / p[3] : float(NEBEL_NO_SURFACE);
    p[1] = p[2] = 0.0f;
  }
  frameUniforms_.write(&frame, 1);
  return out;
}

}  // namespace nebel
