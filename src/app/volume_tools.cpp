// `nebel import` and `nebel mkcloud` (see volume_tools.h); the work is in src/volume (pvm.h, cloudgen.h).
#include "app/volume_tools.h"

#include "app/commands.h"
#include "app/outputs.h"
#include "core/error.h"
#include "core/progress.h"
#include "volume/cloudgen.h"
#include "volume/pvm.h"

#include <fmt/format.h>

#include <cstdio>

namespace nebel {

namespace {

// The OpenVDB file a tool writes: a .vdb name, checked like every output (outputs.h).
void checkVdbOutput(const std::string& output, const std::vector<NamedPath>& inputs) {
  if (output.empty()) fail("-o: an output file is required");
  if (lowerExtension(output) != ".vdb") fail("-o {}: the output must be an OpenVDB file (.vdb)", output);
  checkOutputs({{"-o", output}}, inputs);
}

}  // namespace

int runImport(const ImportOptions& o) {
  checkVdbOutput(o.output, {{"the input", o.input}});
  const PvmImportResult r = importPvmToVdb(o.input, o.output, o.grid);
  if (!o.quiet) {
    const DenseVolume& v = r.volume;
    std::printf("%s\n", fmt::format("{}: PVM v{}{}, {} x {} x {}, {}-bit, voxel scale {} {} {}", o.input, v.version,
                                    v.ddsCompressed ? " (DDS)" : "", v.dims.x, v.dims.y, v.dims.z,
                                    8 * v.bytesPerVoxel, v.scale.x, v.scale.y, v.scale.z)
                            .c_str());
    std::printf("%s\n", fmt::format("{}: grid '{}', {} active voxels of {}, max {:.4f}{}", o.output, o.grid,
                                    r.activeVoxels, v.voxelCount(), r.maxValue,
                                    r.activeVoxels == 0 ? " (all zero: the grid is empty and renders as nothing)" : "")
                            .c_str());
  }
  return 0;
}

int runMkcloud(const MkcloudOptions& o) {
  checkVdbOutput(o.output, {});
  CloudSpec spec;
  spec.type = parseCloudType(o.type);
  spec.seed = o.seed;
  spec.size = o.size;
  const CloudResult r = [&] {  // voxel layers done, the rate and the time left; cleared before the summary
    Progress progress("nebel mkcloud", "voxel layer", cloudLayout(spec).dims.z, !o.quiet, Progress::Lines::EachTenth);
    return writeCloudVdb(spec, o.output, o.grid, &progress);
  }();
  if (!o.quiet) {
    const CloudLayout& l = r.layout;
    std::printf("%s\n",
                fmt::format("{}: {} seed {}, {} x {} x {} voxels of {:.2f} m ({:.0f} x {:.0f} x {:.0f} m, base at y = 0)",
                            o.output, enumName(spec.type), spec.seed, l.dims.x, l.dims.y, l.dims.z, l.voxelSize,
                            l.extent.x, l.extent.y, l.extent.z)
                    .c_str());
    std::printf("%s\n", fmt::format("  {} active voxels, density {:.3f}..{:.3f}, active box x {:.0f}..{:.0f}, y {:.0f}..{:.0f}, "
                                    "z {:.0f}..{:.0f} m, generated in {:.2f} s",
                                    r.activeVoxels, r.minValue, r.maxValue, r.activeMin.x, r.activeMax.x, r.activeMin.y,
                                    r.activeMax.y, r.activeMin.z, r.activeMax.z, r.seconds)
                            .c_str());
  }
  return 0;
}

}  // namespace nebel
