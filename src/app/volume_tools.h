// `nebel import` (PVM -> OpenVDB fog volume) and `nebel mkcloud` (procedural clouds -> OpenVDB).
// main.cpp parses the command line into these option structs.
#pragma once

#include <cstdint>
#include <string>

namespace nebel {

struct ImportOptions {
  std::string input;             // IN.pvm (plain or DDS-compressed PVM v1/v2/v3)
  std::string output;            // OUT.vdb
  std::string grid = "density";  // grid name in OUT.vdb
  bool quiet = false;
};

struct MkcloudOptions {
  std::string type = "cumulus";  // cumulus | stratus | cirrus | cumulonimbus
  uint64_t seed = 1;
  int size = 128;                // voxels along the longest axis
  std::string output;            // OUT.vdb
  std::string grid = "density";
  bool quiet = false;
};

int runImport(const ImportOptions& options);
int runMkcloud(const MkcloudOptions& options);

}  // namespace nebel
