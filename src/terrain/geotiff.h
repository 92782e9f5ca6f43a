// GeoTIFF elevation models through GDAL: what terrain users have (SRTM, Copernicus DEM, national
// lidar DEMs, `gdalwarp` output): heights in metres, georeferenced. Only GDAL's GTiff driver is
// allowed, so a file that merely names a TIFF is never handed to another of GDAL's drivers.
#pragma once

#include "core/scene.h"
#include "terrain/heightmap.h"

#include <filesystem>
#include <string>

namespace nebel {

// A TIFF or BigTIFF by its magic bytes (II*\0, MM\0*, II+\0, MM\0+).
bool isTiffFile(const std::filesystem::path& path);
// A raster one of GDAL's drivers identifies (ESRI ASCII grids, ERDAS .img, SRTM .hgt, netCDF, ...).
bool isGdalRaster(const std::filesystem::path& path);
// A height map read through GDAL (a TIFF, or a file none of nebel's own readers takes, PGM, PNG, EXR).
bool isGeoreferencedMap(const std::filesystem::path& path);

// What the header says, without reading the raster.
struct GeoTiffInfo {
  int width = 0, height = 0;
  bool georeferenced = false;     // a geotransform (pixel size and origin)
  double pixelX = 0.0, pixelY = 0.0;  // |pixel size| along x and y, in the CRS's units
  bool geographic = false;        // the CRS is in degrees (EPSG:4326 and other lat/long systems)
  double linearUnitMetres = 1.0;  // a projected CRS's unit in metres (1 for metres, 0.3048 for feet)
  std::string crs;                // the CRS's name, for messages ("" when none)
};
GeoTiffInfo readGeoTiffInfo(const std::filesystem::path& path);

// Band 1 as float, values as they are (metres; not normalised); any format GDAL reads (a TIFF only by
// its GTiff driver). Voids (the band's nodata value, and
// NaN) take the lowest valid elevation; a file with no valid pixel is an error. UserError naming the
// file for anything GDAL cannot read.
HeightField readGeoTiff(const std::filesystem::path& path);

// The terrain keys a GeoTIFF height map implies when the scene leaves them out: height_scale 1 (the
// values are metres already), and size from its georeference ((columns - 1) x pixel width, the same in
// z: the map spans the terrain from its first to its last pixel centre). A map in degrees, or without
// a georeference, needs terrain.size: an error naming the key and the CRS. No-op for other maps.
void resolveTerrainGeoreference(SceneDesc& scene);

}  // namespace nebel
