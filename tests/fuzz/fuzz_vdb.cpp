// libFuzzer target: the OpenVDB wrapper of volume/vdb_volume.h, describeVdbFile and loadVolumeMesh (every
// grid the file holds, plus a missing one), on a file holding the input. Any exception other than
// nebel::UserError, an abort or a sanitizer report is a bug.
#include "core/error.h"
#include "scratch_file.h"
#include "volume/vdb_volume.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using nebel::fuzz::writeScratch;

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
