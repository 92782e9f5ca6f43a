// PVM reading (v1/v2/v3, 8/16-bit, comments, scales, DDS), bad input, the storm data, and the import
// to an OpenVDB fog volume (values, transform, atomic write).
#include "core/error.h"
#include "volume/pvm.h"
#include "volume/vdb_volume.h"
#include "volume/vdb_write.h"

#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace nebel {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<uint8_t>;

void append(Bytes& b, const std::string& s) { b.insert(b.end(), s.begin(), s.end()); }

struct PvmSpec {
  int version = 1;
  int w = 3, h = 2, d = 2, comp = 1;
  std::string scales = "1 1 1";
  std::string comments;  // inserted after the magic line, e.g. "# hi\n"
  std::vector<std::string> strings = {"desc", "", "param", "comment"};
};

std::vector<uint16_t> pattern(size_t n, int comp) {
  std::vector<uint16_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = comp == 1 ? uint16_t((i * 37 + 5) % 256) : uint16_t((i * 7919 + 3) % 65536);
  v[1] = 0;  // at least one zero
  v[2] = comp == 1 ? 255 : 65535;  // and the maximum
  return v;
}

Bytes makePvm(const PvmSpec& s, const std::vector<uint16_t>& values) {
  Bytes b;
  append(b, s.version == 1 ? "PVM\n" : s.version == 2 ? "PVM2\n" : "PVM3\n");
  append(b, s.comments);
  append(b, std::to_string(s.w) + " " + std::to_string(s.h) + " " + std::to_string(s.d) + "\n");
  if (s.version >= 2) append(b, s.scales + "\n");
  append(b, std::to_string(s.comp) + "\n");
  for (uint16_t v : values) {
    if (s.comp == 2) b.push_back(uint8_t(v >> 8));
    b.push_back(uint8_t(v & 255));
  }
  if (s.version == 3)
    for (const auto& str : s.strings) {
      append(b, str);
      b.push_back(0);
    }
  return b;
}

// A DDS encoder after libMini's DDS_encode (with fixed 8-bit runs): de-interleave with `skip`, predict
// with the previous byte and (strip > 1) the row above, write runs of up to 127 values.
Bytes ddsEncode(const Bytes& data, unsigned skip, unsigned strip) {
  Bytes d(data.size());
  size_t p = 0;
  for (size_t i = 0; i < skip; ++i)
    for (size_t j = i; j < data.size(); j += skip) d[p++] = data[j];
  Bytes out;
  uint64_t acc = 0;
  int nbits = 0;
  auto put = [&](uint32_t value, int bits) {
    for (int b = bits - 1; b >= 0; --b) {
      acc = (acc << 1) | ((value >> b) & 1u);
      if (++nbits == 8) {
        out.push_back(uint8_t(acc));
        acc = 0;
        nbits = 0;
      }
    }
  };
  put(skip - 1, 2);
  put(strip - 1, 16);
  int pre = 0;
  for (size_t start = 0; start < d.size(); start += 127) {
    const size_t n = std::min<size_t>(127, d.size() - start);
    put(uint32_t(n), 7);
    put(7, 3);  // width 8
    for (size_t i = start; i < start + n; ++i) {
      int act;
      if (strip == 1 || i <= strip) act = d[i] - pre;
      else act = d[i] - pre - d[i - strip] + d[i - strip - 1];
      pre = d[i];
      while (act < -128) act += 256;
      while (act > 127) act -= 256;
      put(uint32_t(act + 128), 8);
    }
  }
  put(0, 7);
  while (nbits != 0) put(0, 1);
  return out;
}

class PvmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    openvdb::initialize();
    dir_ = fs::temp_directory_path() /
           ("nebel_test_pvm_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path write(const std::string& name, const Bytes& bytes) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    return p;
  }
  fs::path write(const std::string& name, const std::string& text) { return write(name, Bytes(text.begin(), text.end())); }
  // The UserError message of reading `p` (fails the test if there is none).
  std::string errorOf(const fs::path& p) {
    try {
      readPvm(p);
    } catch (const UserError& e) {
      return e.what();
    }
    ADD_FAILURE() << "no UserError for " << p;
    return "";
  }
  void expectBad(const std::string& label, const Bytes& bytes, const std::string& needle) {
    const fs::path p = write(label + ".pvm", bytes);
    const std::string msg = errorOf(p);
    EXPECT_NE(msg.find(p.string()), std::string::npos) << label << ": " << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << label << ": " << msg;
  }
  void expectBad(const std::string& label, const std::string& text, const std::string& needle) {
    expectBad(label, Bytes(text.begin(), text.end()), needle);
  }
  fs::path dir_;
};

TEST_F(PvmTest, Version1EightBit) {
  PvmSpec s;
  const auto values = pattern(12, 1);
  const DenseVolume v = readPvm(write("a.pvm", makePvm(s, values)));
  EXPECT_EQ(v.version, 1);
  EXPECT_EQ(v.dims, glm::ivec3(3, 2, 2));
  EXPECT_EQ(v.bytesPerVoxel, 1);
  EXPECT_EQ(v.scale, glm::dvec3(1.0));
  EXPECT_FALSE(v.ddsCompressed);
  EXPECT_EQ(v.raw, values);
  // x fastest
  EXPECT_FLOAT_EQ(v.value(1, 1, 1), float(values[1 + 3 * (1 + 2 * 1)] / 255.0));
  EXPECT_FLOAT_EQ(v.value(2, 0, 0), 1.0f);
}

TEST_F(PvmTest, Version1CommentsAndCrlf) {
  PvmSpec s;
  s.comments = "# a comment\n#another\n";
  const auto values = pattern(12, 1);
  EXPECT_EQ(readPvm(write("a.pvm", makePvm(s, values))).raw, values);
}

TEST_F(PvmTest, Version2SixteenBitBigEndianWithScales) {
  PvmSpec s;
  s.version = 2;
  s.comp = 2;
  s.w = 4;
  s.h = 3;
  s.d = 2;
  s.scales = "0.5 2 1.25";
  s.comments = "# comment\n";
  const auto values = pattern(24, 2);
  const DenseVolume v = readPvm(write("b.pvm", makePvm(s, values)));
  EXPECT_EQ(v.version, 2);
  EXPECT_EQ(v.bytesPerVoxel, 2);
  EXPECT_EQ(v.dims, glm::ivec3(4, 3, 2));
  EXPECT_EQ(v.scale, glm::dvec3(0.5, 2.0, 1.25));
  EXPECT_EQ(v.raw, values);
  EXPECT_FLOAT_EQ(v.value(2, 0, 0), 1.0f);
  EXPECT_NEAR(v.value(3, 0, 0), values[3] / 65535.0, 1e-7);
}

TEST_F(PvmTest, Version3Strings) {
  PvmSpec s;
  s.version = 3;
  s.scales = "1 1 3";
  const auto values = pattern(12, 1);
  const DenseVolume v = readPvm(write("c.pvm", makePvm(s, values)));
  EXPECT_EQ(v.version, 3);
  EXPECT_EQ(v.raw, values);
  EXPECT_EQ(v.description, "desc");
  EXPECT_EQ(v.courtesy, "");
  EXPECT_EQ(v.parameter, "param");
  EXPECT_EQ(v.comment, "comment");
  EXPECT_EQ(v.scale.z, 3.0);
}

TEST_F(PvmTest, DdsCompressedV3dAndV3e) {
  for (int comp : {1, 2}) {
    PvmSpec s;
    s.version = 3;
    s.comp = comp;
    s.w = 17;
    s.h = 9;
    s.d = 5;
    const auto values = pattern(size_t(17 * 9 * 5), comp);
    const Bytes plain = makePvm(s, values);
    for (const char* magic : {"DDS v3d\n", "DDS v3e\n"}) {
      for (unsigned strip : {1u, 17u}) {
        Bytes file;
        append(file, magic);
        const Bytes enc = ddsEncode(plain, unsigned(comp), strip);
        file.insert(file.end(), enc.begin(), enc.end());
        const DenseVolume v = readPvm(write("d.pvm", file));
        EXPECT_TRUE(v.ddsCompressed);
        EXPECT_EQ(v.raw, values) << magic << " comp " << comp << " strip " << strip;
        EXPECT_EQ(v.description, "desc");
      }
    }
  }
}

TEST_F(PvmTest, DdsDecodeSmallWidths) {
  // Hand-made stream: skip 1, strip 1, a run of 3 zero-width values (delta 0) then a run of 2 values
  // of width 2 (code 1): v - 2 with v = 3, 0 -> +1, -2. Bytes: 0, 0, 0, 1, 255.
  std::vector<uint8_t> bits;
  auto put = [&](uint32_t v, int n) {
    for (int b = n - 1; b >= 0; --b) bits.push_back(uint8_t((v >> b) & 1));
  };
  put(0, 2);
  put(0, 16);
  put(3, 7);
  put(0, 3);
  put(2, 7);
  put(1, 3);
  put(3, 2);
  put(0, 2);
  put(0, 7);
  Bytes chunk((bits.size() + 7) / 8, 0);
  for (size_t i = 0; i < bits.size(); ++i) chunk[i / 8] |= uint8_t(bits[i] << (7 - i % 8));
  EXPECT_EQ(decodeDds(chunk, 0, "x"), (Bytes{0, 0, 0, 1, 255}));
}

TEST_F(PvmTest, BadInputNamesTheFile) {
  const auto v12 = pattern(12, 1);
  PvmSpec s;
  Bytes good = makePvm(s, v12);
  expectBad("empty", std::string(), "not a PVM file");
  expectBad("garbage", std::string("P5\n3 2\n255\n"), "not a PVM file");
  expectBad("nodims", std::string("PVM\n"), "dimensions");
  expectBad("baddims", std::string("PVM\n3 x 2\n1\n"), "expected 'W H D'");
  expectBad("twodims", std::string("PVM\n3 2\n1\n"), "expected 'W H D'");
  expectBad("zero", std::string("PVM\n3 0 2\n1\n"), "at least 1");
  expectBad("negative", std::string("PVM\n-3 2 2\n1\n"), "at least 1");
  expectBad("absurd", std::string("PVM\n100000 100000 100000\n1\n"), "more than 2^31 voxels");
  expectBad("justover", std::string("PVM\n65536 32769 1\n1\n"), "more than 2^31 voxels");
  expectBad("huge", std::string("PVM\n99999999999999999999 1 1\n1\n"), "expected 'W H D'");
  expectBad("nocomp", std::string("PVM\n3 2 2\n"), "components");
  expectBad("comp0", std::string("PVM\n3 2 2\n0\n"), "bad PVM components 0");
  expectBad("comp3", std::string("PVM\n3 2 2\n3\n"), "RGB");
  expectBad("comp4", std::string("PVM\n3 2 2\n4\n"), "RGBA");
  expectBad("comp5", std::string("PVM\n3 2 2\n5\n"), "bad PVM components 5");
  expectBad("short", Bytes(good.begin(), good.end() - 1), "cut short");
  expectBad("nodata", std::string("PVM\n3 2 2\n1\n"), "cut short");
  Bytes longer = good;
  longer.push_back(7);
  expectBad("trailing", longer, "unexpected bytes");
  expectBad("v2noscale", std::string("PVM2\n3 2 2\n1\n"), "voxel scales");
  expectBad("v2zeroscale", std::string("PVM2\n3 2 2\n1 0 1\n1\n"), "> 0");
  expectBad("v2negscale", std::string("PVM2\n3 2 2\n1 -1 1\n1\n"), "> 0");
  expectBad("v2nanscale", std::string("PVM2\n3 2 2\nnan 1 1\n1\n"), "voxel scale");
  PvmSpec s3;
  s3.version = 3;
  Bytes v3 = makePvm(s3, v12);
  expectBad("v3nostrings", Bytes(v3.begin(), v3.end() - 9), "not NUL-terminated");
  expectBad("unterminated", std::string("PVM\n3 2 2"), "not terminated");
  expectBad("ddsempty", std::string("DDS v3d\n") + std::string(16, '\0'), "corrupt DDS stream");
  const fs::path missing = dir_ / "missing.pvm";
  EXPECT_NE(errorOf(missing).find(missing.string()), std::string::npos);
  EXPECT_NE(errorOf(dir_).find("directory"), std::string::npos);
}

TEST_F(PvmTest, ImportWritesFogVolume) {
  PvmSpec s;
  s.version = 2;
  s.comp = 2;
  s.w = 4;
  s.h = 3;
  s.d = 2;
  s.scales = "0.5 2 1.25";
  const auto values = pattern(24, 2);
  const fs::path in = write("b.pvm", makePvm(s, values));
  const fs::path out = dir_ / "b.vdb";
  const PvmImportResult r = importPvmToVdb(in, out, "fog");
  size_t nonzero = 0;
  for (uint16_t v : values) nonzero += v != 0;
  EXPECT_EQ(r.activeVoxels, nonzero);
  EXPECT_FLOAT_EQ(r.maxValue, 1.0f);

  openvdb::io::File f(out.string());
  f.open(false);
  auto base = f.readGrid("fog");
  f.close();
  auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
  ASSERT_TRUE(grid);
  EXPECT_EQ(grid->getGridClass(), openvdb::GRID_FOG_VOLUME);
  EXPECT_EQ(grid->activeVoxelCount(), nonzero);
  const openvdb::Vec3d vs = grid->voxelSize();
  EXPECT_DOUBLE_EQ(vs.x(), 0.5);
  EXPECT_DOUBLE_EQ(vs.y(), 2.0);
  EXPECT_DOUBLE_EQ(vs.z(), 1.25);
  const openvdb::Vec3d w = grid->indexToWorld(openvdb::Coord(1, 2, 1));
  EXPECT_DOUBLE_EQ(w.x(), 0.5);
  EXPECT_DOUBLE_EQ(w.y(), 4.0);
  EXPECT_DOUBLE_EQ(w.z(), 1.25);
  auto acc = grid->getConstAccessor();
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) {
        const uint16_t raw = values[size_t(x + 4 * (y + 3 * z))];
        const openvdb::Coord c(x, y, z);
        EXPECT_EQ(acc.isValueOn(c), raw != 0);
        EXPECT_FLOAT_EQ(acc.getValue(c), float(raw) * float(1.0 / 65535.0));
      }
  // The rest of nebel reads it.
  const auto summary = describeVdbFile(out);
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0].name, "fog");
  VolumeDesc desc;
  desc.file = out;
  desc.grid = "fog";
  EXPECT_NO_THROW(loadVolumeMesh(desc));  // the non-uniform scale map is accepted
  // No temporary left behind.
  size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) files += e.is_regular_file();
  EXPECT_EQ(files, 2u);
}

TEST_F(PvmTest, ImportIsAtomic) {
  const fs::path bad = write("bad.pvm", std::string("PVM\n3 2 2\n1\nxx"));
  const fs::path out = dir_ / "out.vdb";
  EXPECT_THROW(importPvmToVdb(bad, out), UserError);
  EXPECT_FALSE(fs::exists(out));
  // An existing output survives a failed import.
  write("out.vdb", std::string("keep"));
  EXPECT_THROW(importPvmToVdb(bad, out), UserError);
  std::ifstream in(out);
  std::string text;
  in >> text;
  EXPECT_EQ(text, "keep");
  // Writing into a missing folder names the output.
  PvmSpec s;
  const fs::path good = write("good.pvm", makePvm(s, pattern(12, 1)));
  const fs::path nowhere = dir_ / "no" / "such" / "x.vdb";
  try {
    importPvmToVdb(good, nowhere);
    ADD_FAILURE() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find(nowhere.string()), std::string::npos) << e.what();
  }
  size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++entries;
  EXPECT_EQ(entries, 3u);  // bad.pvm, out.vdb, good.pvm: no temporaries
}

fs::path stormFile(int t) {
  char name[32];
  std::snprintf(name, sizeof name, "Storm.pvm-t%02d", t);
  return fs::path(NEBEL_SHARED_DATA) / "storm" / name;
}

TEST_F(PvmTest, StormT13ReachesFullScale) {
  const fs::path f = stormFile(13);
  if (!fs::exists(f)) GTEST_SKIP() << f << " absent";
  const DenseVolume v = readPvm(f);
  EXPECT_EQ(v.version, 1);
  EXPECT_EQ(v.dims, glm::ivec3(28, 28, 23));
  EXPECT_EQ(v.bytesPerVoxel, 1);
  uint16_t mx = 0;
  for (uint16_t r : v.raw) mx = std::max(mx, r);
  EXPECT_EQ(mx, 255);
  const PvmImportResult r = importPvmToVdb(f, dir_ / "t13.vdb");
  EXPECT_FLOAT_EQ(r.maxValue, 1.0f);
  EXPECT_GT(r.activeVoxels, 0u);
  const auto summary = describeVdbFile(dir_ / "t13.vdb");
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0].name, "density");
  EXPECT_DOUBLE_EQ(summary[0].maxValue, 1.0);
}

TEST_F(PvmTest, StormT01IsAllZeroAndGivesAnEmptyGrid) {
  const fs::path f = stormFile(1);
  if (!fs::exists(f)) GTEST_SKIP() << f << " absent";
  const PvmImportResult r = importPvmToVdb(f, dir_ / "t01.vdb");
  EXPECT_EQ(r.activeVoxels, 0u);
  EXPECT_EQ(r.maxValue, 0.0f);
  const auto summary = describeVdbFile(dir_ / "t01.vdb");
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_EQ(summary[0].activeVoxels, 0u);
}

TEST_F(PvmTest, AllStormStepsLoad) {
  if (!fs::exists(stormFile(1))) GTEST_SKIP() << "storm data absent";
  for (int t = 1; t <= 21; ++t) {
    if (!fs::exists(stormFile(t))) continue;
    const DenseVolume v = readPvm(stormFile(t));
    EXPECT_EQ(v.dims, glm::ivec3(28, 28, 23)) << t;
  }
}

}  // namespace
}  // namespace nebel
