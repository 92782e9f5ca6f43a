// compareImages (core/image_compare.h), shared by `nebel bench` and the pixel tests, on images whose
// errors are known in closed form.
#include "core/image_compare.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace nebel;

namespace {

ImageRGBA blank(int w, int h, float v = 0.0f) {
  ImageRGBA img;
  img.width = w;
  img.height = h;
  img.pixels.assign(size_t(w) * size_t(h) * 4, v);
  return img;
}

}  // namespace

TEST(ImageCompare, MaxRmsAndPercentileOfARamp) {
  // 100 pixels, red error i / 100 (i = 0..99), green, blue and alpha equal.
  ImageRGBA image = blank(10, 10), expected = blank(10, 10);
  for (int i = 0; i < 100; ++i) image.pixels[size_t(i) * 4] = float(i) / 100.0f;
  ImageDiff d = compareImages(image, expected, 0.5);
  // float(i / 100) differs from i / 100 by < 3e-8: the tolerances below.
  EXPECT_NEAR(d.maxAbs, 0.99, 3e-8);
  EXPECT_NEAR(d.p99, 0.98, 3e-8);  // the ceil(0.99 x 100) = 99th smallest of 0, 0.01, ..., 0.99
  // rms over 300 channels: sqrt(sum (i/100)^2 / 300) = sqrt(32.835 / 300).
  EXPECT_NEAR(d.rms, std::sqrt(32.835 / 300.0), 1e-7);
  EXPECT_EQ(d.pixelsOver, 49u);  // 0.51 .. 0.99
  EXPECT_EQ(d.nonFinite, 0u);
}

TEST(ImageCompare, RelativeAlphaAndNonFiniteValues) {
  ImageRGBA image = blank(2, 1), expected = blank(2, 1);
  expected.pixels[0] = 4.0f;  // pixel 0 red: 6 against 4
  image.pixels[0] = 6.0f;
  image.pixels[3] = 0.25f;  // pixel 0 alpha
  image.pixels[5] = std::numeric_limits<float>::quiet_NaN();  // pixel 1 green
  EXPECT_EQ(compareImages(image, expected).maxAbs, 2.0);
  EXPECT_EQ(compareImages(image, expected, 0.0, false, /*relative=*/true).maxAbs, 0.5);  // 2 / max(1, 4)
  ImageDiff alpha = compareImages(image, expected, 0.0, /*withAlpha=*/true, true);
  EXPECT_EQ(alpha.maxAbs, 0.5);
  EXPECT_EQ(alpha.nonFinite, 1u);
  // 7 finite channels compared: errors 0.5 and 0.25, the rest 0.
  EXPECT_DOUBLE_EQ(alpha.rms, std::sqrt((0.25 + 0.0625) / 7.0));
  EXPECT_EQ(alpha.pixelsOver, 1u);  // pixel 1's finite channels are all equal
  ImageRGBA onlyAlpha = blank(2, 1);
  onlyAlpha.pixels[3] = 1.0f;
  EXPECT_EQ(compareImages(onlyAlpha, blank(2, 1)).maxAbs, 0.0);
  EXPECT_EQ(compareImages(onlyAlpha, blank(2, 1), 0.0, true).maxAbs, 1.0);
}

TEST(ImageCompare, SizesMustAgreeAndEmptyImagesHaveNoError) {
  EXPECT_DEATH(compareImages(blank(2, 2), blank(2, 3)), "2x2 against 2x3");  // NEBEL_CHECK: a caller's bug
  ImageDiff d = compareImages(blank(0, 0), blank(0, 0));
  EXPECT_EQ(d.maxAbs, 0.0);
  EXPECT_EQ(d.rms, 0.0);
  EXPECT_EQ(d.p99, 0.0);
}
