// The exact optics of one ray segment through a tetrahedron, in double precision: the oracle of the
// pre-integration table, the `exact` GPU method and every pixel test.
//
// Along the segment the scalar goes linearly from sf (front) to sb (back) over l metres, so
//   radiance     = integral_0^l e(s(t)) exp(-tau(t)) dt,   tau(t) = integral_0^t rho(s(u)) du,
//   opticalDepth = tau(l).
// Method: split at the union of both transfer functions' knots (between them e and rho are linear in
// t, tau quadratic); opticalDepth is the exact trapezoid sum. Each piece is cut into sub-intervals of
// EQUAL optical depth <= kSegmentMaxSubDepth (the cut points solve the quadratic tau(x) = target in
// the cancellation-free form x = 2c / (b + sqrt(b^2 + 4ac))), and every sub-interval gets 8-point
// Gauss-Legendre with the transmittance carried exactly (exp of the accumulated depth, not a product).
// Why quadrature rather than the erf closed form: on a sub-interval the integrand is a linear
// polynomial times exp(-q(x)) whose exponent varies by <= 2 x depth (a linear non-negative rho is at
// most twice its mean), smooth, so 8-point Gauss-Legendre converges fast: measured against 0.01-depth
// sub-intervals (tests/optics/test_segment.cpp QuadratureConverged), depth 4 -> 3e-11, 2 -> 2e-12,
// 1 -> 3e-15 relative: the oracle uses 1 (the float twin uses 2, far below float rounding);
// there is no 1 - exp(-x) or (e^-a - e^-b)/(b - a) anywhere (all terms are positive: no cancellation
// for thin segments), no erf/erfi/Dawson case split for rising/falling rho, and opaque segments stop
// early once the remaining emission cannot change any channel by 1e-16 relative.
#pragma once

#include "core/transfer.h"
#include "optics/gpu_layout.h"

#include <glm/glm.hpp>

#include <cmath>
#include <vector>

namespace nebel {

struct SegmentResult {
  glm::dvec3 radiance{0.0};  // premultiplied radiance leaving the segment's front end
  double opticalDepth = 0.0;  // integral of rho over the segment (0 for emissive-only)
};

// Optical depth of one equal-depth sub-interval (see above).
inline constexpr double kSegmentMaxSubDepth = 1.0;

// Precomputed merged transfer functions (union knots, exact values there) for many segments.
class SegmentIntegrator {
 public:
  SegmentIntegrator() = default;
  SegmentIntegrator(const TransferRGB& e, const TransferScalar& rho);

  // See integrateSegment. Preconditions (checked): finite sf, sb; finite l >= 0.
  SegmentResult integrate(double sf, double sb, double lengthMetres, bool emissiveOnly = false) const;

  // For tests: sub-interval optical depth and whether opaque segments stop early.
  void setQuadrature(double maxSubDepth, bool earlyStop) { maxSubDepth_ = maxSubDepth; earlyStop_ = earlyStop; }

  glm::dvec3 emission(double s) const;
  double absorption(double s) const;
  // The union of e's and rho's knots, ascending: between two of them both are linear in s.
  const std::vector<double>& knots() const { return knots_; }

 private:
  size_t interval(double s) const;  // index i with knots_[i] <= s < knots_[i+1] (clamped to the ends)
  void valuesAt(size_t interval, double s, glm::dvec3& e, double& r) const;

  std::vector<double> knots_;
  std::vector<glm::dvec3> e_;
  std::vector<double> rho_;
  glm::dvec3 eMax_{0.0};  // per-channel max of |e| (bounds what the rest of a segment can add)
  double maxSubDepth_ = kSegmentMaxSubDepth;
  bool earlyStop_ = true;
};

// One segment (builds a SegmentIntegrator; use the class for many segments).
// emissiveOnly: absorption ignored (PCP fog): radiance = integral of e, i.e. l x mean emission for a
// linear e; opticalDepth = 0.
SegmentResult integrateSegment(const TransferRGB& e, const TransferScalar& rho, double sf, double sb,
                               double lengthMetres, bool emissiveOnly = false);

// A segment of a cloud (VolumeOptics::Cloud): density f linear from ff to fb and the lit radiance g
// linear from gf to gb over l metres; extinction rho = k x max(f, 0) per metre, emission
// albedo x g x rho per metre (docs/lighting.md). Same scheme as SegmentIntegrator: equal-depth
// sub-intervals of depth <= kSegmentMaxSubDepth, 8-point Gauss-Legendre on each (the integrand is a
// quadratic polynomial times exp(-quadratic), as smooth as the transfer-function case). emissiveOnly:
// radiance = l x the exact mean of albedo x g x rho (linear x linear), opticalDepth = 0.
SegmentResult integrateCloudSegment(double ff, double fb, const glm::dvec3& gf, const glm::dvec3& gb, double l,
                                    double k, const glm::dvec3& albedo, bool emissiveOnly = false);

// alpha = 1 - exp(-tau) without cancellation for thin segments.
inline double alphaFromTau(double tau) { return -std::expm1(-tau); }

// Front-to-back compositing: `back` lies behind everything accumulated in `acc`.
inline void compositeFrontToBack(SegmentResult& acc, const SegmentResult& back) {
  acc.radiance += std::exp(-acc.opticalDepth) * back.radiance;
  acc.opticalDepth += back.opticalDepth;
}
inline SegmentResult composite(SegmentResult front, const SegmentResult& back) {
  compositeFrontToBack(front, back);
  return front;
}
// Segments in front-to-back order.
inline SegmentResult compositeAll(const std::vector<SegmentResult>& segments) {
  SegmentResult acc;
  for (const SegmentResult& s : segments) compositeFrontToBack(acc, s);
  return acc;
}

// ---- Float twin of glsl/optics.glsl, ported line by line (tests check it against the double oracle;
// the preint table builder and the `exact` method run this on the GPU).
struct SegmentResultF {
  glm::vec3 radiance{0.0f};
  float opticalDepth = 0.0f;
};
float alphaFromTauF(float tau);          // optics.glsl alphaFromTau
float log1pF(float x);                   // optics.glsl nebelLog1p (x >= 0)
float expm1F(float x);                   // optics.glsl nebelExpm1 (x >= 0)
SegmentResultF segmentIntegralExactF(const GpuTransfer& transfer, float sf, float sb, float l);

}  // namespace nebel
