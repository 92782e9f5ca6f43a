// Pre-integration table maths (see preint.h).
#include "optics/preint.h"

#include "core/error.h"
#include "optics/segment.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace nebel {

double PreintParams::uFromS(double s) const {
  if (!(sMax > sMin)) return 0.0;
  return std::clamp((s - sMin) / (sMax - sMin), 0.0, 1.0);
}

double PreintParams::sFromU(double u) const { return sMin + u * (sMax - sMin); }

double PreintParams::uFromL(double l) const {
  l = std::clamp(l, 0.0, lMax);
  switch (axis) {
    case PreintAxis::Linear: return l / lMax;
    case PreintAxis::Quadratic: return std::sqrt(l / lMax);
    case PreintAxis::Log1p: return std::clamp(std::log1p(l / lScale) / std::log1p(lMax / lScale), 0.0, 1.0);
  }
  return 0.0;
}

double PreintParams::lFromU(double u) const {
  u = std::clamp(u, 0.0, 1.0);
  switch (axis) {
    case PreintAxis::Linear: return u * lMax;
    case PreintAxis::Quadratic: return u * u * lMax;
    case PreintAxis::Log1p: return std::min(lScale * std::expm1(u * std::log1p(lMax / lScale)), lMax);
  }
  return 0.0;
}

glm::dvec3 PreintParams::texCoord(double sf, double sb, double l) const {
  glm::dvec3 u(uFromS(sf), uFromS(sb), uFromL(l));
  glm::dvec3 n(resolution);
  return (0.5 + u * (n - 1.0)) / n;
}

void PreintParams::texelSegment(int i, int j, int k, double& sf, double& sb, double& l) const {
  sf = sFromU(double(i) / double(resolution.x - 1));
  sb = sFromU(double(j) / double(resolution.y - 1));
  l = k == 0 ? 0.0 : lFromU(double(k) / double(resolution.z - 1));
}

PreintPushConstants PreintParams::pushConstants() const {
  PreintPushConstants pc;
  pc.sMin = float(sMin);
  pc.sMax = float(sMax);
  pc.lMax = float(lMax);
  pc.lScale = float(lScale);
  pc.nSf = resolution.x;
  pc.nSb = resolution.y;
  pc.nL = resolution.z;
  pc.axis = int32_t(axis);
  return pc;
}

PreintParams makePreintParams(const TransferRGB& e, const TransferScalar& rho, double sMin, double sMax,
                              double lMax, glm::ivec3 resolution, PreintAxis axis) {
  (void)e;
  if (resolution.x < 2 || resolution.y < 2 || resolution.z < 2 || resolution.x > 4096 || resolution.y > 4096 ||
      resolution.z > 4096)
    fail("quality.preint_table: each of [{}, {}, {}] must be in [2, 4096]", resolution.x, resolution.y,
         resolution.z);
  if (!std::isfinite(sMin) || !std::isfinite(sMax) || sMax < sMin)
    fail("pre-integration table: bad scalar range [{}, {}]", sMin, sMax);
  if (!std::isfinite(lMax) || !(lMax > 0.0)) fail("pre-integration table: bad longest segment {} m", lMax);
  PreintParams p;
  p.sMin = sMin;
  p.sMax = sMax;
  p.lMax = lMax;
  p.resolution = resolution;
  p.axis = axis;
  double rhoMax = rho.empty() ? 0.0 : double(rho.maxValue());
  double scale = rhoMax > 0.0 ? kPreintScaleDepth / rhoMax : lMax;
  p.lScale = std::clamp(scale, lMax * kPreintMinScale, lMax);
  // Optically thin table (rhoMax lMax <= kPreintScaleDepth): tau is exactly linear in l and the
  // radiance nearly so: a linear axis has (almost) no l-interpolation error.
  if (axis == PreintAxis::Log1p && scale >= lMax) p.axis = PreintAxis::Linear;
  return p;
}

namespace {

template <typename F>
std::vector<glm::vec4> buildTable(const PreintParams& p, F&& texel) {
  NEBEL_CHECK(p.resolution.x >= 2 && p.resolution.y >= 2 && p.resolution.z >= 2, "resolution {} {} {}",
              p.resolution.x, p.resolution.y, p.resolution.z);
  std::vector<glm::vec4> table(p.texelCount());
  const int nx = p.resolution.x, ny = p.resolution.y;
  tbb::parallel_for(0, p.resolution.z * ny, [&](int kj) {
    int k = kj / ny, j = kj % ny;
    for (int i = 0; i < nx; ++i) {
      double sf, sb, l;
      p.texelSegment(i, j, k, sf, sb, l);
      table[size_t(i) + size_t(nx) * (size_t(j) + size_t(ny) * size_t(k))] = texel(sf, sb, l);
    }
  });
  return table;
}

}  // namespace

std::vector<glm::vec4> buildPreintTableCpu(const TransferRGB& e, const TransferScalar& rho, const PreintParams& p) {
  SegmentIntegrator integ(e, rho);
  return buildTable(p, [&](double sf, double sb, double l) {
    SegmentResult r = integ.integrate(sf, sb, l);
    return glm::vec4(glm::vec3(r.radiance), float(r.opticalDepth));
  });
}

std::vector<glm::vec4> buildPreintTableFloatEmulation(const TransferRGB& e, const TransferScalar& rho,
                                                      const PreintParams& p) {
  GpuTransfer t = packTransferGpu(e, rho);
  PreintPushConstants pc = p.pushConstants();
  // The shader's own texel -> segment maths, in float (glsl/preint_table.comp main()).
  std::vector<glm::vec4> table(p.texelCount());
  const int nx = pc.nSf, ny = pc.nSb;
  tbb::parallel_for(0, pc.nL * ny, [&](int kj) {
    int k = kj / ny, j = kj % ny;
    for (int i = 0; i < nx; ++i) {
      float sf = pc.sMin + (pc.sMax - pc.sMin) * (float(i) / float(nx - 1));
      float sb = pc.sMin + (pc.sMax - pc.sMin) * (float(j) / float(ny - 1));
      float l = preintLFromUF(float(k) / float(pc.nL - 1), pc);
      if (k == 0) l = 0.0f;
      SegmentResultF r = segmentIntegralExactF(t, sf, sb, l);
      table[size_t(i) + size_t(nx) * (size_t(j) + size_t(ny) * size_t(k))] = glm::vec4(r.radiance, r.opticalDepth);
    }
  });
  return table;
}

float preintLFromUF(float u, const PreintPushConstants& pc) {
  u = std::clamp(u, 0.0f, 1.0f);
  if (pc.axis == int32_t(PreintAxis::Linear)) return u * pc.lMax;
  if (pc.axis == int32_t(PreintAxis::Quadratic)) return u * u * pc.lMax;
  return std::min(pc.lScale * expm1F(u * log1pF(pc.lMax / pc.lScale)), pc.lMax);
}

float preintUFromLF(float l, const PreintPushConstants& pc) {
  l = std::clamp(l, 0.0f, pc.lMax);
  if (pc.axis == int32_t(PreintAxis::Linear)) return l / pc.lMax;
  if (pc.axis == int32_t(PreintAxis::Quadratic)) return std::sqrt(l / pc.lMax);
  return std::clamp(log1pF(l / pc.lScale) / log1pF(pc.lMax / pc.lScale), 0.0f, 1.0f);
}

glm::dvec4 lookupPreintCpu(const std::vector<glm::vec4>& table, const PreintParams& p, double sf, double sb,
                           double l, int subTexelBits) {
  NEBEL_CHECK(table.size() == p.texelCount(), "table has {} texels, params {}", table.size(), p.texelCount());
  glm::dvec3 w = p.texCoord(sf, sb, l);
  glm::ivec3 n = p.resolution;
  int i0[3], i1[3];
  double f[3];
  for (int a = 0; a < 3; ++a) {
    double x = w[a] * n[a] - 0.5;
    double fl = std::floor(x);
    f[a] = x - fl;
    if (subTexelBits > 0) {
      double q = std::ldexp(1.0, subTexelBits);
      f[a] = std::round(f[a] * q) / q;
    }
    i0[a] = std::clamp(int(fl), 0, n[a] - 1);
    i1[a] = std::clamp(int(fl) + 1, 0, n[a] - 1);
  }
  auto at = [&](int x, int y, int z) {
    return glm::dvec4(table[size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * size_t(z))]);
  };
  glm::dvec4 r(0.0);
  for (int c = 0; c < 8; ++c) {
    int x = (c & 1) ? i1[0] : i0[0];
    int y = (c & 2) ? i1[1] : i0[1];
    int z = (c & 4) ? i1[2] : i0[2];
    double wt = ((c & 1) ? f[0] : 1.0 - f[0]) * ((c & 2) ? f[1] : 1.0 - f[1]) * ((c & 4) ? f[2] : 1.0 - f[2]);
    r += wt * at(x, y, z);
  }
  return r;
}

}  // namespace nebel
