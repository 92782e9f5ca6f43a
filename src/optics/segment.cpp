// Segment integrals: the double oracle and the float twin of glsl/optics.glsl (see segment.h).
#include "optics/segment.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace nebel {

namespace {

// 8-point Gauss-Legendre on [-1, 1]: nodes +-x[i], weights w[i].
template <typename Real>
struct GaussLegendre8 {
  Real x[4], w[4];
};
constexpr GaussLegendre8<double> kGl = {
    {0.1834346424956498049, 0.5255324099163289858, 0.7966664774136267396, 0.9602898564975362317},
    {0.3626837833783619830, 0.3137066458778872873, 0.2223810344533744706, 0.1012285362903762592}};
// The cloud oracle's rule, written to 17 digits: its last node is one ulp below kGl's. Kept apart so
// the cloud references (nebel reference, the pixel tests' expected images) stay bit for bit.
constexpr GaussLegendre8<double> kGlCloud = {
    {0.18343464249564980, 0.52553240991632899, 0.79666647741362674, 0.96028985649753623},
    {0.36268378337836198, 0.31370664587788729, 0.22238103445337447, 0.10122853629037626}};
// The float twin's: optics.glsl kNebelGlX, kNebelGlW.
constexpr GaussLegendre8<float> kGlF = {{0.18343464f, 0.52553241f, 0.79666648f, 0.96028986f},
                                        {0.36268378f, 0.31370665f, 0.22238103f, 0.10122854f}};

// Relative size below which the rest of an opaque segment cannot change a channel (double oracle).
constexpr double kEarlyStopRelative = 1e-17;

// One piece of a segment, x in [0, 1] over L metres, whose extinction is linear from ra to rb (>= 0):
// tau(x) = L (ra x + c x^2), c = (rb - ra) / 2, and whose emission per metre is w(x) v(x) with w and v
// linear (transfer functions: w = 1, v = e; clouds: w = rho, v = g). The three segment integrals
// (double transfer functions, double clouds, the float twin of optics.glsl nebelEqualDepthPiece) run it.
template <typename Real, typename Vec>
struct EqualDepthPiece {
  Real L;
  Real ra, rb;
  Real depth;  // L (ra + rb) / 2: the piece's exact optical depth
  Real subs;   // sub-intervals of equal optical depth (an integer >= 1)
  Real wa, wb;
  Vec va, vb;
  Vec tint;            // multiplies each sub-interval's radiance (a cloud's albedo, else 1)
  Real tauBefore;      // optical depth in front of the piece
  Real maxSubs;        // the float twin's loop bound (optics.glsl NEBEL_MAX_SUB), else infinite
  bool pairwise;       // the float twin adds the two nodes of a pair before weighting them (as optics.glsl)
  bool productFirstCut;  // cut depth (depth k) / subs (the cloud oracle) instead of depth (k / subs)
};

// Adds the piece's radiance to `radiance`: the sub-intervals' cut points solve tau(x) = target in the
// cancellation-free form x = 2t / (ra + sqrt(ra^2 + 4ct)), t = target / L; each sub-interval gets
// 8-point Gauss-Legendre with the transmittance carried exactly (exp of the accumulated depth, the depth
// from its start to a node as L (x - x0)(ra + c (x + x0)): no cancellation). `stop(x0, tau, T)` is
// asked before each sub-interval (its start, the depth and transmittance there); true ends the piece
// and is returned. The variants (pairwise, productFirstCut, the rules) reproduce each caller's
// arithmetic, so images stay bit for bit.
template <typename Real, typename Vec, typename Stop>
bool integrateEqualDepthPiece(const EqualDepthPiece<Real, Vec>& p, const GaussLegendre8<Real>& gl, Stop&& stop,
                              Vec& radiance) {
  const Real c = Real(0.5) * (p.rb - p.ra);
  auto emission = [&](Real x, Real transmittance) {
    return transmittance * (p.wa + x * (p.wb - p.wa)) * (p.va + x * (p.vb - p.va));
  };
  Real x0 = 0, tau0 = 0;  // sub-interval start and the depth at it (within the piece)
  for (Real k = 1; k <= p.maxSubs; k += 1) {
    const Real tau = p.tauBefore + tau0;
    const Real T0 = std::exp(-tau);
    if (stop(x0, tau, T0)) return true;
    Real x1, tau1;
    if (k >= p.subs) {
      x1 = 1;
      tau1 = p.depth;
    } else {
      tau1 = p.productFirstCut ? p.depth * k / p.subs : p.depth * (k / p.subs);
      const Real tp = tau1 / p.L;
      x1 = std::clamp(Real(2) * tp / (p.ra + std::sqrt(std::max(p.ra * p.ra + Real(4) * c * tp, Real(0)))), x0, Real(1));
    }
    const Real half = Real(0.5) * (x1 - x0), mid = Real(0.5) * (x0 + x1);
    Vec sum(Real(0));
    for (int q = 0; q < 4; ++q) {
      const Real xm = mid - half * gl.x[q], xp = mid + half * gl.x[q];
      const Real dm = p.L * (xm - x0) * (p.ra + c * (xm + x0));
      const Real dp = p.L * (xp - x0) * (p.ra + c * (xp + x0));
      if (p.pairwise) {
        sum += gl.w[q] * (emission(xm, std::exp(-dm)) + emission(xp, std::exp(-dp)));
      } else {
        sum += emission(xm, gl.w[q] * std::exp(-dm));
        sum += emission(xp, gl.w[q] * std::exp(-dp));
      }
    }
    radiance += (T0 * half * p.L) * p.tint * sum;
    if (k >= p.subs) return false;
    x0 = x1;
    tau0 = tau1;
  }
  return false;
}

}  // namespace

SegmentIntegrator::SegmentIntegrator(const TransferRGB& e, const TransferScalar& rho) {
  NEBEL_CHECK(e.knots.size() == e.values.size() && rho.knots.size() == rho.values.size(),
              "transfer function knots/values size mismatch: e {} / {}, rho {} / {}", e.knots.size(),
              e.values.size(), rho.knots.size(), rho.values.size());
  for (float s : unionKnots(e, rho)) {
    glm::dvec3 ev = detail::evalPiecewiseDouble<glm::vec3, glm::dvec3>(e, s);
    double rv = detail::evalPiecewiseDouble<float, double>(rho, s);
    NEBEL_CHECK(std::isfinite(s) && std::isfinite(ev.x) && std::isfinite(ev.y) && std::isfinite(ev.z) &&
                    std::isfinite(rv) && rv >= 0.0,
                "transfer function at s = {}: e = ({}, {}, {}), rho = {} (must be finite, rho >= 0)", s, ev.x,
                ev.y, ev.z, rv);
    knots_.push_back(s);
    e_.push_back(ev);
    rho_.push_back(rv);
    eMax_ = glm::max(eMax_, glm::abs(ev));
  }
}

size_t SegmentIntegrator::interval(double s) const {
  // region r = (number of knots <= s) - 1, in [-1, n-1]; stored shifted by one.
  return size_t(std::upper_bound(knots_.begin(), knots_.end(), s) - knots_.begin());
}

void SegmentIntegrator::valuesAt(size_t shifted, double s, glm::dvec3& e, double& r) const {
  const size_t n = knots_.size();
  if (shifted == 0) {  // below the first knot: clamped
    e = e_.front();
    r = rho_.front();
  } else if (shifted >= n) {  // at or above the last knot: clamped
    e = e_.back();
    r = rho_.back();
  } else {  // linear on [knots[i], knots[i+1]], also (as its extension) at the piece's ends
    size_t i = shifted - 1;
    double t = (s - knots_[i]) / (knots_[i + 1] - knots_[i]);
    e = e_[i] + t * (e_[i + 1] - e_[i]);
    r = rho_[i] + t * (rho_[i + 1] - rho_[i]);
  }
}

glm::dvec3 SegmentIntegrator::emission(double s) const {
  if (knots_.empty()) return glm::dvec3(0.0);
  glm::dvec3 e;
  double r;
  valuesAt(interval(s), s, e, r);
  return e;
}

double SegmentIntegrator::absorption(double s) const {
  if (knots_.empty()) return 0.0;
  glm::dvec3 e;
  double r;
  valuesAt(interval(s), s, e, r);
  return r;
}

SegmentResult SegmentIntegrator::integrate(double sf, double sb, double l, bool emissiveOnly) const {
  NEBEL_CHECK(std::isfinite(sf) && std::isfinite(sb) && std::isfinite(l) && l >= 0.0,
              "segment sf = {}, sb = {}, l = {}", sf, sb, l);
  SegmentResult out;
  if (l == 0.0 || knots_.empty()) return out;

  const double ds = sb - sf;
  const double lo = std::min(sf, sb), hi = std::max(sf, sb);
  // Knots strictly inside (lo, hi): indices [a, b).
  size_t a = size_t(std::upper_bound(knots_.begin(), knots_.end(), lo) - knots_.begin());
  size_t b = size_t(std::lower_bound(knots_.begin(), knots_.end(), hi) - knots_.begin());
  size_t inner = (ds != 0.0 && b > a) ? b - a : 0;

  double xStart = 0.0, sStart = sf;
  double tauAcc = 0.0;   // optical depth in front of the current point
  bool stopped = false;  // the rest cannot change the radiance (opaque)
  for (size_t m = 0; m <= inner; ++m) {
    double xEnd, sEnd;
    if (m < inner) {
      sEnd = ds > 0.0 ? knots_[a + m] : knots_[b - 1 - m];
      xEnd = std::clamp((sEnd - sf) / ds, xStart, 1.0);
    } else {
      sEnd = sb;
      xEnd = 1.0;
    }
    // Piece length from the s difference (exact for nearby s), not from x differences, which lose
    // relative precision for a short last piece.
    const double L = inner == 0 ? l : l * std::max((sEnd - sStart) / ds, 0.0);
    if (L > 0.0) {
      glm::dvec3 ea, eb;
      double ra, rb;
      size_t region = interval(0.5 * (sStart + sEnd));
      valuesAt(region, sStart, ea, ra);
      valuesAt(region, sEnd, eb, rb);
      ra = std::max(ra, 0.0);
      rb = std::max(rb, 0.0);
      if (emissiveOnly) {
        out.radiance += 0.5 * L * (ea + eb);
      } else {
        const double D = 0.5 * L * (ra + rb);  // exact optical depth of the piece
        if (!stopped) {
          const EqualDepthPiece<double, glm::dvec3> piece{
              L, ra, rb, D, D > 0.0 ? std::ceil(D / maxSubDepth_) : 1.0, 1.0, 1.0, ea, eb, glm::dvec3(1.0), tauAcc,
              std::numeric_limits<double>::infinity(), /*pairwise=*/false, /*productFirstCut=*/false};
          const double remAfter = (1.0 - xEnd) * l;
          // Opaque: nothing behind can change a channel by kEarlyStopRelative.
          auto opaque = [&](double x0, double, double T0) {
            const double rem = (1.0 - x0) * L + remAfter;
            const glm::dvec3 bound = T0 * eMax_ * rem;
            return T0 == 0.0 || (earlyStop_ && bound.x <= kEarlyStopRelative * std::abs(out.radiance.x) &&
                                 bound.y <= kEarlyStopRelative * std::abs(out.radiance.y) &&
                                 bound.z <= kEarlyStopRelative * std::abs(out.radiance.z));
          };
          stopped = integrateEqualDepthPiece(piece, kGl, opaque, out.radiance);
        }
        tauAcc += D;
      }
    }
    xStart = xEnd;
    sStart = sEnd;
  }
  out.opticalDepth = emissiveOnly ? 0.0 : tauAcc;
  return out;
}

SegmentResult integrateSegment(const TransferRGB& e, const TransferScalar& rho, double sf, double sb,
                               double lengthMetres, bool emissiveOnly) {
  return SegmentIntegrator(e, rho).integrate(sf, sb, lengthMetres, emissiveOnly);
}

// ---- float twin of glsl/optics.glsl: keep the two in step, statement for statement.

float alphaFromTauF(float tau) {
  if (tau < 0.03125f) {
    // 1 - e^-t = t - t^2/2 + t^3/6 - t^4/24 + t^5/120; next term t^6/720: < 4e-11 relative here.
    return tau * (1.0f + tau * (-0.5f + tau * (1.0f / 6.0f + tau * (-1.0f / 24.0f + tau * (1.0f / 120.0f)))));
  }
  return 1.0f - std::exp(-tau);
}

float log1pF(float x) {
  if (x < 0.5f) {
    // log1p(x) = 2 atanh(z), z = x / (2 + x) <= 0.2: 2 (z + z^3/3 + ... + z^9/9), error < 4e-9 relative.
    float z = x / (2.0f + x);
    float z2 = z * z;
    return 2.0f * z * (1.0f + z2 * (1.0f / 3.0f + z2 * (1.0f / 5.0f + z2 * (1.0f / 7.0f + z2 * (1.0f / 9.0f)))));
  }
  return std::log(1.0f + x);
}

float expm1F(float x) {
  if (x < 0.5f) {
    // Taylor to x^9/9!: next term x^10/10! < 3e-10 relative for x < 0.5.
    return x * (1.0f + x / 2.0f * (1.0f + x / 3.0f * (1.0f + x / 4.0f * (1.0f + x / 5.0f * (1.0f + x / 6.0f *
           (1.0f + x / 7.0f * (1.0f + x / 8.0f * (1.0f + x / 9.0f))))))));
  }
  return std::exp(x) - 1.0f;
}

namespace {

constexpr int kMaxSubF = 48;        // optics.glsl NEBEL_MAX_SUB: 48 x 2 = 96 > 88 optical depth
constexpr float kSubDepthF = 2.0f;  // optics.glsl NEBEL_SUB_DEPTH
constexpr float kOpaqueDepthF = 88.0f;  // exp(-88) ~ 6e-39: below float's smallest normal
bool opaqueF(float, float tau, float) { return tau >= kOpaqueDepthF; }

// Number of knots with s' <= s (upper bound) and with s' < s (lower bound): binary searches.
int upperBoundF(const GpuTransfer& t, float s) {
  int lo = 0, hi = int(t.knots.size());
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (t.knots[mid].s <= s) lo = mid + 1; else hi = mid;
  }
  return lo;
}
int lowerBoundF(const GpuTransfer& t, float s) {
  int lo = 0, hi = int(t.knots.size());
  while (lo < hi) {
    int mid = (lo + hi) / 2;
    if (t.knots[mid].s < s) lo = mid + 1; else hi = mid;
  }
  return lo;
}
void transferAtF(const GpuTransfer& t, int shifted, float s, glm::vec3& e, float& r) {
  int n = int(t.knots.size());
  if (shifted <= 0) {
    e = glm::vec3(t.knots[0].emission);
    r = t.knots[0].rho;
  } else if (shifted >= n) {
    e = glm::vec3(t.knots[n - 1].emission);
    r = t.knots[n - 1].rho;
  } else {
    const GpuKnot& a = t.knots[shifted - 1];
    const GpuKnot& b = t.knots[shifted];
    float f = (s - a.s) / (b.s - a.s);
    e = glm::vec3(a.emission) + f * (glm::vec3(b.emission) - glm::vec3(a.emission));
    r = a.rho + f * (b.rho - a.rho);
  }
}

}  // namespace

SegmentResultF segmentIntegralExactF(const GpuTransfer& t, float sf, float sb, float l) {
  SegmentResultF out;
  int n = int(t.knots.size());
  if (!(l > 0.0f) || n == 0) return out;
  float ds = sb - sf;
  float lo = std::min(sf, sb), hi = std::max(sf, sb);
  int a = upperBoundF(t, lo);
  int b = lowerBoundF(t, hi);
  int inner = (ds != 0.0f && b > a) ? b - a : 0;
  float xStart = 0.0f, sStart = sf, tauAcc = 0.0f;
  for (int m = 0; m <= inner; ++m) {
    float xEnd, sEnd;
    if (m < inner) {
      sEnd = ds > 0.0f ? t.knots[a + m].s : t.knots[b - 1 - m].s;
      xEnd = std::clamp((sEnd - sf) / ds, xStart, 1.0f);
    } else {
      sEnd = sb;
      xEnd = 1.0f;
    }
    float L = inner == 0 ? l : l * std::max((sEnd - sStart) / ds, 0.0f);  // not from x: see the double version
    if (L > 0.0f) {
      glm::vec3 ea, eb;
      float ra, rb;
      int region = upperBoundF(t, 0.5f * (sStart + sEnd));
      transferAtF(t, region, sStart, ea, ra);
      transferAtF(t, region, sEnd, eb, rb);
      ra = std::max(ra, 0.0f);
      rb = std::max(rb, 0.0f);
      float D = 0.5f * L * (ra + rb);
      if (tauAcc < kOpaqueDepthF) {
        const EqualDepthPiece<float, glm::vec3> piece{
            L, ra, rb, D, D > 0.0f ? std::ceil(D / kSubDepthF) : 1.0f, 1.0f, 1.0f, ea, eb, glm::vec3(1.0f), tauAcc,
            float(kMaxSubF), /*pairwise=*/true, /*productFirstCut=*/false};
        integrateEqualDepthPiece(piece, kGlF, opaqueF, out.radiance);
      }
      tauAcc += D;
    }
    xStart = xEnd;
    sStart = sEnd;
  }
  out.opticalDepth = tauAcc;
  return out;
}

SegmentResult integrateCloudSegment(double ff, double fb, const glm::dvec3& gf, const glm::dvec3& gb, double l,
                                    double k, const glm::dvec3& albedo, bool emissiveOnly) {
  NEBEL_CHECK(std::isfinite(ff) && std::isfinite(fb) && std::isfinite(l) && l >= 0.0 && k >= 0.0,
              "cloud segment: ff {} fb {} l {} k {}", ff, fb, l, k);
  SegmentResult out;
  if (!(l > 0.0)) return out;
  const double ra = k * std::max(ff, 0.0), rb = k * std::max(fb, 0.0);
  if (emissiveOnly) {
    out.radiance = l * albedo * (2.0 * gf * ra + gf * rb + gb * ra + 2.0 * gb * rb) / 6.0;
    return out;
  }
  const double depth = 0.5 * l * (ra + rb);
  out.opticalDepth = depth;
  if (!(depth > 0.0)) return out;
  // Emission albedo x g x rho: w = rho, v = g, albedo as the tint. Sub-intervals of depth
  // kSegmentMaxSubDepth however deep the segment (the stop below ends it after ~60): a cap of 1e6 made
  // each too deep for its quadrature beyond a depth of 2e6 (a cloud of 8e7 per metre rendered speckled).
  const EqualDepthPiece<double, glm::dvec3> piece{
      l, ra, rb, depth, std::ceil(depth / kSegmentMaxSubDepth), ra, rb, gf, gb, albedo,
      0.0, std::numeric_limits<double>::infinity(), /*pairwise=*/false, /*productFirstCut=*/true};
  // exp(-60) ~ 1e-26: nothing behind can change a channel.
  integrateEqualDepthPiece(piece, kGlCloud, [](double, double tau, double) { return tau > 60.0; }, out.radiance);
  return out;
}

}  // namespace nebel
