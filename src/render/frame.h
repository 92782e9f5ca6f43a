// What every pass of a frame shares: the target formats and the frame's statistics (--stats).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace nebel {

struct FrameStats {
  std::vector<std::pair<std::string, double>> passMs;  // GPU milliseconds per pass, in frame order
  uint64_t tets = 0;       // tetrahedra drawn this frame
  uint64_t prisms = 0;     // fog prisms drawn this frame, all layers
  // Per fog layer in scene order ("ground" for the ground fog, then fog.layers by name): its prisms.
  std::vector<std::pair<std::string, uint64_t>> fogLayerPrisms;
  uint64_t triangles = 0;  // opaque triangles drawn this frame
  // Volumes overlapping others on screen and in depth, drawn interleaved (Renderer::volumePasses), and
  // the depth slices they were drawn in (each volume draws in those of its depth range).
  uint64_t interleavedVolumes = 0, interleavedSlices = 0;
  // Terrain LOD against the full-resolution map, in pixels (measured only when asked: it is costly).
  bool lodErrorMeasured = false;
  double lodErrorMaxPixels = 0.0, lodErrorMeanPixels = 0.0;
};

// Colour target: RGBA32F. RGBA16F would halve bandwidth, but back-to-front compositing of hundreds
// of cells per pixel accumulates one rounding of 2^-11 per blend, and its transmittance (1 - A) loses
// everything below 4.9e-4 (docs/architecture.md); 32-bit floats keep both far below 1/255.
inline constexpr VkFormat kColorFormat = VK_FORMAT_R32G32B32A32_SFLOAT;
inline constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;  // reversed Z

}  // namespace nebel
