// GeoTIFF height maps (terrain/geotiff.h), on files written here with GDAL: values read as they are
// (metres), voids filled, the terrain's size and height scale from the georeference in the CRS's
// units, and every failure a UserError naming the file or key.
#include "core/error.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "terrain/geotiff.h"
#include "terrain/heightmap.h"

#include <cpl_conv.h>
#include <gdal.h>
#include <ogr_srs_api.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace nebel;

namespace {

fs::path scratch(const std::string& name) {
  return fs::temp_directory_path() / ("nebel-geotiff-" + std::to_string(::getpid()) + "-" + name);
}

// A float32 (or int16) GeoTIFF of w x h with the given values, pixel size and EPSG code (0: none).
fs::path writeTiff(const std::string& name, int w, int h, const std::vector<float>& values, double pixel, int epsg,
                   std::optional<double> nodata = std::nullopt, GDALDataType type = GDT_Float32) {
  GDALAllRegister();
  fs::path p = scratch(name);
  GDALDriverH drv = GDALGetDriverByName("GTiff");
  GDALDatasetH d = GDALCreate(drv, p.c_str(), w, h, 1, type, nullptr);
  EXPECT_NE(d, nullptr);
  if (pixel > 0) {
    double gt[6] = {500000.0, pixel, 0.0, 4100000.0, 0.0, -pixel};
    GDALSetGeoTransform(d, gt);
  }
  if (epsg) {
    OGRSpatialReferenceH srs = OSRNewSpatialReference(nullptr);
    OSRImportFromEPSG(srs, epsg);
    GDALSetSpatialRef(d, srs);
    OSRDestroySpatialReference(srs);
  }
  GDALRasterBandH band = GDALGetRasterBand(d, 1);
  if (nodata) GDALSetRasterNoDataValue(band, *nodata);
  std::vector<float> v = values;
  EXPECT_EQ(GDALRasterIO(band, GF_Write, 0, 0, w, h, v.data(), w, h, GDT_Float32, 0, 0), CE_None);
  GDALClose(d);
  return p;
}

SceneDesc terrainScene(const fs::path& map, const std::string& extra = "") {
  return parseScene(R"({"terrain": {"height_map": ")" + map.string() + "\"" + extra + "}}", "s.json", "/");
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// Heights in metres come back as they are, below sea level included.
TEST(GeoTiff, ValuesAreMetresAsTheyAre) {
  const std::vector<float> v = {-12.5f, 0.0f, 431.25f, 4807.0f, 1.0f, 2.0f};
  fs::path p = writeTiff("a.tif", 3, 2, v, 30.0, 32610);
  EXPECT_TRUE(isTiffFile(p));
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 3);
  ASSERT_EQ(f.height, 2);
  EXPECT_EQ(f.values, v);
  // An int16 DEM (SRTM's type) the same.
  fs::path q = writeTiff("i.tif", 3, 2, {-12, 0, 431, 4807, 1, 2}, 30.0, 32610, std::nullopt, GDT_Int16);
  EXPECT_EQ(readHeightMap(q).values, (std::vector<float>{-12, 0, 431, 4807, 1, 2}));
  fs::remove(p);
  fs::remove(q);
}

// Voids (the nodata value, and NaN) take the lowest valid elevation; all voids is an error.
TEST(GeoTiff, VoidsTakeTheLowestValidElevation) {
  const float nan = std::nanf("");
  fs::path p = writeTiff("v.tif", 2, 2, {-32768.0f, 120.0f, nan, 80.0f}, 30.0, 32610, -32768.0);
  EXPECT_EQ(readHeightMap(p).values, (std::vector<float>{80.0f, 120.0f, 80.0f, 80.0f}));
  fs::path all = writeTiff("all.tif", 2, 2, {-9999, -9999, -9999, -9999}, 30.0, 32610, -9999.0);
  EXPECT_NE(errorOf([&] { readHeightMap(all); }).find("every pixel"), std::string::npos);
  fs::remove(p);
  fs::remove(all);
}

// The size from the georeference: (columns - 1) x pixel, (rows - 1) x pixel, in metres (a CRS in US
// survey feet converted), height_scale 1; the scene's own keys win.
TEST(GeoTiff, TheGeoreferenceSizesTheTerrain) {
  fs::path utm = writeTiff("utm.tif", 5, 3, std::vector<float>(15, 100.0f), 30.0, 32610);
  SceneDesc s = terrainScene(utm);
  resolveTerrainGeoreference(s);
  EXPECT_DOUBLE_EQ(s.terrain.sizeMetres.x, 120.0);
  EXPECT_DOUBLE_EQ(s.terrain.sizeMetres.y, 60.0);
  EXPECT_EQ(s.terrain.heightScale, 1.0);
  SceneDesc own = terrainScene(utm, R"(, "size": [500, 300], "height_scale": 2)");
  resolveTerrainGeoreference(own);
  EXPECT_EQ(own.terrain.sizeMetres, glm::dvec2(500, 300));
  EXPECT_EQ(own.terrain.heightScale, 2.0);

  fs::path feet = writeTiff("ft.tif", 3, 3, std::vector<float>(9, 10.0f), 100.0, 2227);  // California zone 3, US ft
  SceneDesc f = terrainScene(feet);
  resolveTerrainGeoreference(f);
  EXPECT_NEAR(f.terrain.sizeMetres.x, 200.0 * 1200.0 / 3937.0, 1e-9);

  // Degrees or no georeference: terrain.size is needed, and the message says so.
  fs::path geo = writeTiff("geo.tif", 3, 3, std::vector<float>(9, 10.0f), 0.001, 4326);
  SceneDesc g = terrainScene(geo);
  EXPECT_NE(errorOf([&] { resolveTerrainGeoreference(g); }).find("terrain.size"), std::string::npos);
  SceneDesc gs = terrainScene(geo, R"(, "size": [300, 300])");
  resolveTerrainGeoreference(gs);
  EXPECT_EQ(gs.terrain.sizeMetres, glm::dvec2(300, 300));
  fs::path bare = writeTiff("bare.tif", 3, 3, std::vector<float>(9, 10.0f), 0.0, 0);
  SceneDesc b = terrainScene(bare);
  EXPECT_NE(errorOf([&] { resolveTerrainGeoreference(b); }).find("no georeference"), std::string::npos);

  // Other maps are untouched: a PGM keeps height_scale's default.
  SceneDesc pgm = parseScene(R"({"terrain": {"height_map": "map.pgm"}})", "s.json", "/");
  resolveTerrainGeoreference(pgm);
  EXPECT_EQ(pgm.terrain.heightScale, 100.0);
  for (const fs::path& p : {utm, feet, geo, bare}) fs::remove(p);
}

// A file that starts like a TIFF but is not one: an error naming the file, from GDAL's message.
TEST(GeoTiff, ABrokenTiffNamesTheFile) {
  fs::path p = scratch("broken.tif");
  std::ofstream(p, std::ios::binary) << std::string("II*\0\x08\0\0\0garbage", 15);
  std::string e = errorOf([&] { readHeightMap(p); });
  EXPECT_NE(e.find(p.string()), std::string::npos) << e;
  EXPECT_NE(e.find("GeoTIFF"), std::string::npos) << e;
  fs::remove(p);
}

// Any raster GDAL reads: an ESRI ASCII grid (metres, no CRS: its units taken as metres), voids filled,
// sized by its cell size; a file no reader takes names the file.
TEST(GeoTiff, OtherGdalRastersAreHeightMapsToo) {
  fs::path p = scratch("grid.asc");
  std::ofstream(p) << "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 25\nNODATA_value -9999\n"
                      "10 20 30\n40 -9999 60\n";
  EXPECT_FALSE(isTiffFile(p));
  EXPECT_TRUE(isGeoreferencedMap(p));
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 3);
  ASSERT_EQ(f.height, 2);
  EXPECT_EQ(f.values, (std::vector<float>{10, 20, 30, 40, 10, 60}));
  SceneDesc s = terrainScene(p);
  resolveTerrainGeoreference(s);
  EXPECT_EQ(s.terrain.sizeMetres, glm::dvec2(50, 25));
  EXPECT_EQ(s.terrain.heightScale, 1.0);
  fs::path junk = scratch("junk.map");
  std::ofstream(junk) << "garbage data here";
  EXPECT_FALSE(isGeoreferencedMap(junk));
  EXPECT_NE(errorOf([&] { readHeightMap(junk); }).find(junk.string()), std::string::npos);
  fs::remove(p);
  fs::remove(junk);
}
