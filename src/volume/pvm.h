// Röttger's PVM volume format (the V^3 / libMini format), read into a dense box of values. No OpenVDB
// here; the conversion to an OpenVDB fog volume is importPvmToVdb (implemented in vdb_write.cpp).
//
// The format, as libMini's readPVMvolume writes and reads it (ddsbase.cpp):
//   "PVM\n"                      version 1
//   "PVM2\n"                     version 2: the dimension line is followed by a line "sx sy sz"
//   "PVM3\n"                     version 3: as version 2, plus 4 NUL-terminated strings after the data
//                                (description, courtesy, parameter, comment; each may be empty)
//   optional lines starting with '#' (comments; accepted before any header line)
//   "W H D\n"                    the dimensions, voxels
//   ["sx sy sz\n"]               voxel scales (versions 2 and 3), > 0
//   "components\n"               bytes per voxel: 1 = 8-bit, 2 = 16-bit big-endian (MSB first)
//   raw data, W*H*D*components bytes, x fastest, then y, then z; nothing after it (v1/v2) or exactly
//   the 4 strings (v3).
// Components 3 and 4 (RGB, RGBA) exist in the wild but are rejected: only scalar volumes are supported.
//
// Whole files wrapped in libMini's "DDS v3d\n" / "DDS v3e\n" compression (a bit-stream of runs of
// variable-width deltas, optionally with a 2D predictor and byte de-interleaving) are decoded first.
//
// Every problem is a UserError naming the file: not a PVM file, a bad or missing header line, a zero
// or absurd size (more than 2^31 voxels; all sizes checked in 64 bits before anything is allocated),
// data cut short, trailing bytes, unsupported components, a corrupt DDS stream.
#pragma once

#include <glm/glm.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace nebel {

struct DenseVolume {
  glm::ivec3 dims{0};            // W, H, D
  glm::dvec3 scale{1.0};         // voxel size per axis (PVM2/PVM3; 1,1,1 for PVM v1)
  int bytesPerVoxel = 1;         // 1 (8-bit) or 2 (16-bit)
  int version = 1;               // 1, 2 or 3
  bool ddsCompressed = false;    // the file was DDS-wrapped
  std::vector<uint16_t> raw;     // dims.x*dims.y*dims.z raw values, x fastest
  std::string description, courtesy, parameter, comment;  // PVM3 strings (empty otherwise)

  uint64_t voxelCount() const { return uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z); }
  double maxPossible() const { return bytesPerVoxel == 2 ? 65535.0 : 255.0; }
  // raw / max possible, in [0, 1].
  float value(int x, int y, int z) const {
    return float(raw[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z))] / maxPossible());
  }
};

// The most voxels a PVM may have (2^31).
inline constexpr uint64_t kPvmMaxVoxels = uint64_t(1) << 31;

// Reads a PVM file (DDS-wrapped or not). UserError naming the file for anything wrong (see above).
DenseVolume readPvm(const std::filesystem::path& file);

// Parses PVM bytes already in memory (`name` is used in messages).
DenseVolume parsePvm(const std::vector<uint8_t>& bytes, const std::string& name);

// libMini's DDS decoding of the bytes after the "DDS v3d\n" (interleaveBlock = 0) or "DDS v3e\n"
// (interleaveBlock = 2^24) magic. UserError naming `name` if the stream decodes to nothing or to more
// than maxBytes.
std::vector<uint8_t> decodeDds(const std::vector<uint8_t>& chunk, uint32_t interleaveBlock, const std::string& name,
                               uint64_t maxBytes = (uint64_t(1) << 32) - 1);

struct PvmImportResult {
  DenseVolume volume;          // what was read (raw values kept)
  uint64_t activeVoxels = 0;   // non-zero voxels written
  float maxValue = 0.0f;       // largest normalised value
};

// `nebel import`: reads `in` and writes an OpenVDB file `out` holding one FloatGrid named `grid`, class
// fog volume, value = raw / (255 or 65535), zero voxels inactive, index (x,y,z) = PVM voxel (x,y,z),
// transform = scale (sx, sy, sz) (voxel centre (i,j,k) at world (i sx, j sy, k sz)); the PVM3 strings
// are kept as grid metadata (pvm_description, ...). An all-zero volume gives an empty grid (renders as
// nothing). The write is atomic: a temporary file next to `out`, renamed when complete; on any error
// nothing is left behind. Implemented in vdb_write.cpp.
PvmImportResult importPvmToVdb(const std::filesystem::path& in, const std::filesystem::path& out,
                               const std::string& grid = "density");

}  // namespace nebel
