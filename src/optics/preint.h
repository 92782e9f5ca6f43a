// The pre-integration table contract shared with the GPU (glsl/optics.glsl and preint_table.comp
// implement the same maths in float).
//
// A 3D RGBA32F table over (Sf, Sb, l), image extent (nSf, nSb, nL), texel (i, j, k) at linear index
// i + nSf (j + nSb k). rgb = the segment's premultiplied radiance, a = its optical depth tau (not
// alpha: alpha = -expm1(-tau) at lookup keeps thin and nearly opaque segments precise).
//
// Axes: the normalised axis parameter u in [0, 1] has its end values AT the first and last texel
// centres (texture coordinate w = (0.5 + u (n - 1)) / n), so l = 0 and Sf, Sb = sMin, sMax are exact
// table entries (l = 0 -> radiance 0, tau 0). Sf and Sb are linear: s = sMin + u (sMax - sMin). l uses
// `axis` (gpu_layout.h PreintAxis); the default Log1p, u = log1p(l / lScale) / log1p(lMax / lScale), is
// linear below lScale (where radiance and tau grow linearly with l, so trilinear filtering is nearly
// exact) and logarithmic above it (constant relative spacing, as Kraus, Qiao & Ebert 2004 advise),
// which resolves the saturation of opaque segments at l ~ 1 / rho. lScale = clamp(0.5 / rhoMax,
// 1e-6 lMax, lMax); a table with rhoMax lMax <= 0.5 gets the Linear axis (tau is exactly linear in l).
// Measured (tests/optics/test_preint.cpp, nL = 64, errors / largest radiance): for rho up to 1e4 / m
// over lMax = 1 m, linear 0.96 max, quadratic 0.11, log1p with lScale = 39 / rhoMax 0.35, with 0.5 /
// rhoMax ~3e-3. Cost of the log axis: below the first texel (l < l1 ~ lScale h, h = log1p(lMax /
// lScale) / (nL - 1)) tau and radiance carry up to ~h / 2 relative error (absolute: tiny).
#pragma once

#include "core/transfer.h"
#include "optics/gpu_layout.h"

#include <glm/glm.hpp>

#include <vector>

namespace nebel {

struct PreintParams {
  double sMin = 0.0;
  double sMax = 1.0;
  double lMax = 1.0;    // longest segment (the mesh's longest tet edge), metres
  double lScale = 1.0;  // Log1p: where the l axis turns from linear to logarithmic, metres
  PreintAxis axis = PreintAxis::Log1p;
  glm::ivec3 resolution{128, 128, 64};  // (nSf, nSb, nL), each >= 2

  // Axis maps (u in [0, 1], clamped).
  double uFromS(double s) const;
  double sFromU(double u) const;
  double uFromL(double l) const;
  double lFromU(double u) const;
  // Texture coordinates (Vulkan normalised, texel centres at (i + 0.5) / n) of a segment.
  glm::dvec3 texCoord(double sf, double sb, double l) const;
  // The segment a texel stores.
  void texelSegment(int i, int j, int k, double& sf, double& sb, double& l) const;

  size_t texelCount() const { return size_t(resolution.x) * size_t(resolution.y) * size_t(resolution.z); }
  PreintPushConstants pushConstants() const;  // float copy for glsl/preint_table.comp
};

// Checked parameters (UserError for a bad resolution or range) with the default Log1p axis and
// lScale = clamp(kPreintScaleDepth / rhoMax, kPreintMinScale lMax, lMax); Log1p falls back to Linear
// when rhoMax lMax <= kPreintScaleDepth.
inline constexpr double kPreintScaleDepth = 0.5;
inline constexpr double kPreintMinScale = 1e-6;
PreintParams makePreintParams(const TransferRGB& e, const TransferScalar& rho, double sMin, double sMax,
                              double lMax, glm::ivec3 resolution = {128, 128, 64},
                              PreintAxis axis = PreintAxis::Log1p);

// The table by double quadrature (integrateSegment per texel, TBB-parallel), rounded to float: the
// reference for the GPU table.
std::vector<glm::vec4> buildPreintTableCpu(const TransferRGB& e, const TransferScalar& rho, const PreintParams& p);
// The same from the float twin (segmentIntegralExactF): what preint_table.comp computes.
std::vector<glm::vec4> buildPreintTableFloatEmulation(const TransferRGB& e, const TransferScalar& rho,
                                                      const PreintParams& p);

// Float twins of optics.glsl nebelPreintLFromU / nebelPreintUFromL.
float preintLFromUF(float u, const PreintPushConstants& pc);
float preintUFromLF(float l, const PreintPushConstants& pc);

// GPU trilinear filtering emulated (clamp-to-edge, texel centres, float texels, double weights);
// subTexelBits > 0 quantises the weights like the hardware (e.g. 8). Returns (radiance, tau).
glm::dvec4 lookupPreintCpu(const std::vector<glm::vec4>& table, const PreintParams& p, double sf, double sb,
                           double l, int subTexelBits = 0);

}  // namespace nebel
