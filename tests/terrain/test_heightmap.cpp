// Readers (PGM/PPM/PNG), their bad-input errors, procedural terrain and fog.
#include "core/error.h"
#include "core/image_io.h"
#include "terrain/heightmap.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

fs::path tempDir() {
  fs::path d = fs::temp_directory_path() / ("nebel_terrain_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

fs::path writeFile(const std::string& name, const std::string& bytes) {
  fs::path p = tempDir() / name;
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  return p;
}

template <typename F>
void expectUserError(const fs::path& p, F&& f, const std::string& word) {
  try {
    f(p);
    ADD_FAILURE() << "no error for " << p;
  } catch (const UserError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find(p.string()), std::string::npos) << m;
    EXPECT_NE(m.find(word), std::string::npos) << "expected '" << word << "' in: " << m;
  }
}

}  // namespace

TEST(HeightMap, Pgm8BitWithComments) {
  std::string body = {char(0), char(51), char(102), char(153), char(204), char(255)};
  auto p = writeFile("a.pgm", "P5\n# a comment\n3 # width\n2\n255\n" + body);
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 3);
  ASSERT_EQ(f.height, 2);
  EXPECT_FLOAT_EQ(f.at(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(f.at(1, 0), 0.2f);
  EXPECT_FLOAT_EQ(f.at(2, 1), 1.0f);
  EXPECT_FLOAT_EQ(f.at(0, 1), 0.6f);
}

TEST(HeightMap, Pgm16BitBigEndian) {
  // 0x0102 = 258, 0xFF00 = 65280, maxval 65535
  std::string body = {char(0x01), char(0x02), char(0xFF), char(0x00)};
  auto p = writeFile("b.pgm", "P5 2 1 65535\n" + body);
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 2);
  EXPECT_FLOAT_EQ(f.at(0, 0), 258.0f / 65535.0f);
  EXPECT_FLOAT_EQ(f.at(1, 0), 65280.0f / 65535.0f);
  // maxval 1000: two bytes per sample, normalised by maxval
  std::string b2 = {char(0x01), char(0xF4)};  // 500
  HeightField g = readHeightMap(writeFile("c.pgm", "P5\n1 1\n1000\n" + b2));
  EXPECT_FLOAT_EQ(g.at(0, 0), 0.5f);
}

TEST(HeightMap, PngGrey) {
  fs::path p = tempDir() / "g.png";
  writePng8(p, 2, 2, {0, 255, 128, 64}, 1);
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 2);
  ASSERT_EQ(f.height, 2);
  EXPECT_NEAR(f.at(1, 0), 1.0f, 1e-6);
  EXPECT_NEAR(f.at(0, 1), 128.0f / 255.0f, 1e-6);
  ColorImage c = readColorImage(p);
  ASSERT_EQ(c.w, 2);
  EXPECT_EQ(c.rgb[3 * 2 + 0], 128);
  EXPECT_EQ(c.rgb[3 * 2 + 2], 128);
}

TEST(HeightMap, ExrValuesAsIs) {
  fs::path p = tempDir() / "h.exr";
  ImageRGBA img;
  img.width = 2;
  img.height = 1;
  img.pixels = {-3.5f, 0, 0, 1, 1234.25f, 0, 0, 1};
  writeExr(p, img);
  HeightField f = readHeightMap(p);
  ASSERT_EQ(f.width, 2);
  EXPECT_FLOAT_EQ(f.at(0, 0), -3.5f);
  EXPECT_FLOAT_EQ(f.at(1, 0), 1234.25f);
}

TEST(HeightMap, PpmColour) {
  std::string body = {char(255), char(0), char(10), char(1), char(2), char(3)};
  auto p = writeFile("t.ppm", "P6\n#c\n2 1\n255\n" + body);
  ColorImage c = readColorImage(p);
  ASSERT_EQ(c.w, 2);
  ASSERT_EQ(c.h, 1);
  ASSERT_EQ(c.rgb.size(), 6u);
  EXPECT_EQ(c.rgb[0], 255);
  EXPECT_EQ(c.rgb[2], 10);
  EXPECT_EQ(c.rgb[5], 3);
  // 16-bit PPM scaled to 8 bits
  std::string b16 = {char(0xFF), char(0xFF), char(0x80), char(0x00), char(0), char(0)};
  ColorImage d = readColorImage(writeFile("t16.ppm", "P6 1 1 65535\n" + b16));
  EXPECT_EQ(d.rgb[0], 255);
  EXPECT_EQ(d.rgb[1], 128);
  EXPECT_EQ(d.rgb[2], 0);
}

TEST(HeightMap, BadInputsAreUserErrors) {
  auto rh = [](const fs::path& p) { readHeightMap(p); };
  auto rc = [](const fs::path& p) { readColorImage(p); };
  expectUserError(writeFile("zero.pgm", "P5\n0 0\n255\n"), rh, "empty");
  expectUserError(writeFile("zero2.pgm", "P5\n5 0\n255\n"), rh, "empty");
  expectUserError(writeFile("huge.pgm", "P5\n3333333333 3333333333\n255\n"), rh, "too large");
  expectUserError(writeFile("huge2.pgm", "P5 100000 100000 255\nxx"), rh, "too large");
  expectUserError(writeFile("huge.ppm", "P6 70000 70000 255\n"), rc, "too large");
  expectUserError(writeFile("trunc.pgm", "P5\n4 4\n255\nabc"), rh, "truncated");
  expectUserError(writeFile("trunc16.pgm", "P5\n2 2\n65535\n1234567"), rh, "truncated");
  expectUserError(writeFile("trunc.ppm", "P6\n2 2\n255\n12345678901"), rc, "truncated");
  expectUserError(writeFile("header.pgm", "P5\n4 4\n"), rh, "truncated");
  expectUserError(writeFile("max0.pgm", "P5\n1 1\n0\n\x01"), rh, "maxval");
  expectUserError(writeFile("max70k.pgm", "P5\n1 1\n70000\n\x01\x02"), rh, "maxval");
  expectUserError(writeFile("text.pgm", "hello world, not an image"), rh, "not a");
  expectUserError(writeFile("p2.pgm", "P2\n1 1\n255\n7\n"), rh, "not a");
  expectUserError(writeFile("empty.pgm", ""), rh, "empty");
  expectUserError(writeFile("bad.pgm", "P5\nx 1\n255\n"), rh, "width");
  expectUserError(writeFile("grey.ppm", "P5\n1 1\n255\n\x01"), rc, "not a colour");
  expectUserError(writeFile("rgb.pgm", "P6\n1 1\n255\n\x01\x02\x03"), rh, "not a height map");
  expectUserError(tempDir() / "missing.pgm", rh, "cannot open");
}

TEST(HeightMap, YukonLoads) {
  fs::path dir = fs::path(NEBEL_SHARED_DATA) / "yukon";
  if (!fs::exists(dir / "Yukon.map.pgm")) GTEST_SKIP() << "no " << dir;
  HeightField m = readHeightMap(dir / "Yukon.map.pgm");
  EXPECT_EQ(m.width, 689);
  EXPECT_EQ(m.height, 689);
  HeightField f = readHeightMap(dir / "Yukon.fogmap.pgm");
  EXPECT_EQ(f.width, 257);
  ColorImage t = readColorImage(dir / "Yukon.texmap.ppm");
  EXPECT_GT(t.w, 0);
  EXPECT_EQ(t.rgb.size(), size_t(t.w) * size_t(t.h) * 3);
}

TEST(Procedural, TerrainDeterministicAndInRange) {
  HeightField a = proceduralTerrain(7, 129), b = proceduralTerrain(7, 129), c = proceduralTerrain(8, 129);
  ASSERT_EQ(a.values.size(), 129u * 129u);
  EXPECT_EQ(a.values, b.values);
  EXPECT_NE(a.values, c.values);
  float mn = 1, mx = 0;
  for (float v : a.values) {
    mn = std::min(mn, v);
    mx = std::max(mx, v);
  }
  EXPECT_EQ(mn, 0.0f);
  EXPECT_EQ(mx, 1.0f);
  // a landscape, not white noise: neighbouring samples are close
  double maxStep = 0, sumStep = 0;
  for (int y = 0; y < 129; ++y)
    for (int x = 1; x < 129; ++x) {
      double d = std::abs(a.at(x, y) - a.at(x - 1, y));
      maxStep = std::max(maxStep, d);
      sumStep += d;
    }
  EXPECT_LT(maxStep, 0.25);
  EXPECT_LT(sumStep / (129.0 * 128.0), 0.03);
}

// terrain.procedural.shape "island": land in the middle, sea floor (the lowest values) at the map's
// edges, a summit caldera (the highest point not at the centre, a dip there), smooth like the hills.
TEST(Procedural, IslandHasACoastAndACaldera) {
  HeightField a = proceduralIsland(7, 257), b = proceduralIsland(7, 257), c = proceduralIsland(8, 257);
  EXPECT_EQ(a.values, b.values);
  EXPECT_NE(a.values, c.values);
  const auto [mn, mx] = std::minmax_element(a.values.begin(), a.values.end());
  EXPECT_EQ(*mn, 0.0f);
  EXPECT_EQ(*mx, 1.0f);
  for (int k = 0; k < 256; k += 16) {
    EXPECT_LT(a.at(k, 0), 0.04f) << "sea at the edge";
    EXPECT_LT(a.at(0, k), 0.04f) << "sea at the edge";
  }
  size_t land = 0;
  for (float v : a.values) land += v > 0.06f;
  EXPECT_GT(land, a.values.size() / 5) << "an island, not an atoll";
  EXPECT_LT(land, a.values.size() * 3 / 4) << "the sea around it";
  const size_t top = size_t(mx - a.values.begin());
  EXPECT_GT(a.values[top], a.at(128, 128) + 0.02f) << "a caldera at the summit";
  double maxStep = 0;
  for (int y = 0; y < 257; ++y)
    for (int x = 1; x < 257; ++x) maxStep = std::max(maxStep, double(std::abs(a.at(x, y) - a.at(x - 1, y))));
  EXPECT_LT(maxStep, 0.25);
}

TEST(Procedural, FogPoolsInValleys) {
  HeightField t = proceduralTerrain(3, 257);
  HeightField f = proceduralFogMap(t, 3, 129), g = proceduralFogMap(t, 3, 129);
  EXPECT_EQ(f.values, g.values);
  ASSERT_EQ(f.width, 129);
  // highest terrain point: no fog; lowest: fog
  int hi = 0, lo = 0;
  for (size_t i = 0; i < t.values.size(); ++i) {
    if (t.values[i] > t.values[size_t(hi)]) hi = int(i);
    if (t.values[i] < t.values[size_t(lo)]) lo = int(i);
  }
  auto fogAt = [&](int k) {
    double x = double(k % t.width) / (t.width - 1) * (f.width - 1);
    double y = double(k / t.width) / (t.height - 1) * (f.height - 1);
    return f.sample(x, y);
  };
  EXPECT_EQ(fogAt(hi), 0.0);
  EXPECT_GT(fogAt(lo), 0.2);
  double maxStep = 0, fogMax = 0;
  for (int y = 0; y < 129; ++y)
    for (int x = 0; x < 129; ++x) {
      fogMax = std::max(fogMax, double(f.at(x, y)));
      if (x) maxStep = std::max(maxStep, double(std::abs(f.at(x, y) - f.at(x - 1, y))));
    }
  EXPECT_LE(fogMax, 1.0);
  EXPECT_LT(maxStep, 0.2);
}
