// Image differences for the bench and the pixel tests (see image_compare.h).
#include "core/image_compare.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace nebel {

ImageDiff compareImages(const ImageRGBA& image, const ImageRGBA& expected, double threshold, bool withAlpha,
                        bool relative) {
  NEBEL_CHECK(image.width == expected.width && image.height == expected.height, "{}x{} against {}x{}", image.width,
              image.height, expected.width, expected.height);
  const size_t pixels = size_t(image.width) * size_t(image.height);
  const int channels = withAlpha ? 4 : 3;
  std::vector<double> perPixel(pixels);
  ImageDiff d;
  double sumSq = 0.0;
  size_t compared = 0;
  for (size_t p = 0; p < pixels; ++p) {
    double pixelMax = 0.0;
    for (int c = 0; c < channels; ++c) {
      const double v = image.pixels[p * 4 + size_t(c)], want = expected.pixels[p * 4 + size_t(c)];
      if (!std::isfinite(v)) {
        ++d.nonFinite;
        continue;
      }
      const double e = std::abs(v - want) / (relative ? std::max(1.0, std::abs(want)) : 1.0);
      pixelMax = std::max(pixelMax, e);
      sumSq += e * e;
      ++compared;
    }
    perPixel[p] = pixelMax;
    d.maxAbs = std::max(d.maxAbs, pixelMax);
    if (pixelMax > threshold) ++d.pixelsOver;
  }
  if (pixels == 0) return d;
  d.rms = compared ? std::sqrt(sumSq / double(compared)) : 0.0;
  const size_t k = std::min(pixels - 1, size_t(std::ceil(0.99 * double(pixels))) - 1);
  std::nth_element(perPixel.begin(), perPixel.begin() + std::ptrdiff_t(k), perPixel.end());
  d.p99 = perPixel[k];
  return d;
}

}  // namespace nebel
