// Display mapping for PNG output: exposure, tone curve, sRGB encoding, quantisation to bytes.
// Everything here must turn any float (NaN, Inf, negative) into a finite displayable value.
#include "core/tonemap.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace nebel {
namespace {

// Beyond this every curve is already at (or within 1/65504 of) white; clamping first keeps the
// rational curves from computing Inf/Inf = NaN for huge or infinite radiance.
constexpr float kMaxRadiance = 65504.0f;

// Krzysztof Narkowicz, "ACES Filmic Tone Mapping Curve" (blog post, 2016-01-06,
// https://knarkowicz.wordpress.com/2016/01/06/aces-filmic-tone-mapping-curve/): a rational fit to
// the ACES RRT+ODT response, cheap enough to apply per channel. Input is x * 2^ev with no further
// pre-scale, so exposureEv alone sets brightness. The raw curve exceeds 1 above x ~ 7.24, hence the clamp.
float aces(float x) {
  constexpr float a = 2.51f, b = 0.03f, c = 2.43f, d = 0.59f, e = 0.14f;
  return std::clamp((x * (a * x + b)) / (x * (c * x + d) + e), 0.0f, 1.0f);
}

float mapChannel(float x, float scale, Tonemap tonemap) {
  x *= scale;
  if (!(x > 0.0f)) return 0.0f;  // also catches NaN
  x = std::min(x, kMaxRadiance);
  switch (tonemap) {
    case Tonemap::Aces: return aces(x);
    case Tonemap::Reinhard: return x / (1.0f + x);
    case Tonemap::None: return std::min(x, 1.0f);
  }
  NEBEL_CHECK(false, "unknown tonemap {}", int(tonemap));
  return 0.0f;
}

float clamp01(float v) { return v > 0.0f ? std::min(v, 1.0f) : 0.0f; }  // NaN -> 0

}  // namespace

glm::vec3 tonemapColor(glm::vec3 linear, const DisplaySettings& display) {
  const float scale = std::exp2(display.exposureEv);
  return {mapChannel(linear.r, scale, display.tonemap), mapChannel(linear.g, scale, display.tonemap),
          mapChannel(linear.b, scale, display.tonemap)};
}

// Computed in double so that encode/decode round trips stay well inside float precision.
float linearToSrgb(float v) {
  const double x = clamp01(v);
  return float(x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055);
}

float srgbToLinear(float v) {
  const double x = clamp01(v);
  return float(x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4));
}

std::vector<uint8_t> toDisplayBytes(const ImageRGBA& image, const DisplaySettings& display) {
  NEBEL_CHECK(image.pixels.size() == size_t(image.width) * size_t(image.height) * 4,
              "{}x{} image has {} floats", image.width, image.height, image.pixels.size());
  const size_t count = size_t(image.width) * size_t(image.height);
  std::vector<uint8_t> bytes(count * 3);
  for (size_t i = 0; i < count; ++i) {
    const float* p = image.pixels.data() + i * 4;
    const glm::vec3 mapped = tonemapColor({p[0], p[1], p[2]}, display);
    for (int c = 0; c < 3; ++c) {
      // linearToSrgb returns [0,1] for any input, so the rounded value is always 0..255.
      bytes[i * 3 + c] = uint8_t(std::lround(linearToSrgb(mapped[c]) * 255.0f));
    }
  }
  return bytes;
}

}  // namespace nebel
