// Height maps, colour textures and procedural terrain for the terrain module (no Vulkan).
//
// Readers pick the format from the file's magic bytes (not its extension):
//   PGM P5  8- or 16-bit (16-bit samples are big-endian, maxval 1..65535, '#' comments) -> value/maxval
//   PNG     1..16-bit grey, or the first channel of a colour PNG                        -> [0,1]
//   EXR     the R channel as float, used as-is (NOT normalised): with heightScale = 1 an EXR holds
//           metres directly; negative values and values above 1 are kept.
//   TIFF    a GeoTIFF through GDAL (terrain/geotiff.h): band 1 as float, as-is (metres), voids filled;
//   other   any raster another of GDAL's drivers identifies, the same way.
// Every problem (missing file, not a PGM/PNG/EXR, 0x0, more than 2^28 pixels, maxval 0 or > 65535,
// truncated body) is a nebel::UserError naming the file. Sizes are computed in 64 bits and checked
// before anything is allocated.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace nebel {

// A scalar field on a regular grid: column index along +x, row 0 on the -z edge (scene.h).
struct HeightField {
  int width = 0, height = 0;
  std::vector<float> values;  // row-major, width*height; normalised value/maxval in [0,1] (EXR: as-is)

  float at(int x, int y) const { return values[size_t(y) * size_t(width) + size_t(x)]; }
  // Bilinear sample at continuous grid coordinates (clamped to the grid).
  double sample(double x, double y) const;
};

// 8-bit RGB colour image, row 0 at the top (= the -z edge for terrain textures).
struct ColorImage {
  int w = 0, h = 0;
  std::vector<uint8_t> rgb;  // w*h*3
};

// The largest image accepted (pixels); bigger headers are rejected as "too large" before allocating.
inline constexpr uint64_t kMaxImagePixels = uint64_t(1) << 28;

HeightField readHeightMap(const std::filesystem::path& path);

// PPM P6 (maxval 1..65535; > 255 is 16-bit big-endian, scaled to 8 bits) or PNG (grey is replicated,
// alpha dropped, 16-bit rounded to 8).
ColorImage readColorImage(const std::filesystem::path& path);

// Deterministic (for a seed, on any platform: integer hashing and IEEE double arithmetic only)
// fBm gradient noise with ridged mountains, domain warping and flattened valleys; size x size,
// values normalised to exactly [0,1]. size >= 2.
HeightField proceduralTerrain(uint32_t seed, int size);
// A volcanic island (terrain.procedural.shape "island"): a shield volcano with a summit caldera,
// gullies down its flanks and a noise-warped coast, spanning about 0.7 of the map, the sea floor
// around it the lowest values; deterministic like proceduralTerrain, normalised to exactly [0,1]
// (the coast at about 0.04: a ground plane there is the sea).
HeightField proceduralIsland(uint32_t seed, int size);

// Ground fog pooled in the valleys of `terrain`: thickness in [0,1], high where the (smoothed) terrain
// is low, exactly 0 on ridges and high ground, smooth (C1 smoothstep of a blurred height), lightly
// modulated by seeded noise. size x size; the terrain is resampled bilinearly to it.
HeightField proceduralFogMap(const HeightField& terrain, uint32_t seed, int size);

}  // namespace nebel
