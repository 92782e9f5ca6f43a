// libFuzzer target: the PVM parser (PVM/PVM2/PVM3 headers, DDS v3d/v3e decoding) on bytes in memory.
// Any exception other than nebel::UserError, an abort (NEBEL_CHECK) or a sanitizer report is a bug.
#include "core/error.h"
#include "volume/pvm.h"

#include <cstddef>
#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<uint8_t> bytes(data, data + size);
  try {
    nebel::DenseVolume v = nebel::parsePvm(bytes, "fuzz.pvm");
    // Every voxel the volume claims must be there.
    if (v.raw.size() != v.voxelCount()) __builtin_trap();
  } catch (const nebel::UserError&) {
  }
  return 0;
}
