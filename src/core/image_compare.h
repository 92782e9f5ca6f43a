// An image against an expected one, in linear radiance: what `nebel bench` reports against the
// reference (max, rms, 99th percentile) and what the pixel tests assert (max, rms, pixels over a
// threshold, non-finite values).
#pragma once

#include "core/image_io.h"

#include <cstddef>

namespace nebel {

struct ImageDiff {
  double maxAbs = 0.0;    // max over pixels of the pixel error (below)
  double rms = 0.0;       // of the channel errors, over every compared finite channel of every pixel
  double p99 = 0.0;       // 99th percentile over pixels of the pixel error (the ceil(0.99 n)-th smallest)
  size_t pixelsOver = 0;  // pixels whose error exceeds the threshold
  size_t nonFinite = 0;   // NaN or Inf values in `image` (left out of every error)
};

// The error of a channel is |image - expected|, divided by max(1, |expected|) when `relative`
// (radiance above 1 judged relative to itself); a pixel's error is the largest of its RGB channels'
// (and alpha's when `withAlpha`). The images must have the same size (checked).
ImageDiff compareImages(const ImageRGBA& image, const ImageRGBA& expected, double threshold = 0.0, bool withAlpha = false,
                        bool relative = false);

}  // namespace nebel
