// libFuzzer target: the OpenVDB wrapper of volume/vdb_volume.h, describeVdbFile and loadVolumeMesh (every
// grid the file holds, plus a missing one), on a file holding the input. Any exception other than
// nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "volume/vdb_volume.h"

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
  const std::string path = writeScratch(data, size, ".vdb");
  std::vector<std::string> grids{"density"};
  try {
    for (const nebel::GridSummary& g : nebel::describeVdbFile(path)) grids.push_back(g.name);
  } catch (const nebel::UserError&) {
  }
  if (grids.size() > 4) grids.resize(4);
  for (const std::string& grid : grids) {
    nebel::VolumeDesc desc;
    desc.file = path;
    desc.grid = grid;
    try {
      (void)nebel::loadVolumeMesh(desc);
    } catch (const nebel::UserError&) {
    }
  }
  return 0;
}
