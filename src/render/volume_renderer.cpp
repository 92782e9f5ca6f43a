// One volume on the GPU: uploads (mesh, transfer functions, the pre-integration table built by a
// compute pass) and the per-frame passes: 1. cull + keys, 2. indirect arguments, 3. radix sort (not
// for PCP: emission adds in any order), 4. per chunk: classify into fans, then rasterise them.
#include "render/volume_renderer.h"

#include "core/error.h"
#include "optics/gpu_layout.h"
#include "render/gpu_types.h"
#include "render/renderer.h"
#include "terrain/terrain_lod.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <bit>
#include <numbers>
#include <cstring>

namespace nebel {
namespace {
// Half the resolution per axis (ceil): each texel the mean of the up to 2x2x2 texels it covers.
DensityGrid halved(const DensityGrid& g) {
  DensityGrid h;
  h.dims = (g.dims + 1) / 2;
  h.worldFromLattice = g.worldFromLattice;
  h.values.assign(size_t(h.dims.x) * size_t(h.dims.y) * size_t(h.dims.z), 0.0f);
  for (int z = 0; z < h.dims.z; ++z)
    for (int y = 0; y < h.dims.y; ++y)
      for (int x = 0; x < h.dims.x; ++x) {
        double sum = 0.0;
        int n = 0;
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              glm::ivec3 p(2 * x + dx, 2 * y + dy, 2 * z + dz);
              if (p.x >= g.dims.x || p.y >= g.dims.y || p.z >= g.dims.z) continue;
              sum += g.at(p.x, p.y, p.z);
              ++n;
            }
        h.values[size_t(x) + size_t(h.dims.x) * (size_t(y) + size_t(h.dims.y) * size_t(z))] = float(sum / n);
      }
  return h;
}


constexpr uint32_t kCellStride = 9;        // glsl/volume_common.glsl CELL_STRIDE
constexpr uint32_t kMaxChunks = 64;        // glsl/volume_args.comp
constexpr uint32_t kFanVertexBytes = 32;   // glsl/volume_classify.comp FanVertex
constexpr uint32_t kLodTetBytes = 32;      // glsl/volume_common.glsl LOD_STRIDE uints: 4 lattice points, 4 values
constexpr uint32_t kCellVertexBytes = 64;  // glsl/volume_classify_cells.comp CellVertex
constexpr VkDeviceSize kMaxFanBytes = 80u << 20;  // one chunk's vertices: within lavapipe's 128 MiB storage range
constexpr VkDeviceSize kDrawArgsOffset = kMaxChunks * 16;

struct ArgsPush {
  uint32_t chunkTets;
  uint32_t chunkCount;
  uint32_t indicesPerPrimitive;
};
struct ClassifyPush {
  uint32_t chunkFirst;
  uint32_t chunkTets;
};


const char* fragmentShader(VolumeMethod m, bool cells) {
  switch (m) {
    case VolumeMethod::Exact: return cells ? "volume_cells_exact.frag" : "volume_exact.frag";
    case VolumeMethod::Pcp: return cells ? "volume_cells_pcp.frag" : "volume_pcp.frag";
    default: return cells ? "volume_cells_preint.frag" : "volume_preint.frag";
  }
}

uint32_t methodId(VolumeMethod m) {
  switch (m) {
    case VolumeMethod::Exact: return NEBEL_METHOD_EXACT;
    case VolumeMethod::Pcp: return NEBEL_METHOD_PCP;
    default: return NEBEL_METHOD_PREINTEGRATED;
  }
}

}  // namespace

VolumeRenderer::VolumeRenderer(vk::Context& ctx, const VolumeDesc& desc, const LatticeMesh& mesh,
                               const QualityDesc& quality, bool opaqueDepth, const LightingParams* lighting,
                               const LatticeMesh* whole)
    : ctx_(ctx), method_(desc.method), label_(desc.file.empty() ? std::string("a procedural volume") : desc.file.string()) {
  tetCount_ = mesh.tetCount();
  if (mesh.cells.size() > (size_t(1) << 32) / 6)
    fail("{}: {} cells are more than one volume can hold (715 M)", desc.file.string(), mesh.cells.size());
  cellCount_ = uint32_t(mesh.cells.size());
  vertexDims_ = mesh.vertexDims;
  if (vertexDims_.x > 2048 || vertexDims_.y > 2048 || vertexDims_.z > 1024)
    fail("{}: the grid spans {}x{}x{} voxels; at most 2048x2048x1024 per volume", desc.file.string(), vertexDims_.x,
         vertexDims_.y, vertexDims_.z);
  worldFromLattice_ = mesh.worldFromLattice;
  latticeFromWorld_ = glm::inverse(worldFromLattice_);
  originWorld_ = glm::dvec3(worldFromLattice_[3]);
  glm::dvec3 lo, hi;
  mesh.worldBounds(lo, hi);
  boundsCentre_ = 0.5 * (lo + hi);
  boundsRadius_ = 0.5 * glm::length(hi - lo);
  // quality.sort_key centroid: 20-bit distances (5 radix passes; 1e-6 of the volume's depth a step).
  centroidKey_ = quality.sortKey == SortKey::Centroid;
  maxKey_ = centroidKey_ ? (1u << 20) - 1u : 4u * uint32_t(vertexDims_.x + vertexDims_.y + vertexDims_.z) + 3u;
  glm::vec3 e0 = desc.emission.eval(0.0f);
  if (e0 == glm::vec3(0.0f) && desc.absorption.eval(0.0f) == 0.0f) flags_ |= NEBEL_ZERO_IS_EMPTY;
  cells_mode_ = quality.primitive == VolumePrimitive::Cells && !(quality.lodErrorPixels > 0.0);  // LOD draws tets
  if (cells_mode_) {
    flags_ |= NEBEL_CELLS;
    vertsPerPrim_ = 8;
    indicesPerPrim_ = 18;
  }

  // Mesh: vertex positions relative to the lattice origin (subtracted in double), cells as 9 uints. With
  // LOD the per-frame tet list carries its lattice points and values, so the mesh is not uploaded (a
  // 512^3 cloud's mesh would be ~0.9 GB of device memory for nothing).
  const bool lod = quality.lodErrorPixels > 0.0;
  std::vector<gpu::VolumeVertex> verts(lod ? 0 : mesh.values.size());
  for (size_t v = 0; v < verts.size(); ++v)
    verts[v].positionValue = glm::vec4(glm::vec3(mesh.vertexWorld(uint32_t(v)) - originWorld_), mesh.values[v]);
  std::vector<uint32_t> cells(lod ? 0 : size_t(cellCount_) * kCellStride);
  for (size_t c = 0; !lod && c < mesh.cells.size(); ++c) {
    for (int k = 0; k < 8; ++k) cells[c * kCellStride + size_t(k)] = mesh.cells[c].corners[size_t(k)];
    glm::ivec3 p = mesh.cells[c].cell;
    cells[c * kCellStride + 8] = uint32_t(p.x) | uint32_t(p.y) << 11 | uint32_t(p.z) << 22;
  }
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  vertices_ = vk::uploadBuffer(ctx, verts.data(), verts.size() * sizeof(gpu::VolumeVertex), storage, "vertices");
  cells_ = vk::uploadBuffer(ctx, cells.data(), cells.size() * sizeof(uint32_t), storage, "cells");
  // Optics cloud: g per vertex from the radiance pass; the table (and the exact fallback) integrate the
  // stand-in functions of s = g at rho_max: emission kappa(g) = g x rho_max, absorption rho_max.
  TransferRGB emission = desc.emission;
  TransferScalar absorption = desc.absorption;
  if (lod) {
    setUpLod(mesh, quality);
    flags_ |= NEBEL_LOD;
  }
  if (desc.optics == VolumeOptics::Cloud) {
    NEBEL_CHECK(lighting != nullptr, "{}: a cloud volume needs its lighting", desc.file.string());
    setUpCloud(mesh, whole ? *whole : mesh, *lighting);
    flags_ |= NEBEL_CLOUD;
    emission.knots = {0.0f, float(gMax_)};
    emission.values = {glm::vec3(0.0f), glm::vec3(float(gMax_ * rhoMax_))};
    absorption.knots = {0.0f, float(gMax_)};
    absorption.values = {float(rhoMax_), float(rhoMax_)};
  }
  GpuTransfer transfer = packTransferGpu(emission, absorption);
  if (transfer.knots.size() > kGpuMaxTransferKnots)
    fail("{}: the transfer functions have {} distinct knots; at most {}", desc.file.string(), transfer.knots.size(),
         kGpuMaxTransferKnots);
  std::vector<std::byte> tb = transfer.bytes();
  transfer_ = vk::uploadBuffer(ctx, tb.data(), tb.size(), storage, "transfer");

  // Every primitive (tet, or cell) may be visible; with LOD the most tets the hierarchy may select. The
  // longest segment: a cell's diagonal, or with LOD a root cube's (the coarsest tets).
  size_t tets = lod_ ? size_t(lodCapacity_) : std::max<size_t>(cells_mode_ ? cellCount_ : tetCount_, 1);
  double sMax = cloud_ ? gMax_ : std::max<double>((whole ? *whole : mesh).maxValue(), 1e-30);
  double lMax = mesh.maxTetEdgeMetres() * (lod_ ? double(hierarchy_->rootSize()) : 1.0);
  setUpPasses(tets, emission, absorption, sMax, lMax, quality, opaqueDepth);
}

VolumeRenderer::VolumeRenderer(vk::Context& ctx, const HomogeneousMedium& medium, const QualityDesc& quality,
                               bool opaqueDepth, std::string passPrefix)
    : ctx_(ctx), method_(VolumeMethod::Preintegrated), label_(medium.label), passPrefix_(std::move(passPrefix)) {
  // The per-frame list is explicit tets in drawing order: the LOD path's drawing, without its hierarchy.
  lod_ = explicit_ = true;
  flags_ = NEBEL_LOD | NEBEL_EXPLICIT;
  lodCapacity_ = uint32_t(std::min<size_t>(std::max<uint32_t>(medium.maxTets, 1),
                                           ctx_.properties.limits.maxStorageBufferRange / sizeof(ExplicitTet)));
  // Constant e and rho on s in [0, 1]: every vertex carries s = 1, so only the table's l axis varies.
  TransferRGB emission;
  emission.knots = {0.0f, 1.0f};
  emission.values = {medium.emission, medium.emission};
  TransferScalar absorption;
  absorption.knots = {0.0f, 1.0f};
  absorption.values = {medium.absorption, medium.absorption};
  GpuTransfer transfer = packTransferGpu(emission, absorption);
  std::vector<std::byte> tb = transfer.bytes();
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  transfer_ = vk::uploadBuffer(ctx, tb.data(), tb.size(), storage, "transfer");
  vertices_ = vk::Buffer(ctx, 16, storage, false, "vertices");  // bound, never read
  cells_ = vk::Buffer(ctx, 16, storage, false, "cells");
  setUpPasses(lodCapacity_, emission, absorption, 1.0, medium.longestSegmentMetres, quality, opaqueDepth);
  ensureLodList(sizeof(ExplicitTet), sizeof(ExplicitTet));
  *static_cast<uint32_t*>(count_.mapped()) = 0;
}

void VolumeRenderer::setUpPasses(size_t tets, const TransferRGB& emission, const TransferScalar& absorption,
                                 double sMax, double lMaxMetres, const QualityDesc& quality, bool opaqueDepth) {
  vk::Context& ctx = ctx_;
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  // With LOD (or explicit tets) the drawing order comes with the list, and pcp draws in any order: no keys.
  size_t listed = lod_ ? 1 : tets, sorted = method_ == VolumeMethod::Pcp ? 1 : listed;
  keys_ = vk::Buffer(ctx, sorted * 4, storage, false, "keys");
  count_ = vk::Buffer(ctx, 16, storage | VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, "count");
  args_ = vk::Buffer(ctx, kDrawArgsOffset + kMaxChunks * 32, storage | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, false, "args");
  uint32_t vertexBytes = cells_mode_ ? kCellVertexBytes : kFanVertexBytes;
  chunkTets_ = uint32_t(std::min<size_t>(tets, kMaxFanBytes / (vertsPerPrim_ * vertexBytes)));
  chunkCount_ = uint32_t((tets + chunkTets_ - 1) / chunkTets_);
  if (chunkCount_ > kMaxChunks) fail("{}: {} tets are more than {} chunks of {}", label_, tets, kMaxChunks, chunkTets_);
  ids_ = vk::Buffer(ctx, listed * 4, storage | VK_BUFFER_USAGE_TRANSFER_SRC_BIT, false, "ids");
  fans_ = vk::Buffer(ctx, VkDeviceSize(chunkTets_) * vertsPerPrim_ * vertexBytes,
                     storage | VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, false, "fans");
  std::vector<uint32_t> indices(size_t(chunkTets_) * indicesPerPrim_);
  // Tets: the fan around the thick vertex (slot 0). Cells: a fan over the silhouette's 8 slots.
  const uint32_t tetFan[12] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1};
  const uint32_t cellFan[18] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 7};
  const uint32_t* pattern = cells_mode_ ? cellFan : tetFan;
  for (uint32_t t = 0; t < chunkTets_; ++t)
    for (uint32_t k = 0; k < indicesPerPrim_; ++k) indices[size_t(t) * indicesPerPrim_ + k] = t * vertsPerPrim_ + pattern[k];
  fanIndices_ = vk::uploadBuffer(ctx, indices.data(), indices.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT, "fan indices");
  if (method_ != VolumeMethod::Pcp && !lod_) sort_ = std::make_unique<RadixSort>(ctx, uint32_t(tets));
  uniforms_ = vk::Buffer(ctx, sizeof(gpu::VolumeUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true, "volume");

  tableSampler_ = vk::Sampler(ctx, VK_FILTER_LINEAR);
  depthSampler_ = vk::Sampler(ctx, VK_FILTER_NEAREST);
  if (method_ == VolumeMethod::Preintegrated)
    buildTable(emission, absorption, 0.0, sMax, lMaxMetres, quality);

  const VkDescriptorType U = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, S = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                         T = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
  cull_ = vk::makeComputePipeline(ctx, "volume_cull.comp", {U, U, S, S, S, S, S}, 0, {centroidKey_ ? 1u : 0u});
  argsPipeline_ = vk::makeComputePipeline(ctx, "volume_args.comp", {S, S}, sizeof(ArgsPush));
  classify_ = vk::makeComputePipeline(ctx, cells_mode_ ? "volume_classify_cells.comp" : "volume_classify.comp",
                                      {U, U, S, S, S, S, S}, sizeof(ClassifyPush));
  vk::GraphicsPipelineDesc g;
  g.vertexShader = cells_mode_ ? "volume_cells.vert" : "volume.vert";
  g.fragmentShader = fragmentShader(method_, cells_mode_);
  g.bindings = {U, U, S, S, T, S, S};
  if (method_ == VolumeMethod::Preintegrated) g.bindings.push_back(T);
  g.vertexBindings = {{0, vertexBytes, VK_VERTEX_INPUT_RATE_VERTEX}};
  if (cells_mode_)
    g.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0},
                          {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 16},
                          {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 32},
                          {3, 0, VK_FORMAT_R32_UINT, 48},
                          {4, 0, VK_FORMAT_R32_UINT, 52}};
  else
    g.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, 0},
                          {1, 0, VK_FORMAT_R32G32B32_SFLOAT, 16},
                          {2, 0, VK_FORMAT_R32_UINT, 28}};
  g.colorFormat = kColorFormat;
  g.depthFormat = kDepthFormat;
  // With opaque surfaces, early rejection of fans whose front lies behind them; without, the test only
  // costs (14% of the raster time on a 48^3 cloud at 512x512 on lavapipe). Segments are clipped
  // against the depth per fragment either way.
  g.depthTest = opaqueDepth;
  g.depthWrite = false;
  g.blend = method_ == VolumeMethod::Pcp ? vk::Blend::Additive : vk::Blend::Premultiplied;
  // The table's exact fallback only where a segment (at most the longest tet edge) can need it.
  bool fallback = method_ == VolumeMethod::Preintegrated &&
                  (cloud_ ? rhoMax_ * preint_.lMax > NEBEL_CLOUD_MAX_DEPTH_CHANGE
                          : preint_.lMax * rhoSlopePerTexel_ > NEBEL_TABLE_MAX_TEXEL_DEPTH);
  g.fragmentConstants = {fallback ? 1u : 0u, cloud_ ? 1u : 0u};
  raster_ = vk::makeGraphicsPipeline(ctx, g);

  gpuBytes_ = vertices_.size() + cells_.size() + transfer_.size() + keys_.size() + ids_.size() + fans_.size() +
              fanIndices_.size() + (sort_ ? sort_->scratchBytes() : 0) +
              (method_ == VolumeMethod::Preintegrated ? preint_.texelCount() * tableTexelBytes_ : 0) +
              (cloud_ ? radiance_.size() : 0) +
              (lit_ ? size_t(vertexDims_.x) * size_t(vertexDims_.y) * size_t(vertexDims_.z) * 4 : 0);
}

void VolumeRenderer::setUpCloud(const LatticeMesh& mesh, const LatticeMesh& whole, const LightingParams& lighting) {
  cloud_ = true;
  cloudK_ = lighting.extinctionPerDensity;
  albedo_ = lighting.albedo;
  vertexCount_ = uint32_t(mesh.values.size());
  lit_ = radianceUpperBound(lighting) > 0.0;
  gMax_ = std::max(radianceUpperBound(lighting), 1e-6);
  rhoMax_ = cloudK_ * std::max<double>(whole.maxValue(), 1e-30);
  DensityGrid grid = denseGridOf(whole);  // the shadows of every slab
  if (lod_) {
    // The hierarchy's tets have lattice points for vertices: g at every point of the grid.
    size_t points = grid.values.size(), range = ctx_.properties.limits.maxStorageBufferRange;
    if (points * sizeof(gpu::VolumeVertex) > range)
      fail("{}: a lit cloud with quality.lod_error needs g at all {} lattice points; at most {} (maxStorageBufferRange "
           "{} bytes)",
           label_, points, range / sizeof(gpu::VolumeVertex), range);
    std::vector<gpu::VolumeVertex> dense(lit_ ? points : 0);
    for (int z = 0; lit_ && z < grid.dims.z; ++z)
      for (int y = 0; y < grid.dims.y; ++y)
        for (int x = 0; x < grid.dims.x; ++x) {
          size_t i = size_t(x) + size_t(grid.dims.x) * (size_t(y) + size_t(grid.dims.y) * size_t(z));
          glm::dvec3 w = glm::dvec3(worldFromLattice_ * glm::dvec4(x, y, z, 1.0)) - originWorld_;
          dense[i].positionValue = glm::vec4(glm::vec3(w), grid.values[i]);
        }
    if (lit_)
      denseVertices_ = vk::uploadBuffer(ctx_, dense.data(), dense.size() * sizeof(gpu::VolumeVertex),
                                        VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "dense vertices");
    vertexCount_ = uint32_t(points);
  }
  radiance_ = vk::Buffer(ctx_, std::max<VkDeviceSize>(VkDeviceSize(vertexCount_) * 16, 16),
                         VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                         false, "radiance");
  if (!lit_) return;  // g = 0 (recordRadiance clears the buffer): no density image and no lighting pass
  // The density image: a grid beyond maxImageDimension3D is halved (2x2x2 means) until it fits; the
  // radiance pass samples it in normalised coordinates, so it then sees a smoother cloud.
  const int maxDim = int(std::min<uint32_t>(ctx_.properties.limits.maxImageDimension3D, 1u << 30));
  const glm::ivec3 fullDims = grid.dims;
  while (grid.dims.x > maxDim || grid.dims.y > maxDim || grid.dims.z > maxDim) grid = halved(grid);
  if (grid.dims != fullDims)
    notices_.push_back(fmt::format("{}: the {}x{}x{} density grid exceeds maxImageDimension3D {}: lit from a {}x{}x{} copy",
                                   label_, fullDims.x, fullDims.y, fullDims.z, maxDim, grid.dims.x, grid.dims.y,
                                   grid.dims.z));
  density_ = vk::uploadImage3D(ctx_, VK_FORMAT_R32_SFLOAT, {uint32_t(grid.dims.x), uint32_t(grid.dims.y), uint32_t(grid.dims.z)},
                               grid.values.data(), grid.values.size() * sizeof(float), "density");
  densitySampler_ = vk::Sampler(ctx_, VK_FILTER_LINEAR);
  GpuLightingUniforms lu = packLightingUniforms(mesh, lighting);
  lu.vertexDims.w = int(vertexCount_);  // with LOD: every lattice point
  lightingUniforms_ = vk::uploadBuffer(ctx_, &lu, sizeof lu, VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, "lighting");
  radiancePass_ = vk::makeComputePipeline(ctx_, "radiance.comp",
                                          {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                          0);
}

// The `radiance` pass: g at every vertex, once (the sun and the cloud do not move), in the first frame.
void VolumeRenderer::recordRadiance(VkCommandBuffer cmd, vk::PassTimer& timer) {
  radianceDone_ = true;
  if (!lit_) {  // no sun and no sky: g = 0, no lighting pass
    vkCmdFillBuffer(cmd, radiance_.handle(), 0, VK_WHOLE_SIZE, 0);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                      VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
    return;
  }
  timer.begin(cmd, "radiance");
  vk::bindPipeline(ctx_, cmd, radiancePass_,
                   {vk::Descriptor::uniformBuffer(lightingUniforms_.handle()),
                    vk::Descriptor::sampledImage(densitySampler_.handle(), density_.view()),
                    vk::Descriptor::storageBuffer(lod_ ? denseVertices_.handle() : vertices_.handle()),
                    vk::Descriptor::storageBuffer(radiance_.handle())});
  uint32_t groups = (vertexCount_ + 63) / 64;
  uint32_t gx = std::min<uint32_t>(std::max(groups, 1u), 65535u), gy = (groups + gx - 1) / gx;
  vkCmdDispatch(cmd, gx, std::max(gy, 1u), 1);
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_2_COPY_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
  timer.end(cmd);
}

void VolumeRenderer::setUpLod(const LatticeMesh& mesh, const QualityDesc& quality) {
  lod_ = true;
  lodError_ = quality.lodErrorPixels;
  DensityGrid grid = denseGridOf(mesh);
  dense_ = std::move(grid.values);
  hierarchy_ = std::make_unique<TetHierarchy>(vertexDims_, std::span<const float>(dense_));
  glm::ivec3 p = hierarchy_->paddedDims();
  size_t leaves = 6 * size_t(p.x - 1) * size_t(p.y - 1) * size_t(p.z - 1);
  // One frame's list stays within a storage buffer's range (128 MiB on lavapipe: 4 M tets).
  lodCapacity_ = uint32_t(std::min<size_t>(std::max<size_t>(leaves, 1),
                                           ctx_.properties.limits.maxStorageBufferRange / kLodTetBytes));
}

uint32_t VolumeRenderer::selectLod(const Camera& camera) {
  std::array<glm::dvec4, 6> planes = camera.frustumPlanes();
  LodView view = makeLodView(worldFromLattice_, camera.eye, camera.fovYDeg(), camera.height, &planes);
  lodScratch_.clear();
  lastLod_ = hierarchy_->select(view, lodError_, lodScratch_);
  if (lodScratch_.size() > lodCapacity_)
    fail("quality.lod_error {}: {} tets in one frame, more than {}: raise the error", lodError_, lodScratch_.size(),
         lodCapacity_);
  ensureLodList(VkDeviceSize(std::max<size_t>(lodScratch_.size(), 1)) * kLodTetBytes, kLodTetBytes);
  const bool skipEmpty = (flags_ & NEBEL_ZERO_IS_EMPTY) != 0;
  uint32_t* out = static_cast<uint32_t*>(lodTets_.mapped());
  uint32_t n = 0;
  for (const LodTet& t : lodScratch_) {
    float v[4];
    bool any = false;
    for (int j = 0; j < 4; ++j) {
      v[j] = latticeValue(vertexDims_, dense_, unpackLattice(t.v[j]));
      any = any || v[j] != 0.0f;
    }
    if (skipEmpty && !any) continue;  // e = rho = 0 everywhere in it
    for (int j = 0; j < 4; ++j) {
      out[size_t(n) * 8 + size_t(j)] = t.v[j];
      out[size_t(n) * 8 + 4 + size_t(j)] = std::bit_cast<uint32_t>(v[j]);
    }
    ++n;
  }
  *static_cast<uint32_t*>(count_.mapped()) = n;  // read by the argument pass after the submit
  return n;
}

void VolumeRenderer::ensureLodList(VkDeviceSize need, VkDeviceSize bytesPerTet) {
  if (lodTets_.handle() && lodTets_.size() >= need) return;
  // The previous frame has completed (one frame in flight): the old list can go.
  VkDeviceSize bytes = std::min<VkDeviceSize>(std::max<VkDeviceSize>(need + need / 2, 4096 * bytesPerTet),
                                              VkDeviceSize(lodCapacity_) * bytesPerTet);
  lodTets_ = vk::Buffer(ctx_, std::max(bytes, need), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true, "lod tets");
}

void VolumeRenderer::setExplicitTets(std::span<const ExplicitTet> tets) {
  NEBEL_CHECK(explicit_, "{}: explicit tets for a lattice volume", label_);
  if (tets.size() > lodCapacity_)
    fail("{}: {} tets in one frame, more than {}: lower the terrain's lod.res", label_, tets.size(), lodCapacity_);
  ensureLodList(VkDeviceSize(std::max<size_t>(tets.size(), 1)) * sizeof(ExplicitTet), sizeof(ExplicitTet));
  if (!tets.empty()) std::memcpy(lodTets_.mapped(), tets.data(), tets.size_bytes());
  *static_cast<uint32_t*>(count_.mapped()) = uint32_t(tets.size());  // read by the argument pass after the submit
}

std::vector<glm::vec4> VolumeRenderer::readRadiance() const {
  std::vector<glm::vec4> out;
  if (!cloud_ || !radianceDone_ || vertexCount_ == 0) return out;
  out.resize(vertexCount_);
  vk::readBuffer(ctx_, radiance_.handle(), VkDeviceSize(vertexCount_) * 16, out.data(), "radiance readback");
  return out;
}

VolumeRenderer::~VolumeRenderer() { vkDeviceWaitIdle(ctx_.device); }

void VolumeRenderer::buildTable(const TransferRGB& emission, const TransferScalar& absorption, double sMin, double sMax,
                                double lMax, const QualityDesc& quality) {
  preint_ = makePreintParams(emission, absorption, sMin, sMax, std::max(lMax, 1e-30), quality.preintTable,
                             quality.preintLAxis == PreintLAxis::Linear ? PreintAxis::Linear : PreintAxis::Log1p);
  glm::ivec3 n = preint_.resolution;
  // The largest change of extinction across one scalar texel (rho is piecewise linear: its steepest piece).
  double slope = 0.0;
  for (size_t k = 1; k < absorption.knots.size(); ++k)
    slope = std::max(slope, std::abs(double(absorption.values[k] - absorption.values[k - 1])) /
                                double(absorption.knots[k] - absorption.knots[k - 1]));
  rhoSlopePerTexel_ = slope * (preint_.sMax - preint_.sMin) / double(std::max(1, std::min(n.x, n.y) - 1));
  VkExtent3D extent{uint32_t(n.x), uint32_t(n.y), uint32_t(n.z)};
  // The compute pass writes RGBA32F (a storage image's format is fixed in the shader); a half table is
  // that image blitted (converted texel by texel, same size: no filtering) into RGBA16F.
  const bool half = quality.preintPrecision == PreintPrecision::Half;
  tableTexelBytes_ = half ? 8 : 16;
  vk::Image built(ctx_, VK_IMAGE_TYPE_3D, VK_FORMAT_R32G32B32A32_SFLOAT, extent,
                  VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                  VK_IMAGE_ASPECT_COLOR_BIT, "preint table");
  if (half)
    table_ = vk::Image(ctx_, VK_IMAGE_TYPE_3D, VK_FORMAT_R16G16B16A16_SFLOAT, extent,
                       VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                       VK_IMAGE_ASPECT_COLOR_BIT, "preint table (half)");
  vk::Pipeline build = vk::makeComputePipeline(ctx_, "preint_table.comp",
                                               {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                               sizeof(PreintPushConstants));
  PreintPushConstants pc = preint_.pushConstants();
  ctx_.submitOnce([&](VkCommandBuffer cmd) {
    vk::imageBarrier(cmd, built, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_NONE, 0,
                     VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    vk::bindPipeline(ctx_, cmd, build,
                     {vk::Descriptor::storageImage(built.view()), vk::Descriptor::storageBuffer(transfer_.handle())}, &pc,
                     sizeof pc);
    auto groups = [](int v) { return uint32_t((v + kPreintLocalSize - 1) / kPreintLocalSize); };
    vkCmdDispatch(cmd, groups(n.x), groups(n.y), groups(n.z));
    if (!half) {
      // The table is only sampled from now on.
      vk::imageBarrier(cmd, built, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
      return;
    }
    // Half: the float table is the blit's source, the half one its destination, then only sampled.
    vk::imageBarrier(cmd, built, VK_IMAGE_LAYOUT_GENERAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_READ_BIT);
    vk::imageBarrier(cmd, table_, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE,
                     0, VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkImageBlit region{};
    region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.dstSubresource = region.srcSubresource;
    region.srcOffsets[1] = {n.x, n.y, n.z};
    region.dstOffsets[1] = region.srcOffsets[1];
    vkCmdBlitImage(cmd, built.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, table_.handle(),
                   VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region, VK_FILTER_NEAREST);
    vk::imageBarrier(cmd, table_, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });
  if (!half) table_ = std::move(built);  // else `built` goes now: submitOnce has waited for the blit
}

double VolumeRenderer::distanceFrom(const glm::dvec3& eye) const { return glm::length(boundsCentre_ - eye); }

std::vector<uint32_t> VolumeRenderer::readDrawOrder() const {
  uint32_t n = *static_cast<const uint32_t*>(count_.mapped());
  std::vector<uint32_t> out(n);
  vk::readBuffer(ctx_, ids_.handle(), VkDeviceSize(n) * 4, out.data(), "order readback");
  return out;
}

uint32_t VolumeRenderer::lastVisibleTets() const {
  uint32_t primitives = *static_cast<const uint32_t*>(count_.mapped());
  return cells_mode_ ? primitives * 6 : primitives;  // a cell stands for its 6 tets
}

void VolumeRenderer::record(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                            vk::PassTimer& timer) {
  if (cloud_ && !radianceDone_) recordRadiance(cmd, timer);
  if (lod_ && !explicit_) selectLod(camera);  // before the descriptors: the list's buffer may grow
  gpu::VolumeUniforms u{};
  glm::dmat4 relFromLattice = glm::translate(glm::dmat4(1.0), -camera.eye) * worldFromLattice_;
  relFromLattice[3] = glm::dvec4(originWorld_ - camera.eye, 1.0);  // the same translation, subtracted in double
  u.relFromLattice = glm::mat4(relFromLattice);
  u.latticeFromRel = glm::mat4(glm::inverse(relFromLattice));
  // Centroid keys: maxKey steps over the farthest distance any point of the volume can have.
  float keyPerMetre = centroidKey_ ? float(double(maxKey_) / (distanceFrom(camera.eye) + boundsRadius_ + 1e-30)) : 0.0f;
  u.eyeLattice = glm::vec4(glm::vec3(latticeFromWorld_ * glm::dvec4(camera.eye, 1.0)), keyPerMetre);
  u.vertexDims = glm::ivec4(vertexDims_, 0);
  u.counts = glm::uvec4(cellCount_, maxKey_, flags_, methodId(method_));
  u.tableRange = glm::vec4(float(preint_.sMin), float(preint_.sMax), float(preint_.lMax), float(preint_.lScale));
  u.tableSize = glm::ivec4(preint_.resolution, int(preint_.axis));
  u.tableLimits = glm::vec4(float(rhoSlopePerTexel_), float(rhoMax_), 0.0f, 0.0f);
  u.cloud = glm::vec4(albedo_, float(cloudK_));
  uniforms_.write(&u, 1);

  vk::Descriptor frame = vk::Descriptor::uniformBuffer(targets.frameUniforms);
  vk::Descriptor volume = vk::Descriptor::uniformBuffer(uniforms_.handle());
  vk::Descriptor verts = vk::Descriptor::storageBuffer(vertices_.handle());
  vk::Descriptor cells = vk::Descriptor::storageBuffer(lod_ ? lodTets_.handle() : cells_.handle());
  vk::Descriptor count = vk::Descriptor::storageBuffer(count_.handle());

  if (lod_) {
    // 1-3 with LOD: the hierarchy's cut for this eye, in its (exact) BSP order, selected on the CPU above.
    timer.begin(cmd, passPrefix_ + "args");
    ArgsPush ap{chunkTets_, chunkCount_, indicesPerPrim_};
    vk::bindPipeline(ctx_, cmd, argsPipeline_, {count, vk::Descriptor::storageBuffer(args_.handle())}, &ap, sizeof ap);
    vkCmdDispatch(cmd, 1, 1, 1);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT, VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT);
    timer.end(cmd);
  } else {
    // 1. cull + keys: visible tets append (key, id).
    timer.begin(cmd, passPrefix_ + "cull");
    vkCmdFillBuffer(cmd, count_.handle(), 0, 16, 0);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                      VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    vk::bindPipeline(ctx_, cmd, cull_,
                     {frame, volume, verts, cells, vk::Descriptor::storageBuffer(keys_.handle()),
                      vk::Descriptor::storageBuffer(ids_.handle()), count});
    vkCmdDispatch(cmd, (cellCount_ + 63) / 64, 1, 1);
    // The count and the pairs feed the argument pass, the sort and the classification.
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    // 2. indirect arguments per chunk from the count.
    ArgsPush ap{chunkTets_, chunkCount_, indicesPerPrim_};
    vk::bindPipeline(ctx_, cmd, argsPipeline_, {count, vk::Descriptor::storageBuffer(args_.handle())}, &ap, sizeof ap);
    vkCmdDispatch(cmd, 1, 1, 1);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT, VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT);
    timer.end(cmd);

    // 3. back-to-front order (ascending key); PCP adds emission in any order and skips it.
    if (sort_) {
      timer.begin(cmd, passPrefix_ + "sort");
      sort_->record(cmd, keys_.handle(), ids_.handle(), count_.handle(), 0, uint32_t(std::bit_width(maxKey_)));
      timer.end(cmd);
    }
  }

  // 4. per chunk: fans in sorted order, then one indexed indirect draw of them.
  for (uint32_t chunk = 0; chunk < chunkCount_; ++chunk) {
    timer.begin(cmd, passPrefix_ + "classify");
    ClassifyPush cp{chunk * chunkTets_, chunkTets_};
    vk::bindPipeline(ctx_, cmd, classify_,
                     {frame, volume, verts, cells, vk::Descriptor::storageBuffer(ids_.handle()), count,
                      vk::Descriptor::storageBuffer(fans_.handle())},
                     &cp, sizeof cp);
    vkCmdDispatchIndirect(cmd, args_.handle(), VkDeviceSize(chunk) * 16);
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                      VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, VK_ACCESS_2_VERTEX_ATTRIBUTE_READ_BIT);
    timer.end(cmd);

    timer.begin(cmd, passPrefix_ + "raster");
    // Depth is tested and sampled, never written.
    vk::beginRendering(cmd, targets.color, nullptr, targets.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
    std::vector<vk::Descriptor> d = {frame, volume, verts, cells,
                                     vk::Descriptor::sampledImage(depthSampler_.handle(), targets.depth.view(),
                                                                  VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL),
                                     vk::Descriptor::storageBuffer(transfer_.handle()),
                                     vk::Descriptor::storageBuffer(cloud_ ? radiance_.handle() : vertices_.handle())};
    if (method_ == VolumeMethod::Preintegrated) d.push_back(vk::Descriptor::sampledImage(tableSampler_.handle(), table_.view()));
    vk::bindPipeline(ctx_, cmd, raster_, d);
    VkDeviceSize offset = 0;
    VkBuffer vb = fans_.handle();
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdBindIndexBuffer(cmd, fanIndices_.handle(), 0, VK_INDEX_TYPE_UINT32);
    vkCmdDrawIndexedIndirect(cmd, args_.handle(), kDrawArgsOffset + VkDeviceSize(chunk) * 32, 1, 32);
    vkCmdEndRendering(cmd);
    timer.end(cmd);
    if (chunk + 1 < chunkCount_) {
      // The next chunk's classification overwrites the fans this draw read; its blending reads what this one wrote.
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, 0, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, 0);
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT,
                        VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                        VK_ACCESS_2_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT);
    }
  }
}

}  // namespace nebel
