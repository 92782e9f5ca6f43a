// libFuzzer target: the image readers of core/image_io.h, readExr (OpenEXR) and readPng (libpng), on a
// file holding the input. Any exception other than nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "core/image_io.h"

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
