// Display mapping: exposure, tone curves (ACES fit, Reinhard, clamp) and the sRGB transfer function
// that turn linear radiance into 8-bit display bytes for PNG output. EXR output bypasses all of this.
#pragma once

#include "core/image_io.h"
#include "core/scene.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <vector>

namespace nebel {

struct DisplaySettings {
  float exposureEv = 0.0f;
  Tonemap tonemap = Tonemap::Aces;
};

// Linear radiance -> display value in [0,1] (before sRGB encoding): x * 2^ev, then the tone map.
// NaN and negative components map to 0, +Inf to the curve's maximum, so the result is always finite.
glm::vec3 tonemapColor(glm::vec3 linear, const DisplaySettings& display);

// IEC 61966-2-1 piecewise sRGB curve; input clamped to [0,1] (NaN -> 0).
float linearToSrgb(float v);
float srgbToLinear(float v);

// RGBA float image -> 8-bit sRGB RGB bytes, row 0 at the top (alpha dropped).
std::vector<uint8_t> toDisplayBytes(const ImageRGBA& image, const DisplaySettings& display);

}  // namespace nebel
