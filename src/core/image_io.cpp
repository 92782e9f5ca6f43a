// Image file I/O: OpenEXR (C++ API) for linear float images, libpng for 8-bit display images and for
// reading PNGs of any bit depth. Owns the atomic temp-file-then-rename rule for every image written.
#include "core/image_io.h"

#include "core/error.h"
#include "core/temp_files.h"
#include "core/tonemap.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStandardAttributes.h>
#include <ImfStdIO.h>
#include <ImfStringAttribute.h>
#include <png.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <system_error>

namespace nebel {
namespace {

// Images beyond this are far outside what the renderer produces; rejecting them early keeps a corrupt
// or hostile header from triggering a huge allocation (and keeps width*height*4 well inside size_t/int
// index arithmetic everywhere else).
constexpr int64_t kMaxPixels = int64_t(1) << 28;
// readExr: an image's RGBA float texels at most this many times its file's bytes, above the floor.
constexpr uint64_t kMaxExrExpansion = 1 << 16;
constexpr uint64_t kExrExpansionFloorBytes = uint64_t(64) << 20;

std::filesystem::path tempPathFor(const std::filesystem::path& path) {
  // Same folder as the target so the final rename is atomic (no cross-device move).
  return std::filesystem::path(path.string() + ".tmp-" + std::to_string(::getpid()));
}

void removeQuietly(const std::filesystem::path& p) {
  std::error_code ec;
  std::filesystem::remove(p, ec);
}

// Moves a fully written temp file into place, or removes it and throws.
void commitTemp(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    removeQuietly(tmp);
    fail("{}: cannot write image ({})", path.string(), ec.message());
  }
}

void checkImage(const ImageRGBA& image) {
  NEBEL_CHECK(image.width > 0 && image.height > 0, "image is {}x{}", image.width, image.height);
  NEBEL_CHECK(image.pixels.size() == size_t(image.width) * size_t(image.height) * 4,
              "{}x{} image has {} floats", image.width, image.height, image.pixels.size());
}

// ---- libpng glue ------------------------------------------------------------------------------
// libpng reports errors by longjmp. The setjmp sits in small functions whose locals are all trivial
// and not modified after setjmp, so the jump skips no destructors and reads no clobbered values;
// all C++ objects live in the callers.

struct PngError {
  char message[256] = "unknown libpng error";
};

void pngErrorFn(png_structp png, png_const_charp msg) {
  auto* err = static_cast<PngError*>(png_get_error_ptr(png));
  std::snprintf(err->message, sizeof err->message, "%s", msg ? msg : "unknown libpng error");
  png_longjmp(png, 1);
}

void pngWarningFn(png_structp, png_const_charp) {
  // Warnings (e.g. unknown ancillary chunks, bad iCCP) do not affect the pixels we read or write.
}

struct PngFile {
  std::FILE* file = nullptr;
  ~PngFile() {
    if (file) std::fclose(file);
  }
  // Closes and reports whether every buffered write reached the file.
  bool close() {
    bool ok = std::fflush(file) == 0 && !std::ferror(file);
    ok = std::fclose(file) == 0 && ok;
    file = nullptr;
    return ok;
  }
};

struct PngWriter {
  png_structp png = nullptr;
  png_infop info = nullptr;
  PngError error;
  ~PngWriter() {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
  }
};

bool pngWriteAll(PngWriter& w, std::FILE* file, int width, int height, const uint8_t* data,
                 int channels) {
  if (setjmp(png_jmpbuf(w.png))) return false;
  static constexpr int kColorTypes[] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA,
                                        PNG_COLOR_TYPE_RGB, PNG_COLOR_TYPE_RGB_ALPHA};
  png_init_io(w.png, file);
  png_set_IHDR(w.png, w.info, png_uint_32(width), png_uint_32(height), 8, kColorTypes[channels - 1],
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  // The bytes are sRGB-encoded by toDisplayBytes; say so, so viewers do not guess a gamma.
  png_set_sRGB_gAMA_and_cHRM(w.png, w.info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_write_info(w.png, w.info);
  const size_t rowBytes = size_t(width) * size_t(channels);
  for (int y = 0; y < height; ++y) png_write_row(w.png, data + size_t(y) * rowBytes);
  png_write_end(w.png, w.info);
  return true;
}

struct PngReader {
  png_structp png = nullptr;
  png_infop info = nullptr;
  PngError error;
  ~PngReader() {
    if (png) png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
  }
};

struct PngLayout {
  png_uint_32 width = 0, height = 0;
  int bitDepth = 0, channels = 0;
  size_t rowBytes = 0;
};

bool pngReadHeader(PngReader& r, std::FILE* file, PngLayout* out) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_init_io(r.png, file);
  png_set_sig_bytes(r.png, 8);
  // libpng's default 1e6 x 1e6 limit would fire before our own pixel-count check; ours gives the
  // clearer "image too large" message and is stricter in total.
  png_set_user_limits(r.png, 0x7fffffff, 0x7fffffff);
  png_read_info(r.png, r.info);
  const int colorType = png_get_color_type(r.png, r.info);
  if (colorType == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(r.png);
  if (colorType == PNG_COLOR_TYPE_GRAY && png_get_bit_depth(r.png, r.info) < 8)
    png_set_expand_gray_1_2_4_to_8(r.png);
  if (png_get_valid(r.png, r.info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(r.png);
  png_set_interlace_handling(r.png);
  png_read_update_info(r.png, r.info);
  out->width = png_get_image_width(r.png, r.info);
  out->height = png_get_image_height(r.png, r.info);
  out->bitDepth = png_get_bit_depth(r.png, r.info);
  out->channels = png_get_channels(r.png, r.info);
  out->rowBytes = png_get_rowbytes(r.png, r.info);
  return true;
}

bool pngReadRows(PngReader& r, png_bytepp rows) {
  if (setjmp(png_jmpbuf(r.png))) return false;
  png_read_image(r.png, rows);
  // Reading the trailing chunks catches a file truncated right after the last image row.
  png_read_end(r.png, nullptr);
  return true;
}

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

}  // namespace

namespace {

// An EXR written atomically (a temporary beside it, renamed over it): `describe` fills the header's
// channels and attributes and the frame buffer that holds them; UserError naming the path otherwise.
void writeExrAtomic(const std::filesystem::path& path, int width, int height,
                    const std::function<void(Imf::Header&, Imf::FrameBuffer&)>& describe) {
  const std::filesystem::path tmp = tempPathFor(path);
  TrackedTemp tracked(tmp);
  std::ofstream stream(tmp, std::ios::binary | std::ios::trunc);
  if (!stream) fail("{}: cannot write image ({})", path.string(), std::strerror(errno));
  try {
    {
      Imf::StdOFStream exrStream(stream, tmp.c_str());
      Imf::Header header(width, height);
      header.compression() = Imf::ZIP_COMPRESSION;
      Imf::FrameBuffer frame;
      describe(header, frame);
      Imf::OutputFile file(exrStream, header);
      file.setFrameBuffer(frame);
      file.writePixels(height);
      // ~OutputFile writes the line-offset table and swallows errors, so the stream state checked
      // below is the only way to learn that this last write failed (e.g. disk full).
    }
    stream.close();
    if (!stream) fail("{}: cannot write image (write failed: {})", path.string(), std::strerror(errno));
  } catch (const UserError&) {
    removeQuietly(tmp);
    throw;
  } catch (const std::exception& e) {
    if (stream.is_open()) stream.close();
    removeQuietly(tmp);
    fail("{}: cannot write EXR ({})", path.string(), e.what());
  }
  injectSignalInWrite();
  commitTemp(tmp, path);
}

}  // namespace

void writeExr(const std::filesystem::path& path, const ImageRGBA& image) {
  checkImage(image);
  writeExrAtomic(path, image.width, image.height, [&](Imf::Header& header, Imf::FrameBuffer& frame) {
    // OpenEXR wants a non-const base pointer for both directions; it only reads when writing.
    char* base = reinterpret_cast<char*>(const_cast<float*>(image.pixels.data()));
    const size_t xStride = 4 * sizeof(float);
    const size_t yStride = xStride * size_t(image.width);
    const char* names[] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
      header.channels().insert(names[c], Imf::Channel(Imf::FLOAT));
      frame.insert(names[c], Imf::Slice(Imf::FLOAT, base + c * sizeof(float), xStride, yStride));
    }
  });
}

void writeExrLayers(const std::filesystem::path& path, const ExrLayers& layers) {
  NEBEL_CHECK(layers.width > 0 && layers.height > 0 && !layers.channels.empty(), "EXR layers {}x{}, {} channels",
              layers.width, layers.height, layers.channels.size());
  const size_t count = size_t(layers.width) * size_t(layers.height);
  for (const auto& [name, values] : layers.channels)
    NEBEL_CHECK(values.size() == count, "channel {}: {} values for {}x{}", name, values.size(), layers.width, layers.height);
  auto matrix = [](const std::array<float, 16>& m) {
    return Imath::M44f(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12], m[13], m[14], m[15]);
  };
  writeExrAtomic(path, layers.width, layers.height, [&](Imf::Header& header, Imf::FrameBuffer& frame) {
    if (layers.worldToCamera) Imf::addWorldToCamera(header, matrix(*layers.worldToCamera));
    if (layers.worldToNDC) Imf::addWorldToNDC(header, matrix(*layers.worldToNDC));
    for (const auto& [name, value] : layers.strings) header.insert(name, Imf::StringAttribute(value));
    for (const auto& [name, values] : layers.channels) {
      header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      char* base = reinterpret_cast<char*>(const_cast<float*>(values.data()));
      frame.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * size_t(layers.width)));
    }
  });
}

ExrLayers readExrLayers(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    ExrLayers out;
    out.width = dw.max.x - dw.min.x + 1;
    out.height = dw.max.y - dw.min.y + 1;
    if (out.width <= 0 || out.height <= 0 || int64_t(out.width) * out.height > kMaxPixels)
      fail("{}: EXR data window {}x{} out of range", path.string(), out.width, out.height);
    const uint64_t fileBytes = uint64_t(std::filesystem::file_size(path));
    Imf::FrameBuffer frame;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
      const uint64_t texelBytes = uint64_t(out.width) * uint64_t(out.height) * sizeof(float) * (out.channels.size() + 1);
      if (texelBytes > std::max(fileBytes * kMaxExrExpansion, kExrExpansionFloorBytes))
        fail("{}: EXR channels of {}x{} are larger than a {}-byte file can hold", path.string(), out.width, out.height, fileBytes);
      std::vector<float>& v = out.channels[it.name()];
      v.assign(size_t(out.width) * size_t(out.height), 0.0f);
      frame.insert(it.name(), Imf::Slice::Make(Imf::FLOAT, v.data(), dw, sizeof(float), sizeof(float) * size_t(out.width)));
    }
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
    auto rows = [](const Imath::M44f& m) {
      std::array<float, 16> a;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) a[size_t(r * 4 + c)] = m[r][c];
      return a;
    };
    if (Imf::hasWorldToCamera(header)) out.worldToCamera = rows(Imf::worldToCamera(header));
    if (Imf::hasWorldToNDC(header)) out.worldToNDC = rows(Imf::worldToNDC(header));
    for (auto it = header.begin(); it != header.end(); ++it)
      if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&it.attribute())) out.strings[it.name()] = s->value();
    return out;
  } catch (const UserError&) {
    throw;
  } catch (const std::exception& e) {
    fail("{}: cannot read EXR ({})", path.string(), e.what());
  }
}

ImageRGBA readExr(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.c_str());
    const Imf::Header& header = file.header();
    const Imath::Box2i dw = header.dataWindow();
    const int64_t width = int64_t(dw.max.x) - dw.min.x + 1;
    const int64_t height = int64_t(dw.max.y) - dw.min.y + 1;
    if (width <= 0 || height <= 0) fail("{}: EXR has an empty data window", path.string());
    if (width * height > kMaxPixels)
      fail("{}: image too large ({}x{}, at most {} pixels)", path.string(), width, height, kMaxPixels);
    // A data window the file cannot hold: a 366-byte header claiming 167 M pixels made the reader
    // allocate 2.7 GB before reading a line (fuzz_heightmap). EXR's codecs expand at most ~1000:1
    // (deflate; RLE 64:1, none 1:1), so an image of more than kMaxExrExpansion x the file's bytes in
    // texels (beyond a floor that any real map stays under) is refused before its pixels are allocated.
    const uint64_t fileBytes = uint64_t(std::filesystem::file_size(path));
    const uint64_t texelBytes = uint64_t(width) * uint64_t(height) * 4 * sizeof(float);
    if (texelBytes > std::max(fileBytes * kMaxExrExpansion, kExrExpansionFloorBytes))
      fail("{}: EXR data window {}x{} is larger than a {}-byte file can hold", path.string(), width, height, fileBytes);
    const Imf::ChannelList& channels = header.channels();
    // A single-channel (R only) file is grey: G and B read as R (a height or fog map).
    const bool grey = channels.findChannel("R") && !channels.findChannel("G") && !channels.findChannel("B");
    for (const char* name : {"R", "G", "B"}) {
      if (!channels.findChannel(name) && !grey) {
        std::string found;
        for (auto it = channels.begin(); it != channels.end(); ++it)
          found += (found.empty() ? "" : ", ") + std::string(it.name());
        fail("{}: EXR has no '{}' channel (needs R, G, B, or R alone; found: {})", path.string(), name,
             found.empty() ? "none" : found);
      }
    }
    ImageRGBA image;
    image.width = int(width);
    image.height = int(height);
    image.pixels.assign(size_t(width) * size_t(height) * 4, 0.0f);
    Imf::FrameBuffer frame;
    const size_t xStride = 4 * sizeof(float);
    const size_t yStride = xStride * size_t(width);
    const char* names[] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c) {
      // Slice::Make offsets by the data window origin without forming an out-of-range pointer.
      // fillValue 1 makes a missing alpha channel read as opaque.
      frame.insert(names[c], Imf::Slice::Make(Imf::FLOAT, image.pixels.data() + c, dw, xStride, yStride,
                                              1, 1, c == 3 ? 1.0 : 0.0));
    }
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
    if (grey)
      for (size_t i = 0; i < image.pixels.size(); i += 4) image.pixels[i + 1] = image.pixels[i + 2] = image.pixels[i];
    return image;
  } catch (const UserError&) {
    throw;
  } catch (const std::exception& e) {
    fail("{}: cannot read EXR ({})", path.string(), e.what());
  }
}

void writePng8(const std::filesystem::path& path, int width, int height,
               const std::vector<uint8_t>& rgbOrRgba, int channels) {
  NEBEL_CHECK(channels >= 1 && channels <= 4, "channels = {}", channels);
  NEBEL_CHECK(width > 0 && height > 0, "image is {}x{}", width, height);
  NEBEL_CHECK(rgbOrRgba.size() == size_t(width) * size_t(height) * size_t(channels),
              "{}x{}x{} image has {} bytes", width, height, channels, rgbOrRgba.size());
  const std::filesystem::path tmp = tempPathFor(path);
  TrackedTemp tracked(tmp);
  PngFile out;
  out.file = std::fopen(tmp.c_str(), "wb");
  if (!out.file) fail("{}: cannot write image ({})", path.string(), std::strerror(errno));
  bool ok = false;
  std::string why;
  {
    PngWriter w;
    w.png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &w.error, pngErrorFn, pngWarningFn);
    if (w.png) w.info = png_create_info_struct(w.png);
    if (!w.png || !w.info) {
      why = "out of memory in libpng";
    } else {
      ok = pngWriteAll(w, out.file, width, height, rgbOrRgba.data(), channels);
      if (!ok) why = w.error.message;
    }
  }
  if (ok && !out.close()) {
    ok = false;
    why = std::string("write failed: ") + std::strerror(errno);
  }
  if (!ok) {
    if (out.file) {
      std::fclose(out.file);
      out.file = nullptr;
    }
    removeQuietly(tmp);
    fail("{}: cannot write PNG ({})", path.string(), why);
  }
  injectSignalInWrite();
  commitTemp(tmp, path);
}

std::vector<float> readPng(const std::filesystem::path& path, int& width, int& height, int& channels) {
  PngFile in;
  in.file = std::fopen(path.c_str(), "rb");
  if (!in.file) fail("{}: cannot open image ({})", path.string(), std::strerror(errno));
  png_byte signature[8] = {};
  if (std::fread(signature, 1, 8, in.file) != 8 || png_sig_cmp(signature, 0, 8) != 0)
    fail("{}: not a PNG file", path.string());

  PngReader r;
  r.png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &r.error, pngErrorFn, pngWarningFn);
  if (r.png) r.info = png_create_info_struct(r.png);
  if (!r.png || !r.info) fail("{}: cannot read PNG (out of memory in libpng)", path.string());

  PngLayout layout;
  if (!pngReadHeader(r, in.file, &layout)) fail("{}: invalid PNG ({})", path.string(), r.error.message);
  if (layout.width == 0 || layout.height == 0)
    fail("{}: PNG is empty ({}x{})", path.string(), layout.width, layout.height);
  if (int64_t(layout.width) * int64_t(layout.height) > kMaxPixels)
    fail("{}: image too large ({}x{}, at most {} pixels)", path.string(), layout.width, layout.height,
         kMaxPixels);
  NEBEL_CHECK(layout.bitDepth == 8 || layout.bitDepth == 16, "bit depth {} after expansion", layout.bitDepth);
  NEBEL_CHECK(layout.channels >= 1 && layout.channels <= 4, "{} channels", layout.channels);

  std::vector<png_byte> data(layout.rowBytes * layout.height);
  std::vector<png_bytep> rows(layout.height);
  for (png_uint_32 y = 0; y < layout.height; ++y) rows[y] = data.data() + size_t(y) * layout.rowBytes;
  if (!pngReadRows(r, rows.data())) fail("{}: invalid PNG ({})", path.string(), r.error.message);

  width = int(layout.width);
  height = int(layout.height);
  channels = layout.channels;
  const size_t perRow = size_t(width) * size_t(channels);
  std::vector<float> values(perRow * size_t(height));
  for (int y = 0; y < height; ++y) {
    const png_byte* row = rows[y];
    float* dst = values.data() + size_t(y) * perRow;
    if (layout.bitDepth == 8) {
      for (size_t i = 0; i < perRow; ++i) dst[i] = float(row[i]) / 255.0f;
    } else {
      // PNG stores 16-bit samples big-endian.
      for (size_t i = 0; i < perRow; ++i) dst[i] = float((row[2 * i] << 8) | row[2 * i + 1]) / 65535.0f;
    }
  }
  return values;
}

void writeImage(const std::filesystem::path& path, const ImageRGBA& image, const DisplaySettings& display) {
  const std::string ext = lowerExtension(path);
  if (ext == ".exr") {
    writeExr(path, image);
  } else if (ext == ".png") {
    checkImage(image);
    writePng8(path, image.width, image.height, toDisplayBytes(image, display), 3);
  } else {
    fail("{}: unknown image format '{}' (use .exr or .png)", path.string(), path.extension().string());
  }
}

}  // namespace nebel
