// The three tet sources (tet_source.h): the lattice's cull + keys + sort on the GPU, the LOD cut and the
// caller's explicit list written by the CPU.
#include "render/tet_source.h"

#include "core/error.h"
#include "optics/lighting.h"
#include "terrain/terrain_lod.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <numeric>

namespace nebel {

const vk::BindingTypes& volumeBindingTypes() {
  const VkDescriptorType U = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, S = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                         T = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
  static const vk::BindingTypes types = [&] {
    vk::BindingTypes t(NEBEL_VOL_BINDINGS, S);
    t[NEBEL_VOL_FRAME] = U;
    t[NEBEL_VOL_UNIFORMS] = U;
    t[NEBEL_VOL_DEPTH] = T;
    t[NEBEL_VOL_TABLE] = T;
    t[NEBEL_VOL_GRID] = T;
    t[NEBEL_VOL_RADIANCE_GRID] = T;
    for (int k = 0; k < NEBEL_FOG_SLICE_TARGETS; ++k) t[NEBEL_VOL_FOG_SLICES + k] = T;
    return t;
  }();
  return types;
}

TetSource::TetSource(vk::Context& ctx) : ctx_(ctx) {
  count_ = vk::Buffer(ctx, 16, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, "count");
  *static_cast<uint32_t*>(count_.mapped()) = 0;
}

// ---- Lattice

LatticeSource::LatticeSource(vk::Context& ctx, const LatticeMesh& mesh, glm::dvec3 originWorld, const Options& options)
    : TetSource(ctx), options_(options) {
  cellCount_ = uint32_t(mesh.cells.size());
  // Vertex positions relative to the lattice origin (subtracted in double), cells as NEBEL_CELL_STRIDE uints.
  std::vector<gpu::VolumeVertex> verts(mesh.values.size());
  for (size_t v = 0; v < verts.size(); ++v)
    verts[v].positionValue = glm::vec4(glm::vec3(mesh.vertexWorld(uint32_t(v)) - originWorld), mesh.values[v]);
  std::vector<uint32_t> cells(size_t(cellCount_) * NEBEL_CELL_STRIDE);
  for (size_t c = 0; c < mesh.cells.size(); ++c) {
    for (int k = 0; k < 8; ++k) cells[c * NEBEL_CELL_STRIDE + size_t(k)] = mesh.cells[c].corners[size_t(k)];
    glm::ivec3 p = mesh.cells[c].cell;
    cells[c * NEBEL_CELL_STRIDE + 8] = uint32_t(p.x) | uint32_t(p.y) << 11 | uint32_t(p.z) << 22;
  }
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  vertices_ = vk::uploadBuffer(ctx, verts.data(), verts.size() * sizeof(gpu::VolumeVertex), storage, "vertices");
  cells_ = vk::uploadBuffer(ctx, cells.data(), cells.size() * sizeof(uint32_t), storage, "cells");

  // Every primitive (tet, or cell) may be visible.
  size_t primitives = std::max<size_t>(options_.cells ? cellCount_ : mesh.tetCount(), 1);
  capacity_ = uint32_t(primitives);
  keys_ = vk::Buffer(ctx, (options_.sorted ? primitives : 1) * 4, storage, false, "keys");
  ids_ = vk::Buffer(ctx, primitives * 4, storage | VK_BUFFER_USAGE_TRANSFER_SRC_BIT, false, "ids");
  if (options_.sorted) sort_ = std::make_unique<RadixSort>(ctx, capacity_);
  cull_ = &ctx.pipelines().compute("volume_cull.comp", volumeBindingTypes(), 0, {options_.centroidKey ? 1u : 0u});
}

void LatticeSource::bind(VolumeDescriptors& d) const {
  d[NEBEL_VOL_VERTICES] = vk::Descriptor::storageBuffer(vertices_.handle());
  d[NEBEL_VOL_PRIMS] = vk::Descriptor::storageBuffer(cells_.handle());
  d[NEBEL_VOL_KEYS] = vk::Descriptor::storageBuffer(keys_.handle());
  d[NEBEL_VOL_IDS] = vk::Descriptor::storageBuffer(ids_.handle());
  d[NEBEL_VOL_COUNT] = vk::Descriptor::storageBuffer(count_.handle());
}

void LatticeSource::record(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer,
                           const std::string& prefix, const std::function<void()>& args) {
  // 1. cull + keys: visible primitives append (key, id).
  timer.begin(cmd, prefix + "cull");
  vkCmdFillBuffer(cmd, count_.handle(), 0, 16, 0);
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  vk::bindPipeline(ctx_, cmd, *cull_, d);
  vkCmdDispatch(cmd, (cellCount_ + NEBEL_VOLUME_LOCAL_SIZE - 1) / NEBEL_VOLUME_LOCAL_SIZE, 1, 1);
  // The count and the pairs feed the argument pass, the sort and the classification.
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT,
                    VK_ACCESS_2_SHADER_STORAGE_READ_BIT | VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
  // 2. indirect arguments per chunk from the count.
  args();
  timer.end(cmd);
  // 3. back-to-front order (ascending key); PCP adds emission in any order and skips it.
  if (sort_) {
    timer.begin(cmd, prefix + "sort");
    sort_->record(cmd, keys_.handle(), ids_.handle(), count_.handle(), 0, uint32_t(std::bit_width(options_.maxKey)));
    timer.end(cmd);
  }
}

size_t LatticeSource::gpuBytes() const {
  return vertices_.size() + cells_.size() + keys_.size() + ids_.size() + (sort_ ? sort_->scratchBytes() : 0);
}

std::vector<uint32_t> LatticeSource::readDrawOrder() const {
  std::vector<uint32_t> out(lastCount());
  vk::readBuffer(ctx_, ids_.handle(), VkDeviceSize(out.size()) * 4, out.data(), "order readback");
  return out;
}

// ---- Lists written by the CPU

HostListSource::HostListSource(vk::Context& ctx, uint32_t capacity, VkDeviceSize bytesPerTet)
    : TetSource(ctx), bytesPerTet_(bytesPerTet) {
  // One frame's list stays within a storage buffer's range (128 MiB on lavapipe: 4 M LOD tets).
  capacity_ = uint32_t(std::min<VkDeviceSize>(std::max<uint32_t>(capacity, 1),
                                              ctx.properties.limits.maxStorageBufferRange / bytesPerTet));
}

void* HostListSource::ensureList(size_t tets) {
  VkDeviceSize need = VkDeviceSize(std::max<size_t>(tets, 1)) * bytesPerTet_;
  if (!list_.handle() || list_.size() < need) {
    // The previous frame has completed (one frame in flight): the old list can go.
    VkDeviceSize bytes = std::min<VkDeviceSize>(std::max<VkDeviceSize>(need + need / 2, 4096 * bytesPerTet_),
                                                VkDeviceSize(capacity_) * bytesPerTet_);
    list_ = vk::Buffer(ctx_, std::max(bytes, need), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, true, "lod tets");
  }
  return list_.mapped();
}

void HostListSource::bind(VolumeDescriptors& d) const {
  d[NEBEL_VOL_PRIMS] = vk::Descriptor::storageBuffer(list_.handle());
  d[NEBEL_VOL_COUNT] = vk::Descriptor::storageBuffer(count_.handle());
}

void HostListSource::record(VkCommandBuffer cmd, const VolumeDescriptors&, vk::PassTimer& timer,
                            const std::string& prefix, const std::function<void()>& args) {
  // The list and its count were written by the CPU (prepare, setTets): only the indirect arguments.
  timer.begin(cmd, prefix + "args");
  args();
  timer.end(cmd);
}

std::vector<uint32_t> HostListSource::readDrawOrder() const {
  std::vector<uint32_t> out(lastCount());
  std::iota(out.begin(), out.end(), 0u);
  return out;
}

// ---- LOD

LodSource::LodSource(vk::Context& ctx, const LatticeMesh& mesh, double lodErrorPixels, bool zeroIsEmpty)
    : HostListSource(ctx, 1, NEBEL_LOD_STRIDE * 4),
      worldFromLattice_(mesh.worldFromLattice),
      vertexDims_(mesh.vertexDims),
      lodError_(lodErrorPixels),
      zeroIsEmpty_(zeroIsEmpty) {
  DensityGrid grid = denseGridOf(mesh);
  dense_ = std::move(grid.values);
  hierarchy_ = std::make_unique<TetHierarchy>(vertexDims_, std::span<const float>(dense_));
  glm::ivec3 p = hierarchy_->paddedDims();
  size_t leaves = 6 * size_t(p.x - 1) * size_t(p.y - 1) * size_t(p.z - 1);
  capacity_ = uint32_t(std::min<size_t>(std::max<size_t>(leaves, 1),
                                        ctx.properties.limits.maxStorageBufferRange / bytesPerTet_));
}

void LodSource::prepare(const Camera& camera) {
  std::array<glm::dvec4, 6> planes = camera.frustumPlanes();
  LodView view = makeLodView(worldFromLattice_, camera.eye, camera.fovYDeg(), camera.height, &planes);
  scratch_.clear();
  lastLod_ = hierarchy_->select(view, lodError_, scratch_);
  if (scratch_.size() > capacity_)
    fail("quality.lod_error {}: {} tets in one frame, more than {}: raise the error", lodError_, scratch_.size(),
         capacity_);
  uint32_t* out = static_cast<uint32_t*>(ensureList(scratch_.size()));
  uint32_t n = 0;
  for (const LodTet& t : scratch_) {
    float v[4];
    bool any = false;
    for (int j = 0; j < 4; ++j) {
      v[j] = latticeValue(vertexDims_, dense_, unpackLattice(t.v[j]));
      any = any || v[j] != 0.0f;
    }
    if (zeroIsEmpty_ && !any) continue;  // e = rho = 0 everywhere in it
    for (int j = 0; j < 4; ++j) {
      out[size_t(n) * NEBEL_LOD_STRIDE + size_t(j)] = t.v[j];
      out[size_t(n) * NEBEL_LOD_STRIDE + 4 + size_t(j)] = std::bit_cast<uint32_t>(v[j]);
    }
    ++n;
  }
  setCount(n);
}

// ---- Explicit

ExplicitSource::ExplicitSource(vk::Context& ctx, uint32_t maxTets, std::string label)
    : HostListSource(ctx, maxTets, sizeof(ExplicitTet)), label_(std::move(label)) {
  static_assert(sizeof(ExplicitTet) == NEBEL_EXPLICIT_STRIDE * 4, "ExplicitTet must match glsl/shared.h");
  ensureList(1);
}

void ExplicitSource::setTets(std::span<const ExplicitTet> tets) {
  if (tets.size() > capacity_)
    fail("{}: {} tets in one frame, more than {}: lower the terrain's lod.res", label_, tets.size(), capacity_);
  void* out = ensureList(tets.size());
  if (!tets.empty()) std::memcpy(out, tets.data(), tets.size_bytes());
  setCount(uint32_t(tets.size()));
}

}  // namespace nebel
