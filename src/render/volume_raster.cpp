// The shared raster stage (volume_raster.h): chunked classification into fans and their indirect draws.
#include "render/volume_raster.h"

#include "core/error.h"
#include "render/frame.h"

#include <algorithm>
#include <bit>
#include <cstddef>
#include <iterator>

namespace nebel {
namespace {

constexpr VkDeviceSize kMaxFanBytes = 80u << 20;  // one chunk's vertices: within lavapipe's 128 MiB storage range

constexpr VolumeMethodRow kMethods[] = {
    // method                    shader     table  ordered exactSegments blend
    {VolumeMethod::Preintegrated, "preint", true, true, false, vk::Blend::Premultiplied},
    {VolumeMethod::Exact, "exact", false, true, true, vk::Blend::Premultiplied},
    {VolumeMethod::Pcp, "pcp", false, false, false, vk::Blend::Additive},
};

const char* sourceSuffix(TetSourceKind k) {
  switch (k) {
    case TetSourceKind::Lod: return "_lod";
    case TetSourceKind::Explicit: return "_explicit";
    case TetSourceKind::Bricks: return "_bricks";
    default: return "";
  }
}

}  // namespace

const VolumeMethodRow& volumeMethodRow(VolumeMethod m) {
  auto it = std::find_if(std::begin(kMethods), std::end(kMethods), [&](const VolumeMethodRow& r) { return r.method == m; });
  NEBEL_CHECK(it != std::end(kMethods), "volume method {} has no row", int(m));
  return *it;
}

uint32_t volumeMethodFlags(const VolumeMethodRow& row) {
  return (row.ordered ? 0u : NEBEL_METHOD_UNORDERED) | (row.exactSegments ? NEBEL_METHOD_EXACT_SEGMENTS : 0u);
}

VolumeRaster::VolumeRaster(vk::Context& ctx, const VolumeRasterDesc& desc) : ctx_(ctx) {
  const bool cells = desc.primitive == VolumePrimitive::Cells, bricks = desc.primitive == VolumePrimitive::Bricks;
  NEBEL_CHECK(!cells || desc.source == TetSourceKind::Lattice, "{}: cells come from the lattice", desc.label);
  NEBEL_CHECK(bricks == (desc.source == TetSourceKind::Bricks), "{}: bricks come from the bricks source", desc.label);
  if (cells || bricks) {
    vertsPerPrim_ = 8;
    indicesPerPrim_ = 18;
  }
  const VolumeMethodRow& method = volumeMethodRow(desc.method);
  const uint32_t vertexBytes =
      cells ? sizeof(gpu::CellVertex) : (bricks ? sizeof(gpu::BrickVertex) : sizeof(gpu::FanVertex));
  const size_t primitives = std::max<uint32_t>(desc.capacity, 1);
  chunkTets_ = uint32_t(std::min<size_t>(primitives, kMaxFanBytes / (vertsPerPrim_ * vertexBytes)));
  chunkCount_ = uint32_t((primitives + chunkTets_ - 1) / chunkTets_);
  if (chunkCount_ > NEBEL_MAX_CHUNKS)
    fail("{}: {} tets are more than {} chunks of {}", desc.label, primitives, NEBEL_MAX_CHUNKS, chunkTets_);
  const VkBufferUsageFlags storage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  args_ = vk::Buffer(ctx, sizeof(gpu::VolumeIndirectArgs), storage | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT, false, "args");
  fans_ = vk::Buffer(ctx, VkDeviceSize(chunkTets_) * vertsPerPrim_ * vertexBytes, storage | VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
                     false, "fans");
  // Tets: the fan around the thick vertex (slot 0). Cells and bricks: a fan over the silhouette's 8 slots.
  std::vector<uint32_t> indices(size_t(chunkTets_) * indicesPerPrim_);
  const uint32_t tetFan[12] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1};
  const uint32_t cellFan[18] = {0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 7};
  const uint32_t* pattern = vertsPerPrim_ == 8 ? cellFan : tetFan;
  for (uint32_t t = 0; t < chunkTets_; ++t)
    for (uint32_t k = 0; k < indicesPerPrim_; ++k) indices[size_t(t) * indicesPerPrim_ + k] = t * vertsPerPrim_ + pattern[k];
  fanIndices_ = vk::uploadBuffer(ctx, indices.data(), indices.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT, "fan indices");

  const vk::BindingTypes& bindings = volumeBindingTypes();
  argsPipeline_ = &ctx.pipelines().compute("volume_args.comp", bindings, sizeof(gpu::VolumeArgsPush));
  std::string suffix = sourceSuffix(desc.source);
  vk::GraphicsPipelineDesc g;
  if (cells) {
    classify_ = &ctx.pipelines().compute("volume_classify_cells.comp", bindings, sizeof(gpu::VolumeClassifyPush));
    g.vertexShader = "volume_cells.vert";
    g.fragmentShader = std::string("volume_cells_") + method.shader + ".frag";
    g.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::CellVertex, clip)},
                          {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::CellVertex, valuesLo)},
                          {2, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::CellVertex, valuesHi)},
                          {3, 0, VK_FORMAT_R32_UINT, offsetof(gpu::CellVertex, cellCoord)},
                          {4, 0, VK_FORMAT_R32_UINT, offsetof(gpu::CellVertex, cellIndex)}};
  } else if (bricks) {
    classify_ = &ctx.pipelines().compute("volume_classify_bricks.comp", bindings, sizeof(gpu::VolumeClassifyPush));
    g.vertexShader = "volume_bricks.vert";
    g.fragmentShader = std::string("volume_bricks_") + method.shader + ".frag";
    g.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::BrickVertex, clip)},
                          {1, 0, VK_FORMAT_R32G32B32A32_UINT, offsetof(gpu::BrickVertex, brick)}};
  } else {
    classify_ = &ctx.pipelines().compute("volume_classify" + suffix + ".comp", bindings, sizeof(gpu::VolumeClassifyPush));
    g.vertexShader = "volume.vert";
    g.fragmentShader = std::string("volume_") + method.shader + suffix + ".frag";
    g.vertexAttributes = {{0, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(gpu::FanVertex, clip)},
                          {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(gpu::FanVertex, attr)},
                          {2, 0, VK_FORMAT_R32_UINT, offsetof(gpu::FanVertex, id)}};
  }
  g.bindings = bindings;
  g.pushConstantBytes = sizeof(gpu::VolumeRasterPush);
  g.vertexBindings = {{0, vertexBytes, VK_VERTEX_INPUT_RATE_VERTEX}};
  g.colorFormat = kColorFormat;
  g.depthFormat = kDepthFormat;
  // With opaque surfaces, early rejection of fans whose front lies behind them; without, the test only
  // costs (14% of the raster time on a 48^3 cloud at 512x512 on lavapipe). Segments are clipped
  // against the depth per fragment either way.
  g.depthTest = desc.opaqueDepth;
  g.depthWrite = false;
  g.blend = method.blend;
  g.fragmentConstants = {desc.tableFallback ? 1u : 0u, desc.cloud ? 1u : 0u, desc.mixing ? 1u : 0u,
                         std::bit_cast<uint32_t>(desc.primitive == VolumePrimitive::Bricks ? desc.marchStep : 0.0f)};
  raster_ = &ctx.pipelines().graphics(g);
}

void VolumeRaster::bind(VolumeDescriptors& d) const {
  d[NEBEL_VOL_FANS] = vk::Descriptor::storageBuffer(fans_.handle());
  d[NEBEL_VOL_ARGS] = vk::Descriptor::storageBuffer(args_.handle());
}

void VolumeRaster::recordArgs(VkCommandBuffer cmd, const VolumeDescriptors& d) {
  gpu::VolumeArgsPush ap{chunkTets_, chunkCount_, indicesPerPrim_};
  vk::bindPipeline(ctx_, cmd, *argsPipeline_, d, &ap, sizeof ap);
  vkCmdDispatch(cmd, 1, 1, 1);
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_DRAW_INDIRECT_BIT, VK_ACCESS_2_INDIRECT_COMMAND_READ_BIT);
}

void VolumeRaster::record(VkCommandBuffer cmd, const VolumeDescriptors& d, const VolumeTargets& targets,
                          vk::PassTimer& timer, const std::string& prefix, glm::vec2 depthClip) {
  // A later slice of a volume of several chunks classifies them again: after the last one's draw.
  if (drawn_ && chunkCount_ > 1)
    vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, 0, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, 0);
  // 4. per chunk: fans in drawing order, then one indexed indirect draw of them.
  for (uint32_t chunk = 0; chunk < chunkCount_; ++chunk) {
    if (!(classified_ && chunkCount_ == 1)) recordClassify(cmd, d, timer, prefix, chunk);
    classified_ = true;
    drawn_ = true;
    timer.begin(cmd, prefix + "raster");
    // Depth is tested and sampled, never written.
    vk::beginRendering(cmd, targets.color, nullptr, targets.depth, VK_IMAGE_LAYOUT_DEPTH_READ_ONLY_OPTIMAL, false);
    const gpu::VolumeRasterPush rp{depthClip};
    vk::bindPipeline(ctx_, cmd, *raster_, d, &rp, sizeof rp);
    VkDeviceSize offset = 0;
    VkBuffer vb = fans_.handle();
    vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &offset);
    vkCmdBindIndexBuffer(cmd, fanIndices_.handle(), 0, VK_INDEX_TYPE_UINT32);
    vkCmdDrawIndexedIndirect(cmd, args_.handle(),
                             offsetof(gpu::VolumeIndirectArgs, draws) + VkDeviceSize(chunk) * sizeof(gpu::VolumeDrawArgs),
                             1, sizeof(gpu::VolumeDrawArgs));
    vkCmdEndRendering(cmd);
    timer.end(cmd);
    if (chunk + 1 < chunkCount_) {
      // The next chunk's classification overwrites the fans this draw read; its blending reads what this one wrote.
      vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, 0, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, 0);
      vk::colorFeedbackBarrier(cmd);
    }
  }
}

void VolumeRaster::recordClassify(VkCommandBuffer cmd, const VolumeDescriptors& d, vk::PassTimer& timer,
                                  const std::string& prefix, uint32_t chunk) {
  timer.begin(cmd, prefix + "classify");
  gpu::VolumeClassifyPush cp{chunk * chunkTets_, chunkTets_};
  vk::bindPipeline(ctx_, cmd, *classify_, d, &cp, sizeof cp);
  vkCmdDispatchIndirect(cmd, args_.handle(), offsetof(gpu::VolumeIndirectArgs, dispatches) + VkDeviceSize(chunk) * 16);
  vk::memoryBarrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT,
                    VK_PIPELINE_STAGE_2_VERTEX_ATTRIBUTE_INPUT_BIT, VK_ACCESS_2_VERTEX_ATTRIBUTE_READ_BIT);
  timer.end(cmd);
}

}  // namespace nebel
