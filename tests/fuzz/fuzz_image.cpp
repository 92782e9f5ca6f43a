// libFuzzer target: the image readers of core/image_io.h, readExr (OpenEXR) and readPng (libpng), on a
// file holding the input. Any exception other than nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "scratch_file.h"
#include "core/image_io.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using nebel::fuzz::writeScratch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = writeScratch(data, size, ".img");
  try {
    nebel::ImageRGBA img = nebel::readExr(path);
    if (img.pixels.size() != size_t(img.width) * size_t(img.height) * 4) __builtin_trap();
  } catch (const nebel::UserError&) {
  }
  try {
    int w = 0, h = 0, c = 0;
    std::vector<float> px = nebel::readPng(path, w, h, c);
    if (c < 1 || c > 4 || px.size() != size_t(w) * size_t(h) * size_t(c)) __builtin_trap();
  } catch (const nebel::UserError&) {
  }
  return 0;
}
