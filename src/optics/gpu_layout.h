// GPU twins of the optics data (glsl/optics.glsl mirrors every struct and constant here):
// - the transfer-function storage buffer (std430): e(s) and rho(s) merged onto the union of their
//   knots, which represents both piecewise-linear functions exactly (each is linear between
//   consecutive union knots), so the shader walks one knot list;
// - the push constants of glsl/preint_table.comp (the PreintParams subset it needs);
// - the pre-integration table's l-axis kinds.
#pragma once

#include "core/transfer.h"

#include <glm/glm.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace nebel {

// Largest knot count a GPU transfer buffer may hold (the union of both functions' knots). The shader
// reads the count from the buffer; this bounds its binary search (8 steps) and the buffer size.
inline constexpr uint32_t kGpuMaxTransferKnots = 256;

// std430 layout of glsl/optics.glsl:
//   layout(std430, binding = N) readonly buffer NebelTransfer {
//     uint knotCount; uint pad0, pad1, pad2;   // offset 0
//     NebelKnot knots[];                       // offset 16, stride 32
//   };
//   struct NebelKnot { float s; float rho; float pad0; float pad1; vec4 emission; };  // emission.a unused
struct GpuKnot {
  float s = 0.0f;    // scalar value of the knot (strictly increasing over the array)
  float rho = 0.0f;  // extinction per metre at s
  float pad0 = 0.0f;
  float pad1 = 0.0f;
  glm::vec4 emission{0.0f};  // rgb = radiance per metre at s; a = 0
};
static_assert(sizeof(GpuKnot) == 32, "GpuKnot must match std430 NebelKnot (32 bytes)");
static_assert(offsetof(GpuKnot, s) == 0 && offsetof(GpuKnot, rho) == 4 && offsetof(GpuKnot, emission) == 16,
              "GpuKnot offsets must match std430 NebelKnot");

struct GpuTransferHeader {
  uint32_t knotCount = 0;
  uint32_t pad[3] = {0, 0, 0};
};
static_assert(sizeof(GpuTransferHeader) == 16, "header must be 16 bytes: knots[] starts at offset 16 in std430");
inline constexpr size_t kGpuTransferKnotsOffset = 16;

// The merged transfer functions as the GPU sees them (and as the float emulation in segment.h reads them).
struct GpuTransfer {
  std::vector<GpuKnot> knots;  // empty: e = 0 and rho = 0 everywhere

  // Bytes of the std430 buffer: header + knots.
  std::vector<std::byte> bytes() const {
    GpuTransferHeader h;
    h.knotCount = uint32_t(knots.size());
    std::vector<std::byte> out(kGpuTransferKnotsOffset + knots.size() * sizeof(GpuKnot));
    std::memcpy(out.data(), &h, sizeof h);
    if (!knots.empty()) std::memcpy(out.data() + kGpuTransferKnotsOffset, knots.data(), knots.size() * sizeof(GpuKnot));
    return out;
  }
};

namespace detail {
// Double-precision evaluation of a piecewise-linear function (clamped outside its knots), used so the
// merged knot values are the exact function values rounded once to float.
template <typename T, typename D>
D evalPiecewiseDouble(const PiecewiseLinear<T>& f, double s) {
  if (f.knots.empty()) return D(0.0);
  if (s <= double(f.knots.front())) return D(f.values.front());
  if (s >= double(f.knots.back())) return D(f.values.back());
  // knots[i-1] <= s < knots[i], compared in double
  size_t i = size_t(std::upper_bound(f.knots.begin(), f.knots.end(), s,
                                     [](double a, float b) { return a < double(b); }) - f.knots.begin());
  i = std::clamp<size_t>(i, 1, f.knots.size() - 1);
  double a = f.knots[i - 1], b = f.knots[i];
  double t = (s - a) / (b - a);
  return D(f.values[i - 1]) + t * (D(f.values[i]) - D(f.values[i - 1]));
}
}  // namespace detail

// Sorted union of both functions' knots (duplicates removed).
inline std::vector<float> unionKnots(const TransferRGB& e, const TransferScalar& rho) {
  std::vector<float> k(e.knots);
  k.insert(k.end(), rho.knots.begin(), rho.knots.end());
  std::sort(k.begin(), k.end());
  k.erase(std::unique(k.begin(), k.end()), k.end());
  return k;
}

// Merges e and rho onto their union knots. Throws nothing; the knot count is checked against
// kGpuMaxTransferKnots by the caller that uploads it (packTransferGpu returns it unchecked).
inline GpuTransfer packTransferGpu(const TransferRGB& e, const TransferScalar& rho) {
  GpuTransfer g;
  for (float s : unionKnots(e, rho)) {
    GpuKnot k;
    k.s = s;
    k.rho = float(detail::evalPiecewiseDouble<float, double>(rho, s));
    k.emission = glm::vec4(glm::vec3(detail::evalPiecewiseDouble<glm::vec3, glm::dvec3>(e, s)), 0.0f);
    g.knots.push_back(k);
  }
  return g;
}

// Axis of the table's l (segment length) coordinate; the values are shared with the shaders.
enum class PreintAxis : int32_t {
  Linear = 0,     // u = l / lMax
  Quadratic = 1,  // u = sqrt(l / lMax)
  Log1p = 2,      // u = log1p(l / lScale) / log1p(lMax / lScale): linear below lScale, logarithmic above
};

// Push constants of glsl/preint_table.comp (std430/push-constant layout, 32 bytes):
//   layout(push_constant) uniform PreintPush { float sMin, sMax, lMax, lScale; int nSf, nSb, nL, axis; };
struct PreintPushConstants {
  float sMin = 0.0f;
  float sMax = 1.0f;
  float lMax = 1.0f;
  float lScale = 1.0f;
  int32_t nSf = 128;
  int32_t nSb = 128;
  int32_t nL = 64;
  int32_t axis = int32_t(PreintAxis::Log1p);
};
static_assert(sizeof(PreintPushConstants) == 32, "PreintPushConstants must match glsl PreintPush");
static_assert(offsetof(PreintPushConstants, lScale) == 12 && offsetof(PreintPushConstants, nSf) == 16 &&
                  offsetof(PreintPushConstants, axis) == 28,
              "PreintPushConstants offsets must match glsl PreintPush");

// Local size of glsl/preint_table.comp (dispatch ceil(n / 4) groups per axis).
inline constexpr int kPreintLocalSize = 4;

}  // namespace nebel
