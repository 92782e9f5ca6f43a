// Tests for core/image_io and core/tonemap: EXR/PNG round trips, error messages and atomic writes,
// sRGB and tone curves. PNG edge cases are built byte by byte (stored deflate) so no libpng is needed here.
#include "core/error.h"
#include "core/image_io.h"
#include "core/temp_files.h"
#include "core/tonemap.h"
#include "tests/common/png_bytes.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

namespace nebel {
namespace {

namespace fs = std::filesystem;

class ImageIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("nebel_image_io_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  size_t filesInDir() const {
    return size_t(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }

  fs::path dir_;
};

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Runs `f`, expects a UserError, and returns its message.
template <typename F>
std::string userErrorOf(F&& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected UserError";
  return {};
}

// ---- minimal PNG encoder for crafted test files ------------------------------------------------

using test::crc32;
using test::bigEndian32;

std::string chunk(const std::string& type, const std::string& data) {
  return bigEndian32(uint32_t(data.size())) + type + data + bigEndian32(crc32(type + data));
}

// zlib stream of stored (uncompressed) deflate blocks.
std::string zlibStored(const std::string& raw) {
  std::string out = "\x78\x01";
  size_t pos = 0;
  do {
    const size_t n = std::min<size_t>(raw.size() - pos, 65535);
    const bool last = pos + n == raw.size();
    out += char(last ? 1 : 0);
    out += char(n & 0xff);
    out += char(n >> 8);
    out += char(~n & 0xff);
    out += char((~n >> 8) & 0xff);
    out += raw.substr(pos, n);
    pos += n;
  } while (pos < raw.size());
  uint32_t a = 1, b = 0;
  for (unsigned char c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  return out + bigEndian32((b << 16) | a);
}

// `rows` are the unfiltered scanlines (filter byte 0 is prepended here).
std::string makePng(uint32_t w, uint32_t h, int bitDepth, int colorType, const std::vector<std::string>& rows,
                    const std::string& extraChunks = "") {
  std::string ihdr = bigEndian32(w) + bigEndian32(h) + char(bitDepth) + char(colorType) + '\0' + '\0' + '\0';
  std::string raw;
  for (const auto& row : rows) raw += '\0' + row;
  return "\x89PNG\r\n\x1a\n" + chunk("IHDR", ihdr) + extraChunks + chunk("IDAT", zlibStored(raw)) +
         chunk("IEND", "");
}

// ---- EXR --------------------------------------------------------------------------------------

TEST_F(ImageIoTest, ExrRoundTripIsBitExact) {
  ImageRGBA image;
  image.width = 5;
  image.height = 3;
  image.pixels.resize(5 * 3 * 4);
  const float specials[] = {0.0f, 1e-7f, 1e6f, 0.5f, -2.0f, 1.0f / 3.0f, 65504.0f, 1e-30f, 3.4e38f};
  for (size_t i = 0; i < image.pixels.size(); ++i)
    image.pixels[i] = specials[i % std::size(specials)] * (1.0f + float(i) * 1e-3f);
  image.at(4, 2)[3] = 0.25f;  // distinctive alpha in the last pixel, to catch row/order mix-ups
  image.at(0, 0)[0] = 1e-7f;
  image.at(1, 0)[1] = 1e6f;

  const fs::path path = dir_ / "round.exr";
  writeExr(path, image);
  EXPECT_EQ(filesInDir(), 1u) << "temp file left behind";
  const ImageRGBA back = readExr(path);
  ASSERT_EQ(back.width, 5);
  ASSERT_EQ(back.height, 3);
  ASSERT_EQ(back.pixels.size(), image.pixels.size());
  // float32 channels with lossless ZIP: every bit must survive.
  EXPECT_EQ(std::memcmp(back.pixels.data(), image.pixels.data(), image.pixels.size() * sizeof(float)), 0);
  EXPECT_EQ(back.at(4, 2)[3], 0.25f);
  EXPECT_EQ(back.at(0, 0)[0], 1e-7f);
  EXPECT_EQ(back.at(1, 0)[1], 1e6f);
}

TEST_F(ImageIoTest, ExrOverwritesExistingFile) {
  ImageRGBA image{2, 1, std::vector<float>(8, 1.0f)};
  const fs::path path = dir_ / "over.exr";
  writeExr(path, image);
  image.pixels.assign(8, 2.0f);
  writeExr(path, image);
  EXPECT_EQ(readExr(path).pixels[0], 2.0f);
}

TEST_F(ImageIoTest, ReadExrGarbageNamesFile) {
  const fs::path path = dir_ / "garbage.exr";
  writeBytes(path, "this is not an OpenEXR file at all, just text\n");
  const std::string msg = userErrorOf([&] { readExr(path); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
}

TEST_F(ImageIoTest, ReadExrMissingFileNamesFile) {
  const fs::path path = dir_ / "missing.exr";
  const std::string msg = userErrorOf([&] { readExr(path); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
}

TEST_F(ImageIoTest, ReadExrTruncatedNamesFile) {
  ImageRGBA image{64, 64, std::vector<float>(64 * 64 * 4)};
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = float(i % 977) * 0.37f;
  const fs::path path = dir_ / "trunc.exr";
  writeExr(path, image);
  const std::string bytes = readBytes(path);
  writeBytes(path, bytes.substr(0, bytes.size() / 2));
  const std::string msg = userErrorOf([&] { readExr(path); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
}

TEST(ImageIo, WriteExrToMissingFolderNamesPathAndLeavesNoTemp) {
  const fs::path path = "/nonexistent_dir/x.exr";
  ImageRGBA image{1, 1, {1, 2, 3, 4}};
  const std::string msg = userErrorOf([&] { writeExr(path, image); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(path.string() + ".tmp-" + std::to_string(::getpid())));
}

// The temp file is created fine but the rename fails (target is a folder): the temp must be removed.
TEST_F(ImageIoTest, FailedRenameRemovesTempFile) {
  const fs::path target = dir_ / "is_a_folder.exr";
  fs::create_directory(target);
  fs::create_directory(target / "keep");  // non-empty, so rename cannot replace it
  ImageRGBA image{1, 1, {1, 2, 3, 4}};
  const std::string msg = userErrorOf([&] { writeExr(target, image); });
  EXPECT_NE(msg.find(target.string()), std::string::npos) << msg;
  EXPECT_EQ(filesInDir(), 1u) << "temp file left behind";

  const fs::path pngTarget = dir_ / "is_a_folder.png";
  fs::create_directory(pngTarget);
  fs::create_directory(pngTarget / "keep");
  const std::string pngMsg = userErrorOf([&] { writePng8(pngTarget, 1, 1, {1, 2, 3}, 3); });
  EXPECT_NE(pngMsg.find(pngTarget.string()), std::string::npos) << pngMsg;
  EXPECT_EQ(filesInDir(), 2u) << "temp file left behind";
}

// A single-channel EXR (R alone: a height or fog map, as docs/scene-format.md allows) reads as grey:
// G and B equal to R, A 1. Any other missing colour channel stays an error naming the file.
TEST_F(ImageIoTest, SingleChannelExrReadsAsGrey) {
  auto writeChannels = [&](const fs::path& path, std::initializer_list<const char*> names) {
    const int w = 3, h = 2;
    std::vector<float> values = {0.5f, 1.5f, 2.5f, -1.0f, 100.0f, 0.0f};
    Imf::Header header(w, h);
    for (const char* n : names) header.channels().insert(n, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer frame;
    for (const char* n : names)
      frame.insert(n, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(values.data()), sizeof(float), sizeof(float) * w));
    Imf::OutputFile file(path.c_str(), header);
    file.setFrameBuffer(frame);
    file.writePixels(h);
  };
  writeChannels(dir_ / "r.exr", {"R"});
  ImageRGBA img = readExr(dir_ / "r.exr");
  ASSERT_EQ(img.width, 3);
  EXPECT_EQ(img.at(1, 0)[0], 1.5f);
  EXPECT_EQ(img.at(1, 1)[0], 100.0f);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) {
      EXPECT_EQ(img.at(x, y)[1], img.at(x, y)[0]);
      EXPECT_EQ(img.at(x, y)[2], img.at(x, y)[0]);
      EXPECT_EQ(img.at(x, y)[3], 1.0f);
    }
  writeChannels(dir_ / "rg.exr", {"R", "G"});
  const std::string msg = userErrorOf([&] { readExr(dir_ / "rg.exr"); });
  EXPECT_NE(msg.find("rg.exr: EXR has no 'B' channel"), std::string::npos) << msg;
}

// SIGTERM or SIGINT while an image's temporary is complete but not yet renamed (the test hook raises it
// there): the process dies of that signal and leaves neither the temporary nor the image. Without the
// handler the temporary stays (the class of a 22 MB ".tmp-PID" left by a SIGTERM during an EXR write).
TEST_F(ImageIoTest, SignalDuringAWriteLeavesNoTemporary) {
  for (const char* sig : {"TERM", "INT"}) {
    for (const char* name : {"o.exr", "o.png"}) {
      SCOPED_TRACE(std::string(sig) + " " + name);
      const fs::path target = dir_ / name;
      pid_t child = ::fork();
      ASSERT_GE(child, 0);
      if (child == 0) {
        installTempFileCleanup();
        ::setenv("NEBEL_INJECT_SIGNAL_IN_WRITE", sig, 1);
        ImageRGBA image{64, 64, std::vector<float>(64 * 64 * 4, 0.5f)};
        if (target.extension() == ".exr") writeExr(target, image);
        else writePng8(target, 64, 64, std::vector<uint8_t>(64 * 64 * 3, 7), 3);
        ::_exit(0);  // not reached: the signal ends the child
      }
      int status = 0;
      ASSERT_EQ(::waitpid(child, &status, 0), child);
      ASSERT_TRUE(WIFSIGNALED(status)) << "exit status " << status;
      EXPECT_EQ(WTERMSIG(status), std::string(sig) == "TERM" ? SIGTERM : SIGINT);
      EXPECT_EQ(filesInDir(), 0u) << "a temporary or the image was left";
    }
  }
}

// ---- PNG --------------------------------------------------------------------------------------

TEST_F(ImageIoTest, Png8RoundTripRgbAndRgba) {
  for (int channels : {3, 4}) {
    const int w = 7, h = 5;
    std::vector<uint8_t> bytes(size_t(w) * h * channels);
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = uint8_t((i * 37 + 11) % 256);
    bytes[0] = 0;
    bytes[1] = 255;
    const fs::path path = dir_ / ("rt" + std::to_string(channels) + ".png");
    writePng8(path, w, h, bytes, channels);
    int rw = 0, rh = 0, rc = 0;
    const std::vector<float> values = readPng(path, rw, rh, rc);
    ASSERT_EQ(rw, w);
    ASSERT_EQ(rh, h);
    ASSERT_EQ(rc, channels);
    ASSERT_EQ(values.size(), bytes.size());
    // v = b/255 exactly representable to far better than 0.5/255, so rounding recovers every byte.
    for (size_t i = 0; i < bytes.size(); ++i) ASSERT_EQ(std::lround(values[i] * 255.0f), bytes[i]) << i;
  }
  EXPECT_EQ(filesInDir(), 2u) << "temp file left behind";
}

TEST_F(ImageIoTest, ReadPng16BitGreyAndPalette) {
  const fs::path grey = dir_ / "grey16.png";
  // 2x1 grey 16-bit: 0x0000, 0xffff... plus 0x8000 in a second row.
  writeBytes(grey, makePng(2, 2, 16, 0, {std::string("\x00\x00\xff\xff", 4), std::string("\x80\x00\x12\x34", 4)}));
  int w = 0, h = 0, c = 0;
  std::vector<float> v = readPng(grey, w, h, c);
  ASSERT_EQ(w, 2);
  ASSERT_EQ(h, 2);
  ASSERT_EQ(c, 1);
  ASSERT_EQ(v.size(), 4u);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_EQ(v[1], 1.0f);
  // 1e-7 is a few float ulps at 0.5: the reader divides once, in float.
  EXPECT_NEAR(v[2], 32768.0 / 65535.0, 1e-7);
  EXPECT_NEAR(v[3], 0x1234 / 65535.0, 1e-7);

  const fs::path pal = dir_ / "palette.png";
  const std::string plte = chunk("PLTE", std::string("\x00\x00\x00\xff\x80\x00", 6));
  const std::string trns = chunk("tRNS", std::string("\xff\x40", 2));
  writeBytes(pal, makePng(2, 1, 8, 3, {std::string("\x01\x00", 2)}, plte + trns));
  v = readPng(pal, w, h, c);
  ASSERT_EQ(c, 4);  // palette with tRNS expands to RGBA
  ASSERT_EQ(v.size(), 8u);
  EXPECT_EQ(v[0], 1.0f);
  EXPECT_NEAR(v[1], 128.0 / 255.0, 1e-7);
  EXPECT_EQ(v[2], 0.0f);
  EXPECT_NEAR(v[3], 64.0 / 255.0, 1e-7);
  EXPECT_EQ(v[4], 0.0f);
  EXPECT_EQ(v[7], 1.0f);
}

TEST_F(ImageIoTest, ReadPngGarbageNamesFile) {
  const fs::path path = dir_ / "garbage.png";
  writeBytes(path, "GIF89a definitely not a png");
  int w, h, c;
  const std::string msg = userErrorOf([&] { readPng(path, w, h, c); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a PNG"), std::string::npos) << msg;
}

TEST_F(ImageIoTest, ReadPngTruncatedNamesFile) {
  std::vector<uint8_t> bytes(64 * 64 * 3);
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = uint8_t((i * 7919) >> 3);
  const fs::path path = dir_ / "trunc.png";
  writePng8(path, 64, 64, bytes, 3);
  const std::string full = readBytes(path);
  int w, h, c;
  for (size_t keep : {size_t(8), size_t(20), full.size() / 2, full.size() - 6}) {
    writeBytes(path, full.substr(0, keep));
    const std::string msg = userErrorOf([&] { readPng(path, w, h, c); });
    EXPECT_NE(msg.find(path.string()), std::string::npos) << keep << ": " << msg;
  }
}

TEST_F(ImageIoTest, ReadPngRejectsEmptyAndHugeImages) {
  int w, h, c;
  const fs::path empty = dir_ / "empty.png";
  writeBytes(empty, makePng(0, 0, 8, 2, {}));
  std::string msg = userErrorOf([&] { readPng(empty, w, h, c); });
  EXPECT_NE(msg.find(empty.string()), std::string::npos) << msg;

  // 20000 x 20000 = 4e8 pixels > 2^28: must be refused from the header, before any allocation.
  const fs::path huge = dir_ / "huge.png";
  writeBytes(huge, makePng(20000, 20000, 8, 0, {std::string(20000, '\0')}));
  msg = userErrorOf([&] { readPng(huge, w, h, c); });
  EXPECT_NE(msg.find(huge.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("image too large"), std::string::npos) << msg;
}

TEST(ImageIo, WritePngToMissingFolderNamesPath) {
  const fs::path path = "/nonexistent_dir/x.png";
  const std::string msg = userErrorOf([&] { writePng8(path, 1, 1, {1, 2, 3}, 3); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(path.string() + ".tmp-" + std::to_string(::getpid())));
}

// ---- writeImage ---------------------------------------------------------------------------------

TEST_F(ImageIoTest, WriteImageChoosesFormatByExtension) {
  ImageRGBA image{2, 1, {0.0f, 0.5f, 1.0f, 1.0f, 100.0f, -1.0f, 0.18f, 0.5f}};
  writeImage(dir_ / "a.EXR", image, DisplaySettings{});
  EXPECT_EQ(readExr(dir_ / "a.EXR").pixels, image.pixels);

  const DisplaySettings display{0.0f, Tonemap::None};
  writeImage(dir_ / "a.png", image, display);
  int w, h, c;
  const std::vector<float> v = readPng(dir_ / "a.png", w, h, c);
  ASSERT_EQ(c, 3);
  const std::vector<uint8_t> expected = toDisplayBytes(image, display);
  ASSERT_EQ(v.size(), expected.size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(std::lround(v[i] * 255.0f), expected[i]) << i;
  EXPECT_EQ(expected[0], 0);
  EXPECT_EQ(expected[2], 255);
  EXPECT_EQ(expected[3], 255);  // 100 clamps to white
  EXPECT_EQ(expected[4], 0);    // negative clamps to black
}

TEST_F(ImageIoTest, WriteImageUnknownExtension) {
  ImageRGBA image{1, 1, {0, 0, 0, 1}};
  const fs::path path = dir_ / "out.xyz";
  const std::string msg = userErrorOf([&] { writeImage(path, image, DisplaySettings{}); });
  EXPECT_NE(msg.find(path.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown image format '.xyz' (use .exr or .png)"), std::string::npos) << msg;
  EXPECT_EQ(filesInDir(), 0u);
}

// ---- tone mapping and sRGB ----------------------------------------------------------------------

TEST(Tonemap, SrgbKnownValues) {
  // The expected values are given to 10 digits; 1e-6 is ~8 float ulps near 1, well above the
  // rounding of a double-computed curve cast to float, well below any curve mistake.
  EXPECT_NEAR(linearToSrgb(0.5f), 0.7353569831, 1e-6);
  EXPECT_EQ(linearToSrgb(0.0f), 0.0f);
  EXPECT_NEAR(linearToSrgb(1.0f), 1.0, 1e-6);
  EXPECT_NEAR(linearToSrgb(0.0031308f), 0.0031308 * 12.92, 1e-6);
  // Just above the boundary the power piece is used; it meets the linear piece to ~5e-8 there, so
  // 1e-6 catches a wrong branch constant but not the standard's own tiny discontinuity.
  EXPECT_NEAR(linearToSrgb(0.0031309f), 12.92 * 0.0031309, 1e-6);
  EXPECT_NEAR(srgbToLinear(0.04045f), 0.0031308, 1e-6);
  EXPECT_NEAR(srgbToLinear(0.7353569831f), 0.5, 1e-6);
  EXPECT_EQ(linearToSrgb(-1.0f), 0.0f);
  EXPECT_EQ(linearToSrgb(2.0f), linearToSrgb(1.0f));
  EXPECT_EQ(linearToSrgb(std::numeric_limits<float>::quiet_NaN()), 0.0f);
}

TEST(Tonemap, SrgbRoundTrip) {
  // 1e-6 absolute: both directions are computed in double, so the only error is two float roundings
  // (<= 6e-8 each near 1) amplified by the curve slope (at most 12.92).
  for (int i = 0; i <= 10000; ++i) {
    const float v = float(i) / 10000.0f;
    ASSERT_NEAR(srgbToLinear(linearToSrgb(v)), v, 1e-6) << v;
    ASSERT_NEAR(linearToSrgb(srgbToLinear(v)), v, 1e-6) << v;
  }
}

TEST(Tonemap, AcesKnownValuesAndMonotonic) {
  const DisplaySettings aces{0.0f, Tonemap::Aces};
  EXPECT_EQ(tonemapColor(glm::vec3(0.0f), aces).r, 0.0f);
  // Narkowicz curve at 1: 2.54 / 3.16.
  EXPECT_NEAR(tonemapColor(glm::vec3(1.0f), aces).g, 2.54 / 3.16, 1e-6);
  float previous = 0.0f;
  for (int i = 0; i <= 100000; ++i) {
    const float x = float(i) * 1e-3f;  // 0 .. 100, well past where the curve saturates (~7.24)
    const float y = tonemapColor(glm::vec3(x), aces).r;
    ASSERT_GE(y, previous) << x;
    ASSERT_LE(y, 1.0f) << x;
    previous = y;
  }
  EXPECT_EQ(tonemapColor(glm::vec3(1e30f), aces).b, 1.0f);
  // One stop of exposure is exactly a doubling of the input.
  EXPECT_EQ(tonemapColor(glm::vec3(0.25f), {1.0f, Tonemap::Aces}).r, tonemapColor(glm::vec3(0.5f), aces).r);
}

TEST(Tonemap, ReinhardAndNone) {
  EXPECT_FLOAT_EQ(tonemapColor(glm::vec3(1.0f), {0.0f, Tonemap::Reinhard}).r, 0.5f);
  EXPECT_FLOAT_EQ(tonemapColor(glm::vec3(3.0f), {0.0f, Tonemap::Reinhard}).r, 0.75f);
  EXPECT_EQ(tonemapColor(glm::vec3(0.3f), {0.0f, Tonemap::None}).r, 0.3f);
  EXPECT_EQ(tonemapColor(glm::vec3(7.0f), {0.0f, Tonemap::None}).r, 1.0f);
  EXPECT_EQ(tonemapColor(glm::vec3(0.3f), {-1.0f, Tonemap::None}).r, 0.15f);
}

TEST(Tonemap, NonFiniteAndNegativeGiveFiniteBytes) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  ImageRGBA image{3, 1, {nan, inf, -inf, nan, -1.0f, 0.0f, 1.0f, 1.0f, inf, inf, inf, 1.0f}};
  for (Tonemap t : {Tonemap::Aces, Tonemap::Reinhard, Tonemap::None}) {
    for (float ev : {0.0f, 200.0f, -200.0f}) {
      const std::vector<uint8_t> bytes = toDisplayBytes(image, {ev, t});
      ASSERT_EQ(bytes.size(), 9u);
      EXPECT_EQ(bytes[0], 0) << "NaN must map to black";
      EXPECT_EQ(bytes[2], 0) << "-Inf must map to black";
      EXPECT_EQ(bytes[3], 0) << "negative must map to black";
      for (int c = 0; c < 3; ++c) {
        const glm::vec3 m = tonemapColor(glm::vec3(nan, inf, -inf), {ev, t});
        EXPECT_TRUE(std::isfinite(m[c]));
      }
    }
    EXPECT_EQ(toDisplayBytes(image, {0.0f, t})[1], 255) << "+Inf must map to white";
  }
}

}  // namespace
}  // namespace nebel

// A 366-byte EXR (uncompressed) whose data window claims 167,772,163 x 1 pixels: the reader allocated
// 2.7 GB before reading a line (CI's fuzz_heightmap). Refused from the header, naming the file.
TEST(ImageIo, ExrDataWindowBeyondTheFileIsRefusedBeforeAllocating) {
  const std::filesystem::path file =
      std::filesystem::path(NEBEL_SOURCE_DIR) / "tests/fuzz/regressions/fuzz_heightmap/oom-data-window-beyond-the-file";
  ASSERT_TRUE(std::filesystem::exists(file));
  try {
    nebel::readExr(file);
    FAIL() << "read";
  } catch (const nebel::UserError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(file.string()), std::string::npos) << m;
    EXPECT_NE(m.find("167772163x1 is larger than a 366-byte file can hold"), std::string::npos) << m;
  }
}
