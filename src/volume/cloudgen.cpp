// Procedural cloud density fields (see cloudgen.h for the types, extents and layout).
#include "volume/cloudgen.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace nebel {
namespace {

// splitmix64: the seed's only source of randomness (portable, no library distributions).
struct SplitMix {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double range(double a, double b) { return a + (b - a) * uniform(); }
};

double smoothstep(double e0, double e1, double x) {
  const double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

double grad(int hash, double x, double y, double z) {
  const int h = hash & 15;
  const double u = h < 8 ? x : y;
  const double v = h < 4 ? y : (h == 12 || h == 14 ? x : z);
  return ((h & 1) ? -u : u) + ((h & 2) ? -v : v);
}

double lerp(double t, double a, double b) { return a + t * (b - a); }

}  // namespace

CloudType parseCloudType(const std::string& name) {
  std::optional<CloudType> type = parseEnum<CloudType>(name);
  if (!type) fail("--type {}: unknown cloud type (expected {})", name, enumNameList<CloudType>());
  return *type;
}

glm::dvec3 cloudExtentMetres(CloudType type) {
  switch (type) {
    case CloudType::Cumulus: return {1500.0, 1000.0, 1500.0};
    case CloudType::Stratus: return {5000.0, 500.0, 5000.0};
    case CloudType::Cirrus: return {8000.0, 400.0, 4000.0};
    case CloudType::Cumulonimbus: return {8000.0, 10000.0, 8000.0};
  }
  return {1.0, 1.0, 1.0};
}

CloudLayout cloudLayout(const CloudSpec& spec) {
  if (spec.size < kCloudMinSize || spec.size > kCloudMaxSize)
    fail("--size {}: must be between {} and {} (voxels along the longest axis)", spec.size, kCloudMinSize,
         kCloudMaxSize);
  CloudLayout l;
  l.extent = cloudExtentMetres(spec.type);
  const double longest = std::max({l.extent.x, l.extent.y, l.extent.z});
  l.voxelSize = longest / spec.size;
  for (int a = 0; a < 3; ++a) l.dims[a] = std::max(1, int(std::lround(l.extent[a] / l.voxelSize)));
  return l;
}

CloudField::CloudField(const CloudSpec& spec) : spec_(spec), layout_(cloudLayout(spec)) {
  // Mix the type in so that two types with one seed do not share their noise.
  SplitMix rng{spec.seed * 0x2545F4914F6CDD1Dull + uint64_t(spec.type) + 1};
  std::array<uint8_t, 256> p{};
  std::iota(p.begin(), p.end(), uint8_t(0));
  for (int i = 255; i > 0; --i) std::swap(p[size_t(i)], p[size_t(rng.next() % uint64_t(i + 1))]);
  for (size_t i = 0; i < 512; ++i) perm_[i] = p[i & 255];
  offset_ = glm::dvec3(rng.range(0, 256), rng.range(0, 256), rng.range(0, 256));

  if (spec.type == CloudType::Cumulus) {
    // A main dome and turrets standing on the base, one bubble on top (normalised u, h, w coordinates).
    lobes_[0] = {{rng.range(-0.05, 0.05), 0.0, rng.range(-0.05, 0.05)},
                 {rng.range(0.62, 0.7), rng.range(0.65, 0.75), rng.range(0.62, 0.7)}};
    const double phase = rng.range(0.0, 6.283185307179586);
    for (int k = 0; k < 4; ++k) {
      const double a = phase + 6.283185307179586 * (k / 4.0 + rng.range(-0.08, 0.08));
      const double d = rng.range(0.32, 0.45);
      const double r = rng.range(0.3, 0.42);
      lobes_[size_t(1 + k)] = {{d * std::cos(a), 0.0, d * std::sin(a)}, {r, rng.range(0.4, 0.8), r}};
    }
    lobes_[5] = {{rng.range(-0.15, 0.15), rng.range(0.35, 0.45), rng.range(-0.15, 0.15)},
                 {0.3, rng.range(0.4, 0.48), 0.3}};
    lobeCount_ = 6;
  }
}

double CloudField::noise(double x, double y, double z) const {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int X = int(int64_t(fx) & 255), Y = int(int64_t(fy) & 255), Z = int(int64_t(fz) & 255);
  x -= fx;
  y -= fy;
  z -= fz;
  const double u = fade(x), v = fade(y), w = fade(z);
  const auto& P = perm_;
  const int A = P[size_t(X)] + Y, AA = P[size_t(A)] + Z, AB = P[size_t(A + 1)] + Z;
  const int B = P[size_t(X + 1)] + Y, BA = P[size_t(B)] + Z, BB = P[size_t(B + 1)] + Z;
  return lerp(w,
              lerp(v, lerp(u, grad(P[size_t(AA)], x, y, z), grad(P[size_t(BA)], x - 1, y, z)),
                   lerp(u, grad(P[size_t(AB)], x, y - 1, z), grad(P[size_t(BB)], x - 1, y - 1, z))),
              lerp(v, lerp(u, grad(P[size_t(AA + 1)], x, y, z - 1), grad(P[size_t(BA + 1)], x - 1, y, z - 1)),
                   lerp(u, grad(P[size_t(AB + 1)], x, y - 1, z - 1), grad(P[size_t(BB + 1)], x - 1, y - 1, z - 1))));
}

double CloudField::fbm(glm::dvec3 p, int octaves) const {
  p += offset_;
  double sum = 0.0, amp = 1.0, norm = 0.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * noise(p.x, p.y, p.z);
    norm += amp;
    amp *= 0.5;
    p = p * 2.03 + glm::dvec3(17.1, 31.7, 5.3);  // lacunarity ~2, shifted so octaves do not align
  }
  return sum / norm;
}

double CloudField::billow(glm::dvec3 p, int octaves) const {
  p += offset_;
  double sum = 0.0, amp = 1.0, norm = 0.0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * std::abs(noise(p.x, p.y, p.z));
    norm += amp;
    amp *= 0.5;
    p = p * 2.03 + glm::dvec3(17.1, 31.7, 5.3);
  }
  return std::min(1.0, 2.0 * sum / norm);  // |noise| averages ~0.25: scale to ~[0, 1]
}

// Cumulus: union of half-ellipsoids standing on y = 0 (flat base), displaced by billowy fBm
// (rounded lumps with creases: cauliflower heaps); the noise fades out towards the base.
float CloudField::cumulus(const glm::dvec3& p) const {
  const glm::dvec3& e = layout_.extent;
  const glm::dvec3 q(p.x / (0.5 * e.x), p.y / e.y, p.z / (0.5 * e.z));
  double s = -1e9;
  for (int l = 0; l < lobeCount_; ++l) {
    const glm::dvec3 d = (q - lobes_[size_t(l)].centre) / lobes_[size_t(l)].radius;
    s = std::max(s, 1.0 - glm::dot(d, d));
  }
  if (s < -0.3) return 0.0f;  // the noise term below is at most +0.2
  const double taper = smoothstep(0.0, 0.08, q.y);
  const double d = s - 0.08 + taper * 0.4 * (billow(p / 380.0, 5) - 0.5);
  if (d <= 0.0) return 0.0f;
  const double body = smoothstep(0.0, 0.12, d) * (0.7 + 0.3 * fbm(p / 140.0, 3));
  return float(std::clamp(body, 0.0, 1.0));
}

// Stratus: one flat-based layer whose top undulates gently, soft noisy edges, low density.
float CloudField::stratus(const glm::dvec3& p) const {
  const glm::dvec3& e = layout_.extent;
  const double u = p.x / (0.5 * e.x), w = p.z / (0.5 * e.z);
  const double r = std::pow(u * u * u * u + w * w * w * w, 0.25) + 0.1 * fbm(glm::dvec3(p.x, 0.0, p.z) / 900.0, 3);
  const double edge = 1.0 - smoothstep(0.72, 0.95, r);
  if (edge <= 0.0) return 0.0f;
  const double top = e.y * (0.62 + 0.3 * fbm(glm::dvec3(p.x, 1000.0, p.z) / 1800.0, 3));
  if (p.y >= top) return 0.0f;
  const double vertical = smoothstep(0.0, 0.35, 1.0 - p.y / top);
  const double body = 0.3 * edge * vertical * (0.65 + 0.35 * fbm(p / 450.0, 4));
  return float(std::clamp(body, 0.0, 1.0));
}

// Cirrus: thin sheets along the zero set of fBm stretched ~14x along the wind (+x), sheared so the
// fibres hook down-wind (fall streaks), in patches (a low-frequency coverage mask); density <= ~0.12.
float CloudField::cirrus(const glm::dvec3& p) const {
  const glm::dvec3& e = layout_.extent;
  const double u = p.x / (0.5 * e.x), w = p.z / (0.5 * e.z);
  const double edge = 1.0 - smoothstep(0.75, 0.97, std::sqrt(u * u + w * w));
  if (edge <= 0.0) return 0.0f;
  const double coverage = smoothstep(-0.15, 0.35, fbm(glm::dvec3(p.x / 3500.0, 3.7, p.z / 2000.0), 3));
  if (coverage <= 0.0) return 0.0f;
  const double h = p.y / e.y;
  const double vertical = 1.0 - smoothstep(0.5, 1.0, h + 0.3 * fbm(glm::dvec3(p.x / 1500.0, 9.1, p.z / 1500.0), 2));
  if (vertical <= 0.0) return 0.0f;
  const double xs = p.x - (1.0 - h) * e.y * 3.0;  // shear: lower parts trail down-wind
  const double n = fbm(glm::dvec3(xs / 2500.0, p.y / 160.0, p.z / 180.0), 3);
  const double fibre = smoothstep(0.78, 1.0, 1.0 - std::abs(n));
  if (fibre <= 0.0) return 0.0f;
  const double body = 0.12 * edge * coverage * vertical * fibre * (0.6 + 0.4 * noise(p.x / 300.0 + 0.5, p.y / 120.0, p.z / 200.0));
  return float(std::clamp(body, 0.0, 1.0));
}

// Cumulonimbus: a dense column (radius ~1.5 km, pinched a little above the base) that spreads into an
// anvil between 60% and 88% of the height, shifted down-wind (+x), flat anvil top at ~93% with an
// overshooting dome over the updraft; billowy fBm on the surface, fading at the base.
float CloudField::cumulonimbus(const glm::dvec3& p) const {
  const glm::dvec3& e = layout_.extent;
  const double h = p.y / e.y;
  const double anvil = smoothstep(0.6, 0.88, h);
  const double radius = 1500.0 - 250.0 * smoothstep(0.0, 0.35, h) + anvil * (2800.0 - 1250.0);
  const double cx = anvil * 400.0;
  const double r = std::hypot(p.x - cx, p.z);
  const double top = 0.93 + 0.05 * std::max(0.0, 1.0 - (r / 1200.0) * (r / 1200.0));
  const double s = std::min(1.0 - r / radius, (top - h) / 0.04);
  if (s < -0.25) return 0.0f;  // the noise term below is at most +0.22
  const double taper = smoothstep(0.0, 0.02, h);
  const double d = s - 0.03 + taper * 0.5 * (billow(p / 900.0, 5) - 0.55);
  if (d <= 0.0) return 0.0f;
  const double body = smoothstep(0.0, 0.1, d) * (0.8 + 0.2 * fbm(p / 300.0, 3));
  return float(std::clamp(body, 0.0, 1.0));
}

float CloudField::density(const glm::dvec3& p) const {
  const glm::dvec3& e = layout_.extent;
  if (p.y < 0.0 || p.y > e.y || std::abs(p.x) > 0.5 * e.x || std::abs(p.z) > 0.5 * e.z) return 0.0f;
  float v = 0.0f;
  switch (spec_.type) {
    case CloudType::Cumulus: v = cumulus(p); break;
    case CloudType::Stratus: v = stratus(p); break;
    case CloudType::Cirrus: v = cirrus(p); break;
    case CloudType::Cumulonimbus: v = cumulonimbus(p); break;
  }
  // Below 1/1000 a voxel adds nothing visible but mesh: such wisps are cut to 0 (inactive).
  return std::isfinite(v) && v >= 1e-3f ? std::min(v, 1.0f) : 0.0f;
}

glm::dvec3 CloudField::voxelCentre(int i, int j, int k) const {
  const double v = layout_.voxelSize;
  return {(i + 0.5) * v - 0.5 * layout_.dims.x * v, j * v, (k + 0.5) * v - 0.5 * layout_.dims.z * v};
}

float CloudField::densityAt(int i, int j, int k) const { return density(voxelCentre(i, j, k)); }

}  // namespace nebel
