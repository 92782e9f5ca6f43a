// GeoTIFF height maps through GDAL's C API (geotiff.h).
#include "terrain/geotiff.h"

#include "core/error.h"

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal.h>
#include <ogr_srs_api.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <mutex>

namespace nebel {
namespace {

void registerGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();  // opened with the GTiff driver only (open())
    // GDAL's messages become our errors (CPLGetLastErrorMsg), never lines on stderr; a small block
    // cache: a height map is read once.
    CPLSetErrorHandler(CPLQuietErrorHandler);
    GDALSetCacheMax64(64 << 20);
  });
}

struct DatasetCloser {
  void operator()(void* d) const { GDALClose(d); }
};
using Dataset = std::unique_ptr<void, DatasetCloser>;

// A TIFF by GDAL's GTiff driver only; any other file by whichever of GDAL's raster drivers takes it.
Dataset open(const std::filesystem::path& path) {
  registerGdal();
  CPLErrorReset();
  const bool tiff = isTiffFile(path);
  const char* const gtiff[] = {"GTiff", nullptr};
  GDALDatasetH d = GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY, tiff ? gtiff : nullptr, nullptr, nullptr);
  if (!d) {
    const std::string why = CPLGetLastErrorMsg();
    fail("{}: not a readable {}{}{}", path.string(), tiff ? "GeoTIFF" : "raster (no GDAL driver reads it)",
         why.empty() ? "" : ": ", why);
  }
  return Dataset(d);
}

}  // namespace

bool isGdalRaster(const std::filesystem::path& path) {
  registerGdal();
  CPLErrorReset();
  GDALDriverH driver = GDALIdentifyDriverEx(path.c_str(), GDAL_OF_RASTER, nullptr, nullptr);
  return driver != nullptr;
}

bool isTiffFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char m[4] = {};
  in.read(reinterpret_cast<char*>(m), 4);
  if (in.gcount() < 4) return false;
  const bool le = m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0;
  const bool be = m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43);
  return le || be;
}

bool isGeoreferencedMap(const std::filesystem::path& path) {
  if (isTiffFile(path)) return true;
  std::ifstream in(path, std::ios::binary);
  unsigned char m[4] = {};
  in.read(reinterpret_cast<char*>(m), 4);
  if (in.gcount() == 0) return false;
  const bool own = (m[0] == 'P' && (m[1] == '5' || m[1] == '6')) || (m[0] == 0x89 && m[1] == 'P' && m[2] == 'N') ||
                   (m[0] == 0x76 && m[1] == 0x2f && m[2] == 0x31 && m[3] == 0x01);  // PGM/PPM, PNG, EXR
  return !own && isGdalRaster(path);
}

GeoTiffInfo readGeoTiffInfo(const std::filesystem::path& path) {
  Dataset d = open(path);
  GeoTiffInfo info;
  info.width = GDALGetRasterXSize(d.get());
  info.height = GDALGetRasterYSize(d.get());
  double gt[6];
  if (GDALGetGeoTransform(d.get(), gt) == CE_None && std::isfinite(gt[1]) && std::isfinite(gt[5]) && gt[1] != 0.0 &&
      gt[5] != 0.0) {
    info.georeferenced = true;
    info.pixelX = std::abs(gt[1]);
    info.pixelY = std::abs(gt[5]);
  }
  if (OGRSpatialReferenceH srs = GDALGetSpatialRef(d.get())) {
    if (const char* n = OSRGetName(srs)) info.crs = n;
    info.geographic = OSRIsGeographic(srs) != 0;
    if (OSRIsProjected(srs)) {
      const double unit = OSRGetLinearUnits(srs, nullptr);
      if (std::isfinite(unit) && unit > 0.0) info.linearUnitMetres = unit;
    }
  }
  return info;
}

HeightField readGeoTiff(const std::filesystem::path& path) {
  Dataset d = open(path);
  const int w = GDALGetRasterXSize(d.get()), h = GDALGetRasterYSize(d.get());
  if (GDALGetRasterCount(d.get()) < 1) fail("{}: the GeoTIFF has no raster band", path.string());
  if (w <= 0 || h <= 0) fail("{}: image is {}x{} (empty)", path.string(), w, h);
  if (uint64_t(w) * uint64_t(h) > kMaxImagePixels)
    fail("{}: image is too large ({}x{} pixels, the limit is 2^28)", path.string(), w, h);
  GDALRasterBandH band = GDALGetRasterBand(d.get(), 1);
  HeightField f{w, h, {}};
  f.values.resize(size_t(w) * size_t(h));
  CPLErrorReset();
  if (GDALRasterIO(band, GF_Read, 0, 0, w, h, f.values.data(), w, h, GDT_Float32, 0, 0) != CE_None)
    fail("{}: cannot read the GeoTIFF's pixels: {}", path.string(), CPLGetLastErrorMsg());
  int hasNodata = 0;
  const double nodata = GDALGetRasterNoDataValue(band, &hasNodata);
  auto isVoid = [&](float v) { return !std::isfinite(v) || (hasNodata && double(v) == double(float(nodata))); };
  float lowest = std::numeric_limits<float>::infinity();
  for (float v : f.values)
    if (!isVoid(v)) lowest = std::min(lowest, v);
  if (!std::isfinite(lowest)) fail("{}: every pixel of the GeoTIFF is a void (nodata or NaN)", path.string());
  for (float& v : f.values)
    if (isVoid(v)) v = lowest;
  return f;
}

void resolveTerrainGeoreference(SceneDesc& scene) {
  TerrainDesc& t = scene.terrain;
  if (!t.enabled || t.procedural || t.heightMap.empty() || !isGeoreferencedMap(t.heightMap)) return;
  if (!t.heightScaleGiven) t.heightScale = 1.0;
  if (t.sizeGiven) return;
  const GeoTiffInfo info = readGeoTiffInfo(t.heightMap);
  if (info.geographic)
    fail("terrain.size: {} is in geographic coordinates ({}: degrees), so its size in metres is not known; give "
         "terrain.size in metres, or reproject it (gdalwarp -t_srs EPSG:<UTM zone> in.tif out.tif)",
         t.heightMap.string(), info.crs.empty() ? "latitude/longitude" : info.crs);
  if (!info.georeferenced)
    fail("terrain.size: {} has no georeference (pixel size); give terrain.size in metres", t.heightMap.string());
  if (info.width < 2 || info.height < 2)
    fail("terrain.height_map: {}: the map is {}x{} pixels; it needs at least 2x2", t.heightMap.string(), info.width,
         info.height);
  t.sizeMetres = glm::dvec2(double(info.width - 1) * info.pixelX * info.linearUnitMetres,
                            double(info.height - 1) * info.pixelY * info.linearUnitMetres);
  if (!(t.sizeMetres.x > 0 && t.sizeMetres.y > 0 && t.sizeMetres.x <= kMaxTerrainExtentMetres &&
        t.sizeMetres.y <= kMaxTerrainExtentMetres))
    fail("terrain.size: {}'s georeference gives {} x {} m, outside (0, {:g}] m; give terrain.size", t.heightMap.string(),
         t.sizeMetres.x, t.sizeMetres.y, kMaxTerrainExtentMetres);
}

}  // namespace nebel
