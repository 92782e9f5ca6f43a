// Image files: linear float RGBA EXR (the renderer's primary output), 8-bit sRGB PNG, and readers for
// both (for tests and input images). Every writer is atomic: a temp file in the target folder, then
// rename, so a failed or interrupted run never leaves a partial image under the real name.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace nebel {

struct DisplaySettings;  // core/tonemap.h

// Linear float RGBA, row 0 at the top.
struct ImageRGBA {
  int width = 0, height = 0;
  std::vector<float> pixels;  // width*height*4

  float* at(int x, int y) { return pixels.data() + (size_t(y) * size_t(width) + size_t(x)) * 4; }
  const float* at(int x, int y) const {
    return pixels.data() + (size_t(y) * size_t(width) + size_t(x)) * 4;
  }
};

// float32 R,G,B,A, ZIP compression. Throws UserError naming the path on any failure (leaving no temp
// file behind).
void writeExr(const std::filesystem::path& path, const ImageRGBA& image);

// A multi-layer EXR (render layers): float32 channels by name ("R", "volumes.R", "depth.Z"), each
// width x height values, row 0 at the top; ZIP compression. Header attributes: worldToCamera and
// worldToNDC (OpenEXR's standard 4x4 matrices, row-vector convention as Imath's: p' = p M, given here
// row-major) when set, and string attributes by name. Atomic like writeExr.
struct ExrLayers {
  int width = 0, height = 0;
  std::map<std::string, std::vector<float>> channels;
  std::optional<std::array<float, 16>> worldToCamera, worldToNDC;
  std::map<std::string, std::string> strings;
};
void writeExrLayers(const std::filesystem::path& path, const ExrLayers& layers);
// Every float/half channel of a scanline EXR and the attributes writeExrLayers writes (for tests and tools).
ExrLayers readExrLayers(const std::filesystem::path& path);

// Any scanline or tiled EXR with R,G,B channels (half, float or uint), or R alone (G and B then read as
// R); a missing A reads as 1.
ImageRGBA readExr(const std::filesystem::path& path);

// 8-bit PNG from already display-mapped bytes (tone map and sRGB-encode first, see toDisplayBytes).
// channels: 1 grey, 2 grey+alpha, 3 RGB, 4 RGBA. The file is tagged as sRGB.
void writePng8(const std::filesystem::path& path, int width, int height,
               const std::vector<uint8_t>& rgbOrRgba, int channels);

// Any PNG (1-16 bit, grey/RGB, palette, alpha or tRNS) -> values in [0,1] per channel, row 0 at the
// top, no sRGB decode. Palettes expand to RGB(A); tRNS becomes an alpha channel. `channels` is 1-4.
std::vector<float> readPng(const std::filesystem::path& path, int& width, int& height, int& channels);

// Chooses the format from the extension (case-insensitive): .exr linear, .png tone-mapped with
// `display`; anything else is a UserError.
void writeImage(const std::filesystem::path& path, const ImageRGBA& image, const DisplaySettings& display);

}  // namespace nebel
