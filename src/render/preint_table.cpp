// The pre-integration table's build pass (preint_table.h).
#include "render/preint_table.h"

#include "vk/pipeline.h"

#include <algorithm>
#include <cmath>

namespace nebel {

PreintTable buildPreintTable(vk::Context& ctx, const TransferRGB& emission, const TransferScalar& absorption,
                             VkBuffer transfer, double sMin, double sMax, double lMax, const QualityDesc& quality) {
  PreintTable t;
  PreintParams& preint = t.params;
  preint = makePreintParams(emission, absorption, sMin, sMax, std::max(lMax, 1e-30), quality.preintTable,
                             quality.preintLAxis == PreintLAxis::Linear ? PreintAxis::Linear : PreintAxis::Log1p);
  glm::ivec3 n = preint.resolution;
  // The largest change of extinction across one scalar texel (rho is piecewise linear: its steepest piece).
  double slope = 0.0;
  for (size_t k = 1; k < absorption.knots.size(); ++k)
    slope = std::max(slope, std::abs(double(absorption.values[k] - absorption.values[k - 1])) /
                                double(absorption.knots[k] - absorption.knots[k - 1]));
  t.rhoSlopePerTexel = slope * (preint.sMax - preint.sMin) / double(std::max(1, std::min(n.x, n.y) - 1));
  VkExtent3D extent{uint32_t(n.x), uint32_t(n.y), uint32_t(n.z)};
  // The compute pass writes RGBA32F (a storage image's format is fixed in the shader); a half table is
  // that image blitted (converted texel by texel, same size: no filtering) into RGBA16F.
  const bool half = quality.preintPrecision == PreintPrecision::Half;
  t.texelBytes = half ? 8 : 16;
  vk::Image built(ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R32G32B32A32_SFLOAT, extent,
                  VK_IMAGE_USAGE_STORAGE_BIT | VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                  VK_IMAGE_ASPECT_COLOR_BIT, "preint table");
  if (half)
    t.image = vk::Image(ctx, VK_IMAGE_TYPE_3D, VK_FORMAT_R16G16B16A16_SFLOAT, extent,
                       VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                       VK_IMAGE_ASPECT_COLOR_BIT, "preint table (half)");
  const vk::Pipeline& build = ctx.pipelines().compute("preint_table.comp",
                                               {VK_DESCRIPTOR_TYPE_STORAGE_IMAGE, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                               sizeof(PreintPushConstants));
  PreintPushConstants pc = preint.pushConstants();
  ctx.submitOnce([&](VkCommandBuffer cmd) {
    vk::imageBarrier(cmd, built, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_GENERAL, VK_PIPELINE_STAGE_2_NONE, 0,
                     VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT);
    vk::bindPipeline(ctx, cmd, build,
                     {vk::Descriptor::storageImage(built.view()), vk::Descriptor::storageBuffer(transfer)}, &pc,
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
    vk::imageBarrier(cmd, t.image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_2_NONE,
                     0, VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    VkImageBlit region{};
    region.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.dstSubresource = region.srcSubresource;
    region.srcOffsets[1] = {n.x, n.y, n.z};
    region.dstOffsets[1] = region.srcOffsets[1];
    vkCmdBlitImage(cmd, built.handle(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, t.image.handle(),
                   VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region, VK_FILTER_NEAREST);
    vk::imageBarrier(cmd, t.image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                     VK_PIPELINE_STAGE_2_BLIT_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                     VK_PIPELINE_STAGE_2_FRAGMENT_SHADER_BIT, VK_ACCESS_2_SHADER_SAMPLED_READ_BIT);
  });
  if (!half) t.image = std::move(built);  // else `built` goes now: submitOnce has waited for the blit
  return t;
}

namespace {
template <typename T>
void appendBytes(std::string& key, const T& v) {
  key.append(reinterpret_cast<const char*>(&v), sizeof v);
}
}  // namespace

std::shared_ptr<const PreintTable> PreintTableCache::get(vk::Context& ctx, const TransferRGB& emission,
                                                         const TransferScalar& absorption, VkBuffer transfer,
                                                         double sMin, double sMax, double lMaxMetres,
                                                         const QualityDesc& quality, bool& built) {
  std::string key;
  for (float k : emission.knots) appendBytes(key, k);
  for (const glm::vec3& v : emission.values) appendBytes(key, v);
  key += '|';
  for (float k : absorption.knots) appendBytes(key, k);
  for (float v : absorption.values) appendBytes(key, v);
  for (double d : {sMin, sMax, lMaxMetres}) appendBytes(key, d);
  appendBytes(key, quality.preintTable);
  appendBytes(key, quality.preintPrecision);
  appendBytes(key, quality.preintLAxis);
  std::shared_ptr<const PreintTable>& t = tables_[key];
  built = !t;
  if (!t)
    t = std::make_shared<const PreintTable>(
        buildPreintTable(ctx, emission, absorption, transfer, sMin, sMax, lMaxMetres, quality));
  return t;
}

}  // namespace nebel
