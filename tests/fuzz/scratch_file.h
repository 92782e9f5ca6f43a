// The fuzz targets' scratch file: one a process on tmpfs (/dev/shm), rewritten for every input and
// removed at exit. The readers under test take paths, and the library gets no in-memory entry point
// just for fuzzing.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace nebel::fuzz {

inline std::string scratchPath(const char* ext) {
  static std::string path;
  if (path.empty()) {
    const char* dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    path = std::string(dir) + "/nebel-fuzz-" + std::to_string(getpid()) + ext;
    std::atexit([] { std::remove(path.c_str()); });
  }
  return path;
}

inline std::string writeScratch(const uint8_t* data, size_t size, const char* ext) {
  const std::string path = scratchPath(ext);
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) __builtin_trap();
  if (size && std::fwrite(data, 1, size, f) != size) __builtin_trap();
  std::fclose(f);
  return path;
}

}  // namespace nebel::fuzz
