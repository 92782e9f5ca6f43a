// The pre-integration table of a volume's transfer functions (optics/preint.h's contract), built on the
// GPU by one compute pass: a function from transfer functions to an image.
#pragma once

#include "core/scene.h"
#include "core/transfer.h"
#include "optics/preint.h"
#include "vk/resources.h"

#include <map>
#include <memory>
#include <string>

namespace nebel {

struct PreintTable {
  vk::Image image;             // RGBA32F, or RGBA16F for quality.preint_precision half; sampled only
  PreintParams params;
  double rhoSlopePerTexel = 0.0;  // the largest extinction change across one scalar texel (NEBEL_TABLE_MAX_TEXEL_DEPTH)
  size_t texelBytes = 16;
  size_t bytes() const { return params.texelCount() * texelBytes; }
};

// `transfer`: the same functions as packed for the GPU (optics/gpu_layout.h), read by the build pass.
// s spans [sMin, sMax]; segments are at most lMaxMetres long (the table's l axis).
PreintTable buildPreintTable(vk::Context& ctx, const TransferRGB& emission, const TransferScalar& absorption,
                             VkBuffer transfer, double sMin, double sMax, double lMaxMetres, const QualityDesc& quality);

// The tables of one scene, shared by the volumes whose functions and table settings are the same
// (a cumulus field of copies of one cloud builds one table, not hundreds).
class PreintTableCache {
 public:
  // The table for these arguments: built now (`built` = true) or the one built before.
  std::shared_ptr<const PreintTable> get(vk::Context& ctx, const TransferRGB& emission, const TransferScalar& absorption,
                                         VkBuffer transfer, double sMin, double sMax, double lMaxMetres,
                                         const QualityDesc& quality, bool& built);

 private:
  std::map<std::string, std::shared_ptr<const PreintTable>> tables_;  // by the arguments' bytes
};

}  // namespace nebel
