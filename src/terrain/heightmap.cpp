// Height-map and texture readers, procedural terrain and fog (see heightmap.h).
#include "terrain/heightmap.h"

#include "core/error.h"
#include "core/image_io.h"
#include "terrain/geotiff.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <system_error>

namespace nebel {

double HeightField::sample(double x, double y) const {
  x = std::clamp(x, 0.0, double(width - 1));
  y = std::clamp(y, 0.0, double(height - 1));
  int x0 = std::min(int(x), std::max(width - 2, 0));
  int y0 = std::min(int(y), std::max(height - 2, 0));
  int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  double fx = x - x0, fy = y - y0;
  double a = at(x0, y0), b = at(x1, y0), c = at(x0, y1), d = at(x1, y1);
  return (1 - fy) * ((1 - fx) * a + fx * b) + fy * ((1 - fx) * c + fx * d);
}

namespace {

std::string name(const std::filesystem::path& p) { return p.string(); }

enum class Kind { Pgm, Ppm, Png, Exr, Unknown };

Kind sniff(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open file", name(path));
  unsigned char m[8] = {};
  in.read(reinterpret_cast<char*>(m), 8);
  std::streamsize n = in.gcount();
  if (n >= 2 && m[0] == 'P' && m[1] == '5') return Kind::Pgm;
  if (n >= 2 && m[0] == 'P' && m[1] == '6') return Kind::Ppm;
  if (n >= 8 && m[0] == 0x89 && m[1] == 'P' && m[2] == 'N' && m[3] == 'G') return Kind::Png;
  if (n >= 4 && m[0] == 0x76 && m[1] == 0x2f && m[2] == 0x31 && m[3] == 0x01) return Kind::Exr;
  if (n == 0) fail("{}: empty file", name(path));
  return Kind::Unknown;
}

struct PnmHeader {
  uint64_t width = 0, height = 0, maxval = 0;
  uint64_t dataOffset = 0;
  int bytesPerSample = 1;
};

// Parses "Pn <ws> W <ws> H <ws> MAXVAL <one ws>" with '#' comments; never allocates from the header.
PnmHeader readPnmHeader(const std::filesystem::path& path, std::ifstream& in, char magic) {
  PnmHeader h;
  char p = 0, k = 0;
  in.get(p);
  in.get(k);
  if (!in || p != 'P' || k != magic)
    fail("{}: not a {} file (expected magic 'P{}')", name(path), magic == '5' ? "PGM" : "PPM", magic);
  auto readNumber = [&](const char* what) -> uint64_t {
    int c = in.get();
    for (;;) {  // whitespace and comments
      if (c == '#') {
        while (c != EOF && c != '\n' && c != '\r') c = in.get();
      } else if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') {
        c = in.get();
      } else {
        break;
      }
    }
    if (c == EOF) fail("{}: truncated header (missing {})", name(path), what);
    if (c < '0' || c > '9') fail("{}: bad header: expected a number for the {}", name(path), what);
    uint64_t v = 0;
    while (c >= '0' && c <= '9') {
      if (v > (uint64_t(1) << 40)) fail("{}: bad header: {} is too large", name(path), what);
      v = v * 10 + uint64_t(c - '0');
      c = in.get();
    }
    if (c == EOF) fail("{}: truncated header after the {}", name(path), what);
    if (!(c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'))
      fail("{}: bad header: no whitespace after the {}", name(path), what);
    return v;
  };
  h.width = readNumber("width");
  h.height = readNumber("height");
  h.maxval = readNumber("maxval");
  if (h.width == 0 || h.height == 0)
    fail("{}: image is {}x{} (empty)", name(path), h.width, h.height);
  if (h.width > kMaxImagePixels || h.height > kMaxImagePixels ||
      h.width * h.height > kMaxImagePixels)
    fail("{}: image is too large ({}x{} pixels, the limit is 2^28)", name(path), h.width, h.height);
  if (h.maxval == 0 || h.maxval > 65535)
    fail("{}: maxval {} is out of range (1..65535)", name(path), h.maxval);
  h.bytesPerSample = h.maxval < 256 ? 1 : 2;
  std::streamoff off = in.tellg();
  if (off < 0) fail("{}: cannot read header", name(path));
  h.dataOffset = uint64_t(off);
  return h;
}

// Reads exactly `bytes` of body after the header, checking the file size first.
std::vector<uint8_t> readBody(const std::filesystem::path& path, std::ifstream& in, const PnmHeader& h,
                              uint64_t bytes) {
  std::error_code ec;
  uint64_t fileSize = std::filesystem::file_size(path, ec);
  if (ec) fail("{}: cannot determine the file size: {}", name(path), ec.message());
  uint64_t available = fileSize > h.dataOffset ? fileSize - h.dataOffset : 0;
  if (available < bytes)
    fail("{}: truncated pixel data ({}x{}, expected {} bytes, found {})", name(path), h.width, h.height,
         bytes, available);
  std::vector<uint8_t> body(bytes);
  in.read(reinterpret_cast<char*>(body.data()), std::streamsize(bytes));
  if (uint64_t(in.gcount()) != bytes)
    fail("{}: truncated pixel data (read {} of {} bytes)", name(path), in.gcount(), bytes);
  return body;
}

HeightField readPgm(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open file", name(path));
  PnmHeader h = readPnmHeader(path, in, '5');
  uint64_t n = h.width * h.height;
  std::vector<uint8_t> body = readBody(path, in, h, n * uint64_t(h.bytesPerSample));
  HeightField f;
  f.width = int(h.width);
  f.height = int(h.height);
  f.values.resize(n);
  const float inv = 1.0f / float(h.maxval);
  for (uint64_t i = 0; i < n; ++i) {
    uint32_t v = h.bytesPerSample == 1 ? body[i] : (uint32_t(body[2 * i]) << 8) | body[2 * i + 1];
    f.values[i] = std::min(float(v) * inv, 1.0f);  // samples above maxval are clamped
  }
  return f;
}

void checkDims(const std::filesystem::path& path, int w, int h) {
  if (w <= 0 || h <= 0) fail("{}: image is {}x{} (empty)", name(path), w, h);
  if (uint64_t(w) * uint64_t(h) > kMaxImagePixels)
    fail("{}: image is too large ({}x{} pixels, the limit is 2^28)", name(path), w, h);
}

}  // namespace

HeightField readHeightMap(const std::filesystem::path& path) {
  if (isTiffFile(path)) return readGeoTiff(path);
  switch (sniff(path)) {
    case Kind::Pgm:
      return readPgm(path);
    case Kind::Png: {
      int w = 0, h = 0, c = 0;
      std::vector<float> px = readPng(path, w, h, c);
      checkDims(path, w, h);
      if (c < 1 || px.size() < size_t(w) * size_t(h) * size_t(c)) fail("{}: bad PNG pixel data", name(path));
      HeightField f{w, h, {}};
      f.values.resize(size_t(w) * size_t(h));
      for (size_t i = 0; i < f.values.size(); ++i) f.values[i] = px[i * size_t(c)];
      return f;
    }
    case Kind::Exr: {
      ImageRGBA img = readExr(path);
      checkDims(path, img.width, img.height);
      HeightField f{img.width, img.height, {}};
      f.values.resize(size_t(img.width) * size_t(img.height));
      for (size_t i = 0; i < f.values.size(); ++i) {
        float v = img.pixels[i * 4];
        if (!std::isfinite(v))  // a height or a fog thickness: name neither
          fail("{}: non-finite value (NaN or infinity) at pixel ({}, {})", name(path), i % size_t(img.width),
               i / size_t(img.width));
        f.values[i] = v;
      }
      return f;
    }
    case Kind::Ppm:
      fail("{}: a colour PPM is not a height map (expected PGM P5, PNG or EXR)", name(path));
    default:
      // Any other raster GDAL reads: ESRI ASCII grids, ERDAS Imagine, SRTM .hgt, netCDF, ...
      if (isGdalRaster(path)) return readGeoTiff(path);
      fail("{}: not a PGM (P5), PNG, EXR, GeoTIFF or other GDAL raster height map", name(path));
  }
}

ColorImage readColorImage(const std::filesystem::path& path) {
  Kind kind = sniff(path);
  if (kind == Kind::Ppm) {
    std::ifstream in(path, std::ios::binary);
    if (!in) fail("{}: cannot open file", name(path));
    PnmHeader h = readPnmHeader(path, in, '6');
    uint64_t n = h.width * h.height * 3;
    std::vector<uint8_t> body = readBody(path, in, h, n * uint64_t(h.bytesPerSample));
    ColorImage img{int(h.width), int(h.height), {}};
    if (h.bytesPerSample == 1 && h.maxval == 255) {
      img.rgb = std::move(body);
    } else {
      img.rgb.resize(n);
      for (uint64_t i = 0; i < n; ++i) {
        uint32_t v = h.bytesPerSample == 1 ? body[i] : (uint32_t(body[2 * i]) << 8) | body[2 * i + 1];
        v = std::min<uint32_t>(v, uint32_t(h.maxval));
        img.rgb[i] = uint8_t((uint64_t(v) * 255 + h.maxval / 2) / h.maxval);
      }
    }
    return img;
  }
  if (kind == Kind::Png) {
    int w = 0, h = 0, c = 0;
    std::vector<float> px = readPng(path, w, h, c);
    checkDims(path, w, h);
    if (c < 1 || px.size() < size_t(w) * size_t(h) * size_t(c)) fail("{}: bad PNG pixel data", name(path));
    ColorImage img{w, h, {}};
    img.rgb.resize(size_t(w) * size_t(h) * 3);
    for (size_t i = 0; i < size_t(w) * size_t(h); ++i)
      for (int k = 0; k < 3; ++k) {
        float v = px[i * size_t(c) + size_t(c >= 3 ? k : 0)];
        img.rgb[i * 3 + size_t(k)] = uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f));
      }
    return img;
  }
  if (kind == Kind::Pgm) fail("{}: a grey PGM is not a colour texture (expected PPM P6 or PNG)", name(path));
  fail("{}: not a PPM (P6) or PNG colour image", name(path));
}

// ---------------------------------------------------------------------------------------------------
// Procedural terrain: gradient noise on an integer lattice hashed with the seed.

namespace {

uint32_t hash3(uint32_t x, uint32_t y, uint32_t seed) {
  uint32_t h = seed * 0x9E3779B9u;
  h ^= x * 0x85EBCA6Bu;
  h = (h << 13) | (h >> 19);
  h ^= y * 0xC2B2AE35u;
  h ^= h >> 16;
  h *= 0x7FEB352Du;
  h ^= h >> 15;
  h *= 0x846CA68Bu;
  h ^= h >> 16;
  return h;
}

double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }

// 2D Perlin gradient noise in about [-1,1].
double perlin(double x, double y, uint32_t seed) {
  double fx = std::floor(x), fy = std::floor(y);
  int64_t ix = int64_t(fx), iy = int64_t(fy);
  double rx = x - fx, ry = y - fy;
  auto grad = [&](int64_t gx, int64_t gy, double dx, double dy) {
    uint32_t h = hash3(uint32_t(gx), uint32_t(gy), seed) & 7u;
    static constexpr double g[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1},
                                       {0.70710678118654752, 0.70710678118654752},
                                       {-0.70710678118654752, 0.70710678118654752},
                                       {0.70710678118654752, -0.70710678118654752},
                                       {-0.70710678118654752, -0.70710678118654752}};
    return g[h][0] * dx + g[h][1] * dy;
  };
  double n00 = grad(ix, iy, rx, ry), n10 = grad(ix + 1, iy, rx - 1, ry);
  double n01 = grad(ix, iy + 1, rx, ry - 1), n11 = grad(ix + 1, iy + 1, rx - 1, ry - 1);
  double u = fade(rx), v = fade(ry);
  return 1.4142135623730951 * ((1 - v) * ((1 - u) * n00 + u * n10) + v * ((1 - u) * n01 + u * n11));
}

double fbm(double x, double y, uint32_t seed, int octaves) {
  double sum = 0, amp = 1, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * perlin(x, y, seed + uint32_t(o) * 1013u);
    norm += amp;
    amp *= 0.5;
    x = x * 2.03 + 17.1;
    y = y * 2.03 - 9.7;
  }
  return sum / norm;
}

// Ridged multifractal: sharp crests (1 - |n|)^2, each octave weighted by the previous one.
double ridged(double x, double y, uint32_t seed, int octaves) {
  double sum = 0, amp = 0.5, weight = 1, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    double n = 1.0 - std::abs(perlin(x, y, seed + 7777u + uint32_t(o) * 131u));
    n *= n;
    n *= weight;
    weight = std::clamp(n * 2.0, 0.0, 1.0);
    sum += n * amp;
    norm += amp;
    amp *= 0.5;
    x = x * 2.01 + 3.3;
    y = y * 2.01 + 5.9;
  }
  return sum / norm;
}

double smoothstep(double a, double b, double x) {
  double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

void normalise(std::vector<float>& v) {
  auto [mn, mx] = std::minmax_element(v.begin(), v.end());
  float lo = *mn, hi = *mx;
  float span = hi - lo;
  for (float& x : v) x = span > 0 ? std::clamp((x - lo) / span, 0.0f, 1.0f) : 0.0f;
}

}  // namespace

HeightField proceduralTerrain(uint32_t seed, int size) {
  if (size < 2 || uint64_t(size) * uint64_t(size) > kMaxImagePixels)
    fail("procedural terrain: size {} out of range (2..16384)", size);
  HeightField f{size, size, {}};
  f.values.resize(size_t(size) * size_t(size));
  const double scale = 4.0 / double(size - 1);  // about 4 large features across the map
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      double px = x * scale, py = y * scale;
      // domain warp: bends ridges and valleys
      double wx = px + 0.6 * fbm(px + 5.2, py + 1.3, seed ^ 0xA511u, 4);
      double wy = py + 0.6 * fbm(px - 3.7, py + 8.1, seed ^ 0x3C6Eu, 4);
      double base = 0.5 + 0.5 * fbm(wx * 0.5, wy * 0.5, seed, 6);    // rolling hills, [0,1]
      double mount = ridged(wx * 0.8, wy * 0.8, seed, 6);             // crests, [0,1]
      double mask = smoothstep(0.35, 0.75, base);                     // mountains on high ground
      double h = 0.55 * base + 0.45 * mask * mount + 0.03 * fbm(px * 8, py * 8, seed + 99u, 3);
      f.values[size_t(y) * size_t(size) + size_t(x)] = float(h);
    }
  normalise(f.values);
  // flatten the valley floors (eroded look): h^1.6 keeps crests, widens low ground
  for (float& v : f.values) v = float(std::pow(double(v), 1.6));
  return f;
}

HeightField proceduralIsland(uint32_t seed, int size) {
  if (size < 2 || uint64_t(size) * uint64_t(size) > kMaxImagePixels)
    fail("procedural island: size {} out of range (2..16384)", size);
  HeightField f{size, size, {}};
  f.values.resize(size_t(size) * size_t(size));
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const double u = 2.0 * x / (size - 1) - 1.0, v = 2.0 * y / (size - 1) - 1.0;  // [-1, 1]^2
      // A ragged coast: the radius warped by low-frequency noise; the island spans ~0.7 of the map.
      const double wu = u + 0.18 * fbm(1.6 * u + 3.1, 1.6 * v - 1.7, seed ^ 0x51A7u, 4);
      const double wv = v + 0.18 * fbm(1.6 * u - 6.3, 1.6 * v + 2.9, seed ^ 0x2E91u, 4);
      const double r = std::sqrt(wu * wu + wv * wv) / 0.72;
      // A shield volcano: concave flanks, a summit caldera, the sea floor beyond the coast.
      double h = r < 1.0 ? std::pow(1.0 - r, 1.5) : -0.04 * std::min(r - 1.0, 1.0);
      h -= 0.10 * std::exp(-(r / 0.09) * (r / 0.09));
      // Gullies down the flanks (ridged noise stretched along the radius) and fine roughness.
      const double angle = std::atan2(wv, wu);
      const double gully = ridged(3.0 * std::cos(angle) + 7.0, 3.0 * std::sin(angle) + 2.0 * r, seed, 5);
      if (h > 0.0) h *= 0.82 + 0.18 * gully;
      h += 0.012 * fbm(12.0 * u, 12.0 * v, seed + 77u, 3);
      f.values[size_t(y) * size_t(size) + size_t(x)] = float(h);
    }
  normalise(f.values);
  return f;
}

HeightField proceduralFogMap(const HeightField& terrain, uint32_t seed, int size) {
  if (size < 2 || uint64_t(size) * uint64_t(size) > kMaxImagePixels)
    fail("procedural fog map: size {} out of range (2..16384)", size);
  if (terrain.width < 2 || terrain.height < 2 ||
      terrain.values.size() != size_t(terrain.width) * size_t(terrain.height))
    fail("procedural fog map: the terrain is empty");
  // terrain at the fog resolution
  std::vector<double> t(size_t(size) * size_t(size));
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      t[size_t(y) * size + x] = terrain.sample(double(x) / (size - 1) * (terrain.width - 1),
                                               double(y) / (size - 1) * (terrain.height - 1));
  // separable box blur, 3 passes (~Gaussian), radius ~1.5% of the map: fog surfaces are smooth
  int r = std::max(1, size / 64);
  std::vector<double> tmp(t.size());
  for (int pass = 0; pass < 3; ++pass) {
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        double s = 0;
        for (int k = -r; k <= r; ++k) s += t[size_t(y) * size + std::clamp(x + k, 0, size - 1)];
        tmp[size_t(y) * size + x] = s / (2 * r + 1);
      }
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        double s = 0;
        for (int k = -r; k <= r; ++k) s += tmp[size_t(std::clamp(y + k, 0, size - 1)) * size + x];
        t[size_t(y) * size + x] = s / (2 * r + 1);
      }
  }
  // the fog's top level: a fixed quantile-like fraction of the terrain's range
  double lo = *std::min_element(t.begin(), t.end()), hi = *std::max_element(t.begin(), t.end());
  double level = lo + 0.35 * (hi - lo);
  HeightField f{size, size, {}};
  f.values.resize(t.size());
  const double ns = 3.0 / double(size - 1);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      double h = t[size_t(y) * size + x];
      double depth = smoothstep(0.0, 1.0, (level - h) / std::max(level - lo, 1e-12));  // 0 above level
      double mod = 0.75 + 0.25 * fbm(x * ns, y * ns, seed ^ 0xF06u, 4);
      f.values[size_t(y) * size + x] = float(std::clamp(depth * mod, 0.0, 1.0));
    }
  return f;
}

}  // namespace nebel
