// The OpenVDB side of `nebel import` and `nebel mkcloud`: building fog-volume FloatGrids from a PVM
// volume or a cloud field, and writing grids atomically. Only for code that links OpenVDB itself (the
// OpenVDB-free entry points are importPvmToVdb in pvm.h and writeCloudVdb in cloudgen.h).
#pragma once

#include "volume/cloudgen.h"
#include "volume/pvm.h"

#include <openvdb/openvdb.h>

#include <filesystem>
#include <string>

namespace nebel {

// Fog volume `name`: value = raw / max possible, zeros inactive, index (x,y,z) = PVM voxel (x,y,z),
// transform = scale (sx, sy, sz) (a ScaleMap; UniformScaleMap when the scales are equal).
openvdb::FloatGrid::Ptr gridFromPvm(const DenseVolume& volume, const std::string& name);

// Fog volume `name` of the cloud (layout in cloudgen.h; filled in parallel with TBB, deterministic).
// If `result` is given it receives the statistics (not the timing); `progress`, where given, counts the
// voxel layers along z (its total: the layout's dims.z).
openvdb::FloatGrid::Ptr gridFromCloud(const CloudField& field, const std::string& name, CloudResult* result = nullptr,
                                      Progress* progress = nullptr);

// Writes the grids to `out` with openvdb::io::File through a temporary file in the same folder that is
// renamed over `out` once complete; on any error the temporary is removed and a UserError naming `out`
// is thrown.
void writeGridsAtomic(const openvdb::GridPtrVec& grids, const std::filesystem::path& out);

}  // namespace nebel
