// Procedural clouds for `nebel mkcloud`: fog volumes (density in [0, 1]) from 3D Perlin / fBm noise
// shaped per cloud type, after the seed talk's spectrum (Röttger 2004: from thin high veils to towering
// storm clouds). No OpenVDB here: the grid is built and written by writeCloudVdb (vdb_write.cpp).
//
// Coordinates are metres, y up. The cloud's base is at y = 0 (scenes translate it to its altitude),
// centred on x = z = 0. Nominal extents (width x height x depth, metres) and typical altitudes (not
// applied; for scenes):
//
//   type          extent x, y, z            look                                        density  base alt.
//   cumulus       1500 x 1000 x 1500        puffy heaps (billowy fBm on domes), flat base   ~0.5-1    1-2 km
//   stratus       5000 x  500 x 5000        flat wide layer, gently varying                 ~0.1-0.4  0.3-1 km
//   cirrus        8000 x  400 x 4000        thin fibrous veils stretched along +x (wind)    ~0.02-0.12 8-10 km
//   cumulonimbus  8000 x 10000 x 8000       3 km tower, anvil ~7 km wide at 6-9.5 km        ~0.7-1    0.5-1.5 km
//
// The grid has size voxels along the longest axis; voxels are cubes of (longest extent / size) metres;
// the other axes get round(extent / voxel) voxels (at least 1). Voxel (i, j, k) is centred at
// x = (i + 1/2) v - nx v / 2, y = j v, z = (k + 1/2) v - nz v / 2, so the lowest layer of the cloud
// lies at y = 0. Output is deterministic for a (type, seed, size): no global random state, every voxel is
// computed on its own (thread order does not matter).
#pragma once

#include "core/enum_names.h"
#include "core/progress.h"

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>

namespace nebel {

inline constexpr int kCloudMinSize = 4;
inline constexpr int kCloudMaxSize = 1024;

// CloudType (core/scene.h) by its name in core/enum_names.h, case-sensitive: `nebel mkcloud --type`.
// UserError naming the option and the accepted names otherwise.
CloudType parseCloudType(const std::string& name);
// Nominal extent in metres (the table above).
glm::dvec3 cloudExtentMetres(CloudType type);

struct CloudSpec {
  CloudType type = CloudType::Cumulus;
  uint64_t seed = 1;
  int size = 128;  // voxels along the longest axis, kCloudMinSize..kCloudMaxSize
};

struct CloudLayout {
  glm::ivec3 dims{0};        // voxels
  double voxelSize = 0.0;    // metres
  glm::dvec3 extent{0.0};    // nominal extent, metres
};

// UserError for a size outside kCloudMinSize..kCloudMaxSize (names --size).
CloudLayout cloudLayout(const CloudSpec& spec);

// The density field of one cloud. Thread-safe (const after construction).
class CloudField {
 public:
  explicit CloudField(const CloudSpec& spec);
  const CloudLayout& layout() const { return layout_; }
  const CloudSpec& spec() const { return spec_; }
  // Density in [0, 1] at a point (metres, cloud frame above); 0 outside the nominal box.
  float density(const glm::dvec3& p) const;
  // Density of voxel (i, j, k) (its centre, as in the header comment).
  float densityAt(int i, int j, int k) const;
  // World position of voxel (i, j, k)'s centre.
  glm::dvec3 voxelCentre(int i, int j, int k) const;

 private:
  double noise(double x, double y, double z) const;        // improved Perlin noise, ~[-1, 1]
  double fbm(glm::dvec3 p, int octaves) const;               // normalised sum, ~[-1, 1]
  double billow(glm::dvec3 p, int octaves) const;            // sum of |noise|, ~[0, 1]
  float cumulus(const glm::dvec3& p) const;
  float stratus(const glm::dvec3& p) const;
  float cirrus(const glm::dvec3& p) const;
  float cumulonimbus(const glm::dvec3& p) const;

  CloudSpec spec_;
  CloudLayout layout_;
  std::array<uint8_t, 512> perm_{};
  glm::dvec3 offset_{0.0};  // seed-dependent shift of the noise domain
  struct Lobe {
    glm::dvec3 centre;  // normalised (u, h, w), h = 0 for base-standing lobes
    glm::dvec3 radius;  // normalised
  };
  std::array<Lobe, 6> lobes_{};
  int lobeCount_ = 0;
};

struct CloudResult {
  CloudLayout layout;
  uint64_t activeVoxels = 0;
  float minValue = 0.0f, maxValue = 0.0f;  // over active voxels
  glm::dvec3 activeMin{0.0}, activeMax{0.0};  // world bbox of the active voxel centres (metres)
  double seconds = 0.0;                       // generation time (without the write)
};

// `nebel mkcloud`: generates the cloud and writes an OpenVDB file with one FloatGrid `grid` (class fog
// volume, values in [0, 1], zero voxels inactive; metadata cloud_type, cloud_seed), atomically (temporary
// file + rename; nothing left on error). `progress` (optional) counts the voxel layers along z, of
// cloudLayout(spec).dims.z. Implemented in vdb_write.cpp.
CloudResult writeCloudVdb(const CloudSpec& spec, const std::filesystem::path& out, const std::string& grid = "density",
                          Progress* progress = nullptr);

}  // namespace nebel
