// libFuzzer target: the terrain map readers of terrain/heightmap.h, readHeightMap (PGM P5, PNG, EXR) and
// readColorImage (PPM P6, PNG), on a file holding the input (the format comes from the magic bytes).
// Any exception other than nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "terrain/heightmap.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

// One scratch file a process on tmpfs (/dev/shm), rewritten for every input and removed at exit: the
// readers under test take paths, and the library gets no in-memory entry point just for fuzzing.
namespace {
std::string scratchPath(const char* ext) {
  static std::string path;
  if (path.empty()) {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    path = std::string(dir) + "/nebel-fuzz-" + std::to_string(getpid()) + ext;
    std::atexit([] { std::remove(path.c_str()); });
  }
  return path;
}

std::string writeScratch(const uint8_t* data, size_t size, const char* ext) {
  const std::string path = scratchPath(ext);
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
  return path;
}
}  // namespace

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
