// One volume: its source, table, radiance pass and raster stage composed (volume_renderer.h). The
// frame's volume passes: 0. radiance (lit clouds, once), 1. the source lists this frame's primitives
// (lattice: cull + keys, 2. indirect arguments, 3. radix sort; LOD and explicit lists: written by the
// CPU, 2. indirect arguments), 4. per chunk: classify into fans, then rasterise them.
#include "render/volume_renderer.h"

#include "core/error.h"
#include "optics/gpu_layout.h"
#include "render/gpu_types.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>

namespace nebel {

VolumeRenderer::VolumeRenderer(vk::Context& ctx, const VolumeDesc& desc, const LatticeMesh& mesh,
                               const QualityDesc& quality, bool opaqueDepth, const LightingParams* lighting,
                               const LatticeMesh* whole, PreintTableCache* tables, bool mixing)
    : ctx_(ctx),
      method_(desc.method),
      label_(desc.file.empty() ? std::string("a procedural volume") : desc.file.string()),
      mixing_(mixing) {
  if (lighting) phase_ = lighting->phase;
  tetCount_ = mesh.tetCount();
  if (mesh.cells.size() > (size_t(1) << 32) / 6)
    fail("{}: {} cells are more than one volume can hold (715 M)", desc.file.string(), mesh.cells.size());
  cellCount_ = uint32_t(mesh.cells.size());
  vertexDims_ = mesh.vertexDims;
  // The loaders enforce the grid budget (checkGridBudget, src/volume) before voxelizing; the packed cell
  // coordinates (11 + 11 + 10 bits) rely on it.
  NEBEL_CHECK(vertexDims_.x <= 2048 && vertexDims_.y <= 2048 && vertexDims_.z <= 1024, "{}: a {}x{}x{} grid passed the budget",
              label_, vertexDims_.x, vertexDims_.y, vertexDims_.z);
  worldFromLattice_ = mesh.worldFromLattice;
  latticeFromWorld_ = glm::inverse(worldFromLattice_);
  originWorld_ = glm::dvec3(worldFromLattice_[3]);
  // quality.sort_key centroid: 20-bit distances (5 radix passes; 1e-6 of the volume's depth a step).
  centroidKey_ = quality.sortKey == SortKey::Centroid;
  if (centroidKey_) {
    glm::dvec3 lo, hi;
    mesh.worldBounds(lo, hi);
    boundsCentre_ = 0.5 * (lo + hi);
    boundsRadius_ = 0.5 * glm::length(hi - lo);
  }
  maxKey_ = centroidKey_ ? (1u << 20) - 1u : 4u * uint32_t(vertexDims_.x + vertexDims_.y + vertexDims_.z) + 3u;
  const bool zeroIsEmpty = desc.emission.eval(0.0f) == glm::vec3(0.0f) && desc.absorption.eval(0.0f) == 0.0f;
  if (zeroIsEmpty) flags_ |= NEBEL_ZERO_IS_EMPTY;
  const bool lod = quality.lodErrorPixels > 0.0;
  // LOD draws tets.
  primitive_ = lod ? VolumePrimitive::Tets : quality.primitive;
  if (primitive_ == VolumePrimitive::Cells) flags_ |= NEBEL_CELLS;

  if (lod) {
    auto source = std::make_unique<LodSource>(ctx, mesh, quality.lodErrorPixels, zeroIsEmpty);
    lod_ = source.get();
    source_ = std::move(source);
  } else if (primitive_ == VolumePrimitive::Bricks) {
    auto source = std::make_unique<BrickSource>(ctx, mesh, quality.brickSize, quality.brickLodPixels, label_);
    bricks_ = source.get();
    source_ = std::move(source);
  } else {
    LatticeSource::Options o;
    o.cells = primitive_ == VolumePrimitive::Cells;
    o.sorted = volumeMethodRow(method_).ordered;
    o.centroidKey = centroidKey_;
    o.maxKey = maxKey_;
    auto source = std::make_unique<LatticeSource>(ctx, mesh, originWorld_, o);
    lattice_ = source.get();
    source_ = std::move(source);
  }
  // Optics cloud: g per vertex from the radiance pass; the table (and the exact fallback) integrate the
  // stand-in functions of s = g at rho_max: emission kappa(g) = g x rho_max, absorption rho_max.
  TransferRGB emission = desc.emission;
  TransferScalar absorption = desc.absorption;
  if (desc.optics == VolumeOptics::Cloud) {
    NEBEL_CHECK(lighting != nullptr, "{}: a cloud volume needs its lighting", desc.file.string());
    radiance_ = std::make_unique<RadiancePass>(ctx, mesh, whole ? *whole : mesh, *lighting, lod || bricks_, originWorld_,
                                               label_);
    notices_ = radiance_->notices();
    flags_ |= NEBEL_CLOUD;
    if (bricks_) {
      const glm::ivec3 n = glm::max(radiance_->latticeDims(), glm::ivec3(1));
      radianceGrid_ = vk::Image(ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R32G32B32A32_SFLOAT,
                                {uint32_t(n.x), uint32_t(n.y), uint32_t(n.z)},
                                VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, VK_IMAGE_ASPECT_COLOR_BIT,
                                "radiance grid");
    }
    const double gMax = radiance_->gMax(), rhoMax = radiance_->rhoMax();
    emission.knots = {0.0f, float(gMax)};
    emission.values = {glm::vec3(0.0f), glm::vec3(float(gMax * rhoMax))};
    absorption.knots = {0.0f, float(gMax)};
    absorption.values = {float(rhoMax), float(rhoMax)};
  }
  // The fans' scalars at most 2^64 (glsl/shared.h tableLimits.w), in a power-of-two unit: scaled exactly.
  const float valueMax = (whole ? *whole : mesh).maxValue();
  if (valueMax > 0x1p64f) fanUnit_ = std::ldexp(1.0f, std::ilogb(valueMax) - 63);
  // The longest segment: a cell's diagonal, or with LOD a root cube's (the coarsest tets).
  double sMax = radiance_ ? radiance_->gMax() : std::max<double>(valueMax, 1e-30);
  // Bricks of a coarser level: cells 2^level lattice cells across; a march's pieces up to brick_step of them
  // (a cell's diagonal is at least its longest edge).
  double lMax = mesh.maxTetEdgeMetres() *
                (lod_ ? double(lod_->rootSize())
                      : (bricks_ ? std::ldexp(1.0, bricks_->imageLevels() - 1) * std::max(1.0, quality.brickStep) : 1.0));
  setUpStages(emission, absorption, sMax, lMax, quality, opaqueDepth, primitive_, tables);
}

VolumeRenderer::VolumeRenderer(vk::Context& ctx, const HomogeneousMedium& medium, const QualityDesc& quality,
                               bool opaqueDepth, std::string passPrefix, bool mixing)
    : ctx_(ctx),
      method_(VolumeMethod::Preintegrated),
      label_(medium.label),
      mixing_(mixing),
      passPrefix_(std::move(passPrefix)) {
  auto source = std::make_unique<ExplicitSource>(ctx, medium.maxTets, label_);
  explicit_ = source.get();
  source_ = std::move(source);
  // Constant e and rho on s in [0, 1]: every vertex carries s = 1, so only the table's l axis varies.
  TransferRGB emission;
  emission.knots = {0.0f, 1.0f};
  emission.values = {medium.emission, medium.emission};
  TransferScalar absorption;
  absorption.knots = {0.0f, 1.0f};
  absorption.values = {medium.absorption, medium.absorption};
  setUpStages(emission, absorption, 1.0, medium.longestSegmentMetres, quality, opaqueDepth, VolumePrimitive::Tets,
              nullptr);
}

VolumeRenderer::~VolumeRenderer() { vkDeviceWaitIdle(ctx_.device); }

// A half table's texels hold at most 65504: beyond, the blit from the float table saturated them and the
// image was silently too dark (emission 1e9: 1.1e6 where the float table gives 3.2e9). A segment's
// radiance is at most the largest emission x the longest segment, and at most e / rho where the
// absorption is rho or more everywhere (a cloud's stand-in: g x rho_max over rho_max, so g).
void VolumeRenderer::checkFitsHalf(const TransferRGB& emission, const TransferScalar& absorption, double lMaxMetres) const {
  constexpr double kMaxHalf = 65504.0;
  const glm::vec3 e = emission.maxValue();
  const double eMax = std::max({double(e.x), double(e.y), double(e.z)});
  const double rhoMin = absorption.minValue();
  const double radianceMax = eMax * std::min(lMaxMetres, rhoMin > 0.0 ? 1.0 / rhoMin : lMaxMetres);
  if (radianceMax > kMaxHalf)
    fail("{}: quality.preint_precision \"half\": the table's radiance reaches {:.3g} (emission up to {:.3g} per metre over "
         "segments up to {:.3g} m), beyond half's {:g} (use \"float\")",
         label_, radianceMax, eMax, lMaxMetres, kMaxHalf);
}

void VolumeRenderer::setUpStages(const TransferRGB& emission, const TransferScalar& absorption, double sMax,
                                 double lMaxMetres, const QualityDesc& quality, bool opaqueDepth,
                                 VolumePrimitive primitive, PreintTableCache* tables) {
  GpuTransfer transfer = packTransferGpu(emission, absorption);
  if (transfer.knots.size() > kGpuMaxTransferKnots)
    fail("{}: the transfer functions have {} distinct knots; at most {}", label_, transfer.knots.size(),
         kGpuMaxTransferKnots);
  std::vector<std::byte> tb = transfer.bytes();
  transfer_ = vk::uploadBuffer(ctx_, tb.data(), tb.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "transfer");
  uniforms_ = vk::Buffer(ctx_, sizeof(gpu::VolumeUniforms), VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true, "volume");
  tableSampler_ = vk::Sampler(ctx_, VK_FILTER_LINEAR);
  depthSampler_ = vk::Sampler(ctx_, VK_FILTER_NEAREST);
  const VolumeMethodRow& method = volumeMethodRow(method_);
  if (method.table && quality.preintPrecision == PreintPrecision::Half) checkFitsHalf(emission, absorption, lMaxMetres);
  bool builtTable = false;
  if (method.table && tables) {
    table_ = tables->get(ctx_, emission, absorption, transfer_.handle(), 0.0, sMax, lMaxMetres, quality, builtTable);
  } else if (method.table) {
    table_ = std::make_shared<const PreintTable>(
        buildPreintTable(ctx_, emission, absorption, transfer_.handle(), 0.0, sMax, lMaxMetres, quality));
    builtTable = true;
  }

  VolumeRasterDesc r;
  r.source = source_->kind();
  r.primitive = primitive;
  r.method = method_;
  r.capacity = source_->capacity();
  r.opaqueDepth = opaqueDepth;
  r.cloud = radiance_ != nullptr;
  r.mixing = mixing_;
  r.marchStep = float(quality.brickStep);
  // The table's exact fallback only where a segment (at most the longest tet edge) can need it.
  r.tableFallback = table_ && (radiance_ ? radiance_->rhoMax() * table_->params.lMax > NEBEL_CLOUD_MAX_DEPTH_CHANGE
                                         : table_->params.lMax * table_->rhoSlopePerTexel > NEBEL_TABLE_MAX_TEXEL_DEPTH);
  r.label = label_;
  raster_ = std::make_unique<VolumeRaster>(ctx_, r);

  // A shared table counts for the volume that built it.
  gpuBytes_ = source_->gpuBytes() + transfer_.size() + raster_->gpuBytes() + (builtTable ? table_->bytes() : 0) +
              (radiance_ ? radiance_->gpuBytes() : 0) +
              (radianceGrid_.handle() ? size_t(radianceGrid_.extent().width) * radianceGrid_.extent().height *
                                            radianceGrid_.extent().depth * 16
                                      : 0);
}

void VolumeRenderer::setExplicitTets(std::span<const ExplicitTet> tets) {
  NEBEL_CHECK(explicit_ != nullptr, "{}: explicit tets for a lattice volume", label_);
  explicit_->setTets(tets);
}

const LodStats& VolumeRenderer::lastLodStats() const {
  static const LodStats none;
  return lod_ ? lod_->lastStats() : none;
}

const vk::Image& VolumeRenderer::preintTable() const {
  static const vk::Image none;
  return table_ ? table_->image : none;
}

const PreintParams& VolumeRenderer::preintParams() const {
  static const PreintParams none;
  return table_ ? table_->params : none;
}

WalkStats VolumeRenderer::walkStats() const { return radiance_ ? radiance_->walkStats() : WalkStats{}; }

std::vector<glm::vec4> VolumeRenderer::readRadiance() const {
  return radiance_ ? radiance_->read() : std::vector<glm::vec4>{};
}

uint32_t VolumeRenderer::lastVisibleTets() const {
  if (bricks_) return bricks_->lastTets();  // a brick stands for 6 tets a non-empty cell
  uint32_t primitives = source_->lastCount();
  return primitive_ == VolumePrimitive::Cells ? primitives * 6 : primitives;  // a cell stands for its 6 tets
}

void VolumeRenderer::writeUniforms(const Camera& camera) {
  gpu::VolumeUniforms u{};
  glm::dmat4 relFromLattice = glm::translate(glm::dmat4(1.0), -camera.eye) * worldFromLattice_;
  relFromLattice[3] = glm::dvec4(originWorld_ - camera.eye, 1.0);  // the same translation, subtracted in double
  u.relFromLattice = glm::mat4(relFromLattice);
  u.latticeFromRel = glm::mat4(glm::inverse(relFromLattice));
  // Centroid keys: maxKey steps over the farthest distance any point of the volume can have.
  float keyPerMetre =
      centroidKey_ ? float(double(maxKey_) / (glm::length(boundsCentre_ - camera.eye) + boundsRadius_ + 1e-30)) : 0.0f;
  u.eyeLattice = glm::vec4(glm::vec3(latticeFromWorld_ * glm::dvec4(camera.eye, 1.0)), keyPerMetre);
  u.vertexDims = glm::ivec4(vertexDims_, 0);
  u.counts = glm::uvec4(cellCount_, maxKey_, flags_, volumeMethodFlags(volumeMethodRow(method_)));
  const PreintParams& p = preintParams();
  u.tableRange = glm::vec4(float(p.sMin), float(p.sMax), float(p.lMax), float(p.lScale));
  u.tableSize = glm::ivec4(p.resolution, int(p.axis));
  u.tableLimits = glm::vec4(float(table_ ? table_->rhoSlopePerTexel : 0.0), float(radiance_ ? radiance_->rhoMax() : 0.0),
                            1.0f / fanUnit_, fanUnit_);
  u.cloud = glm::vec4(radiance_ ? radiance_->albedo() : glm::vec3(1.0f),
                      float(radiance_ ? radiance_->extinctionPerDensity() : 0.0));
  u.phase = glm::vec4(float(phase_.gForward), float(phase_.gBack), float(phase_.weight),
                      radiance_ ? float(int(phase_.type)) : 0.0f);
  uniforms_.write(&u, 1);
}

void VolumeRenderer::record(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                            vk::PassTimer& timer) {
  prepare(cmd, camera, targets, timer);
  draw(cmd, targets, timer);
}

void VolumeRenderer::prepare(VkCommandBuffer cmd, const Camera& camera, const VolumeTargets& targets,
                             vk::PassTimer& timer) {
  // 0. a lit cloud's radiance, in the first frame.
  // (Again where view-dependent walks follow the eye: RadiancePass::record.)
  if (radiance_ && radiance_->record(cmd, timer, lattice_ ? lattice_->vertices() : VK_NULL_HANDLE, camera.eye)) {
    radianceGridCopied_ = false;
    for (const std::string& n : radiance_->notices())  // a later view's (RadiancePass::walkSourceOf)
      if (std::find(notices_.begin(), notices_.end(), n) == notices_.end()) notices_.push_back(n);
  }
  if (radianceGrid_.handle() && !radianceGridCopied_) {  // bricks: g into its image (x fastest, like the image)
    radianceGridCopied_ = true;
    // After the last frame's reads of it (a copy again: the walks followed the eye).
    vk::imageBarrier(cmd, radianceGrid_, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, 0, VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = radianceGrid_.extent();
    vkCmdCopyBufferToImage(cmd, radiance_->radiance(), radianceGrid_.handle(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1,
                           &region);
    vk::imageBarrier(cmd, radianceGrid_, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT,
                     VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  }
  source_->prepare(camera);  // before the descriptors: a CPU list's buffer may grow
  writeUniforms(camera);
  VolumeDescriptors& d = descriptors_;
  d = VolumeDescriptors{};
  d[NEBEL_VOL_FRAME] = vk::Descriptor::uniformBuffer(targets.frameUniforms);
  d[NEBEL_VOL_UNIFORMS] = vk::Descriptor::uniformBuffer(uniforms_.handle());
  source_->bind(d);
  raster_->bind(d);
  d[NEBEL_VOL_DEPTH] =
      vk::Descriptor::sampledImage(depthSampler_.handle(), targets.depth.view(), VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL);
  d[NEBEL_VOL_TRANSFER] = vk::Descriptor::storageBuffer(transfer_.handle());
  for (int k = 0; k < NEBEL_FOG_SLICE_TARGETS; ++k)
    d[NEBEL_VOL_FOG_SLICES + k] = vk::Descriptor::sampledImage(depthSampler_.handle(), targets.fogSlices[size_t(k)].view());
  // Volumes that are not lit clouds never read the radiance binding (kCloud off): their primitives stand in.
  d[NEBEL_VOL_RADIANCE] = radiance_ ? vk::Descriptor::storageBuffer(radiance_->radiance()) : d[NEBEL_VOL_PRIMS];
  if (table_) d[NEBEL_VOL_TABLE] = vk::Descriptor::sampledImage(tableSampler_.handle(), table_->image.view());
  if (radianceGrid_.handle()) d[NEBEL_VOL_RADIANCE_GRID] = vk::Descriptor::sampledImage(depthSampler_.handle(), radianceGrid_.view());
  // 1-3. this frame's primitives in drawing order, and the indirect arguments from their count.
  source_->record(cmd, d, timer, passPrefix_, [&] { raster_->recordArgs(cmd, d); });
  raster_->newFrame();
}

void VolumeRenderer::draw(VkCommandBuffer cmd, const VolumeTargets& targets, vk::PassTimer& timer, glm::vec2 depthClip) {
  // 4. classify and draw, chunk by chunk.
  raster_->record(cmd, descriptors_, targets, timer, passPrefix_, depthClip);
}

}  // namespace nebel
