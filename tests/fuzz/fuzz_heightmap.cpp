// libFuzzer target: the terrain map readers of terrain/heightmap.h, readHeightMap (PGM P5, PNG, EXR) and
// readColorImage (PPM P6, PNG), on a file holding the input (the format comes from the magic bytes).
// Any exception other than nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "scratch_file.h"
#include "terrain/heightmap.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using nebel::fuzz::writeScratch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = writeScratch(data, size, ".map");
  try {
    nebel::HeightField f = nebel::readHeightMap(path);
    if (f.width <= 0 || f.height <= 0 || f.values.size() != size_t(f.width) * size_t(f.height)) __builtin_trap();
    (void)f.sample(0.5 * f.width, 0.5 * f.height);
  } catch (const nebel::UserError&) {
  }
  try {
    nebel::ColorImage c = nebel::readColorImage(path);
    if (c.w <= 0 || c.h <= 0 || c.rgb.size() != size_t(c.w) * size_t(c.h) * 3) __builtin_trap();
  } catch (const nebel::UserError&) {
  }
  return 0;
}
