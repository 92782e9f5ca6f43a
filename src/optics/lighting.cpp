// Cloud lighting on the CPU (model and march: lighting.h; GPU twin: glsl/radiance.comp).
#include "optics/lighting.h"

#include "optics/grid_sampler.h"
#include "optics/volume_shadow.h"
#include "optics/walks.h"
#include "terrain/sun_horizon.h"
#include "volume/kuhn.h"

#include "core/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace nebel {
namespace {

glm::dvec3 sunDir(const LightingParams& p) {
  glm::dvec3 d(p.sunDirection);
  const double n = glm::length(d);
  return n > 0.0 && std::isfinite(n) ? d / n : glm::dvec3(0.0, 1.0, 0.0);
}

// M(tau) per channel (lighting.h) for one vertex: the octave weights (b albedo W)^n depend on the vertex
// (W), the extinction factors a^n do not.
struct Octaves {
  int n = 1;
  double a[16];
  glm::dvec3 bAlbedo;
  double scale = 1.0;  // octaveDepthScale: the octaves n >= 1 see s tau
  explicit Octaves(const LightingParams& p) {
    n = std::clamp(p.octaves, 1, 16);
    bAlbedo = p.octaveContribution * glm::dvec3(p.albedo);
    scale = octaveDepthScale(p.phase);
    a[0] = 1.0;
    double an = 1.0;
    for (int k = 1; k < n; ++k) an *= p.octaveExtinction, a[k] = an * scale;
  }
  // Beyond this depth every term is below 1e-6 x its tau = 0 value (a^(N-1) s tau > 13.8).
  double maxDepth() const { return std::min(kLightingMaxDepth / std::min(scale, 1.0), 13.9 / a[n - 1]); }
  double escapeMaxDepth() const { return kEscapeMaxDepth / std::min(scale, 1.0); }
};

// The octaves at one vertex: c[k] = (b albedo W)^k.
struct VertexOctaves {
  const Octaves& o;
  glm::dvec3 c[16];
  VertexOctaves(const Octaves& oct, double w) : o(oct) {
    c[0] = glm::dvec3(1.0);
    for (int k = 1; k < o.n; ++k) c[k] = c[k - 1] * (w * o.bAlbedo);
  }
  // The exponentials in float (the GPU's precision; 12 octaves x (1 + K) of them per vertex).
  glm::dvec3 eval(double tau) const {
    const float t = float(tau);
    glm::dvec3 m(std::exp(-t));
    for (int k = 1; k < o.n; ++k) m += c[k] * double(std::exp(-float(o.a[k]) * t));
    return m;
  }
};

}  // namespace

// Frisvad, "Building an Orthonormal Basis from a 3D Unit Vector Without Normalization", JGT 16(3), 2012,
// with y (up) as the pole: (u, v, s) orthonormal, continuous in s except near s = -y (a sun straight
// below), where a fixed basis takes over.
void orthonormalBasis(const glm::dvec3& s, glm::dvec3& u, glm::dvec3& v) {
  if (s.y < -0.9999999) {
    u = glm::dvec3(1.0, 0.0, 0.0);
    v = glm::dvec3(0.0, 0.0, 1.0);
    return;
  }
  const double a = 1.0 / (1.0 + s.y), b = -s.x * s.z * a;
  u = glm::dvec3(1.0 - s.x * s.x * a, -s.x, b);
  v = glm::dvec3(b, -s.z, 1.0 - s.z * s.z * a);
}


LightingParams lightingFromScene(const SceneDesc& scene, double extinctionPerDensity) {
  LightingParams p;
  p.sunDirection = scene.sun.direction;
  p.sunRadiance = scene.sun.enabled ? scene.sun.color * scene.sun.intensity : glm::vec3(0.0f);
  p.ambient = scene.ambient;
  p.extinctionPerDensity = extinctionPerDensity;
  return p;
}

LightingParams cloudLighting(const SceneDesc& scene, const VolumeDesc& volume) {
  LightingParams p = lightingFromScene(scene, volume.cloudExtinction);
  p.albedo = volume.albedo;
  p.phase = volume.phase;
  p.walkPaths = scene.quality.walks;
  p.walkDevice = scene.quality.walkDevice;
  // A forward (or any non-isotropic) phase: the multiply scattered light towards the scene's camera.
  p.walkTowardsEye = p.walkPaths > 0 && !p.phase.isotropic();
  p.walkEye = scene.camera.position;
  return p;
}

double phase4pi(const PhaseDesc& phase, double mu) {
  auto hg = [mu](double g) { const double d = 1.0 + g * g - 2.0 * g * mu; return (1.0 - g * g) / (d * std::sqrt(d)); };
  switch (phase.type) {
    case PhaseType::Isotropic: return 1.0;
    case PhaseType::HenyeyGreenstein: return hg(phase.gForward);
    case PhaseType::TwoLobe: return phase.weight * hg(phase.gForward) + (1.0 - phase.weight) * hg(phase.gBack);
  }
  return 1.0;
}

double octaveDepthScale(const PhaseDesc& phase) {
  const double mean = phase.type == PhaseType::HenyeyGreenstein ? phase.gForward
                      : phase.type == PhaseType::TwoLobe        ? phase.weight * phase.gForward + (1.0 - phase.weight) * phase.gBack
                                                                : 0.0;
  return std::clamp(1.0 - mean, 0.01, 1.99);
}

double phase4piMax(const PhaseDesc& phase) {
  // HG(g) peaks at mu = sign(g): (1 + |g|) / (1 - |g|)^2; the two-lobe mix is at most its lobes' peaks'
  // sum (they peak at opposite ends when g_forward and g_back differ in sign).
  auto peak = [](double g) { const double a = std::abs(g); return (1.0 + a) / ((1.0 - a) * (1.0 - a)); };
  switch (phase.type) {
    case PhaseType::Isotropic: return 1.0;
    case PhaseType::HenyeyGreenstein: return peak(phase.gForward);
    case PhaseType::TwoLobe: return std::max({phase4pi(phase, 1.0), phase4pi(phase, -1.0),
                                              phase.weight * peak(phase.gForward) + (1.0 - phase.weight) * peak(phase.gBack)});
  }
  return 1.0;
}

double radianceUpperBound(const LightingParams& params) {
  double bound = 0.0;
  for (int c = 0; c < 3; ++c) {
    double m = 1.0, term = 1.0;
    for (int n = 1; n < (params.walkPaths > 0 ? 1 : params.octaves); ++n) {
      term *= params.octaveContribution * double(params.albedo[c]);
      m += term;
    }
    bound = std::max(bound, (0.25 * double(params.sunRadiance[c]) + 0.5 * double(params.ambient[c])) * m +
                                0.25 * double(params.sunRadiance[c]) * (phase4piMax(params.phase) - 1.0));
  }
  return bound;
}

double DensityGrid::sample(const glm::dvec3& p) const {
  return trilinearFieldAt(dims, p, [&](glm::ivec3 q) { return at(q.x, q.y, q.z); });
}

double DensityGrid::sampleKuhn(const glm::dvec3& p) const {
  return kuhnFieldAt(dims, p, [&](glm::ivec3 q) { return at(q.x, q.y, q.z); });
}

DensityGrid denseGridOf(const LatticeMesh& mesh) {
  DensityGrid g;
  g.dims = glm::max(mesh.vertexDims, glm::ivec3(1));
  g.worldFromLattice = mesh.worldFromLattice;
  const size_t n = size_t(g.dims.x) * size_t(g.dims.y) * size_t(g.dims.z);
  if (n > (size_t(1) << 30))
    fail("lighting: the lattice bbox {}x{}x{} is too large for the dense density grid (2^30 points at most)", g.dims.x,
         g.dims.y, g.dims.z);
  g.values.assign(n, 0.0f);
  for (size_t v = 0; v < mesh.values.size(); ++v) {
    const glm::ivec3 p = mesh.vertexLattice[v];
    NEBEL_CHECK(p.x >= 0 && p.y >= 0 && p.z >= 0 && p.x < g.dims.x && p.y < g.dims.y && p.z < g.dims.z,
                "vertex {} at ({}, {}, {}) outside the bbox", v, p.x, p.y, p.z);
    const float f = mesh.values[v];
    g.values[size_t(p.x) + size_t(g.dims.x) * (size_t(p.y) + size_t(g.dims.y) * size_t(p.z))] =
        std::isfinite(f) && f > 0.0f ? f : 0.0f;
  }
  return g;
}

namespace {

double march(const DensityGrid& grid, const FastSampler& sampler, const glm::dmat3& latticeFromWorld,
             const glm::dvec3& p, const glm::dvec3& dirWorld, double stepVoxels, int maxSteps, double scale,
             double maxDepth) {
  const glm::dvec3 d = latticeFromWorld * dirWorld;  // lattice units per metre
  // Clip to the bbox [0, dims - 1]: exit parameter (metres).
  // An axis the ray all but parallels (below 1e-5 of the largest component: a sun a rounding off the
  // vertical, the escape ring's float directions on the GPU) does not clip it: a vertex on the box's
  // face there keeps its ray inside (it drifts 1e-5 of a voxel per voxel across it: the clamped sample).
  double tExit = std::numeric_limits<double>::infinity();
  const double dmax = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
  for (int a = 0; a < 3; ++a) {
    const double da = std::abs(d[a]) > 1e-5 * dmax ? d[a] : 0.0;
    if (da > 0.0) tExit = std::min(tExit, (double(grid.dims[a] - 1) - p[a]) / da);
    else if (da < 0.0) tExit = std::min(tExit, -p[a] / da);
  }
  if (!(dmax > 0.0) || !(tExit > 0.0) || !std::isfinite(tExit)) return 0.0;
  const double dt = std::max(stepVoxels, 1e-3) / dmax;
  const int full = std::min(maxSteps, int(std::floor(tExit / dt)));
  // Full steps: midpoints p + (k + 1/2) dt d, summed in float per step, in double overall.
  const float px = float(p.x), py = float(p.y), pz = float(p.z);
  const float sx = float(dt * d.x), sy = float(dt * d.y), sz = float(dt * d.z);
  const double perSample = scale * dt;
  double tau = 0.0;
  int k = 0;
  for (; k < full; ++k) {
    const float h = float(k) + 0.5f;
    tau += perSample * double(sampler(px + h * sx, py + h * sy, pz + h * sz));
    if (tau > maxDepth) return tau;
  }
  // The partial last step [full dt, tExit].
  if (k < maxSteps) {
    const double ta = k * dt, len = tExit - ta;
    if (len > 1e-12 * dt) {
      const double tm = ta + 0.5 * len;
      tau += scale * len * double(sampler(float(p.x + tm * d.x), float(p.y + tm * d.y), float(p.z + tm * d.z)));
    }
  }
  return tau;
}

}  // namespace

double marchOpticalDepth(const DensityGrid& grid, const glm::dmat3& latticeFromWorld, const glm::dvec3& p,
                         const glm::dvec3& dirWorld, const LightingParams& params, double maxDepth) {
  return march(grid, FastSampler(grid), latticeFromWorld, p, dirWorld, params.stepVoxels, params.marchSteps,
               params.extinctionPerDensity, maxDepth);
}

std::vector<glm::dvec3> escapeDirections(const glm::dvec3& s, int ring) {
  glm::dvec3 u, v;
  orthonormalBasis(s, u, v);
  std::vector<glm::dvec3> dirs{s, -s};
  for (int j = 0; j < ring; ++j) {
    const double phi = 2.0 * std::numbers::pi * j / ring;
    dirs.push_back(std::cos(phi) * u + std::sin(phi) * v);
  }
  return dirs;
}

std::vector<glm::dvec3> skyDirections(int k) {
  std::vector<glm::dvec3> dirs;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < k; ++i) {
    const double c = 1.0 - (i + 0.5) / k, s = std::sqrt(std::max(0.0, 1.0 - c * c)), phi = i * golden;
    dirs.push_back({s * std::cos(phi), c, s * std::sin(phi)});
  }
  return dirs;
}

namespace {

struct Prepared {
  glm::dmat3 latticeFromWorld;
  glm::dvec3 sun;
  glm::dvec3 sunTerm;  // E / (4 pi) = sunRadiance / 4
  glm::dvec3 skyTerm;  // ambient / 2
  std::vector<glm::dvec3> sky;
  std::vector<glm::dvec3> escape;  // -s, then the ring (+s is the sun ray itself)
  Octaves oct;
  FastSampler sampler;
  int outsideStride;  // depthOutsideStride
  Prepared(const DensityGrid& g, const LightingParams& p)
      : latticeFromWorld(glm::inverse(glm::dmat3(g.worldFromLattice))),
        sun(sunDir(p)),
        sunTerm(0.25 * glm::dvec3(p.sunRadiance)),
        skyTerm(0.5 * glm::dvec3(p.ambient)),
        sky(skyDirections(std::max(p.skyDirections, 0))),
        oct(p),
        sampler(g),
        outsideStride(depthOutsideStride(p)) {
    escape = escapeDirections(sun, std::max(p.escapeRing, 0));
    escape.erase(escape.begin());
  }
};

// 1 - exp(-tau) in float without cancellation for small tau (the shader's oneMinusExp).
double oneMinusExp(double tau) {
  const float t = float(tau);
  return t < 1e-3f ? double(t * (1.0f - 0.5f * t)) : double(1.0f - std::exp(-t));
}

// W = 1 - P, P the mean of exp(-tau_j) over the escape directions; tauS is the sun ray's depth.
double scatterAgain(const DensityGrid& grid, const Prepared& pr, const glm::dvec3& p, const LightingParams& params,
                    double tauS) {
  const double coarse = params.stepVoxels * params.escapeStepFactor, k = params.extinctionPerDensity;
  const double s = pr.oct.scale;  // W is the octaves' weight: their depths
  double w = oneMinusExp(s * tauS);
  for (const glm::dvec3& dir : pr.escape)
    w += oneMinusExp(s * march(grid, pr.sampler, pr.latticeFromWorld, p, dir, coarse, params.marchSteps, k, pr.oct.escapeMaxDepth()));
  return w / double(pr.escape.size() + 1);
}

glm::vec3 radianceAt(const DensityGrid& grid, const Prepared& pr, const glm::dvec3& p, const LightingParams& params,
                     float* sunTransmittance = nullptr) {
  const double maxDepth = pr.oct.maxDepth(), k = params.extinctionPerDensity;
  const glm::dmat3& L = pr.latticeFromWorld;
  const double tauS = march(grid, pr.sampler, L, p, pr.sun, params.stepVoxels, params.marchSteps, k, maxDepth);
  // Single scattering only: no escape rays.
  const VertexOctaves oct(pr.oct, pr.oct.n > 1 ? scatterAgain(grid, pr, p, params, tauS) : 0.0);
  glm::dvec3 g(0.0);
  // What lies outside the lattice (radiance.comp binding 4): the sun's depth, then the sky's per direction.
  // The sums in float, as the shader adds its float binding 4.
  float outside[1 + kMaxSkyDirectionsOutside] = {};
  const int stride = pr.outsideStride;
  if (stride > 0) depthsOutside(params, stride, glm::dvec3(grid.worldFromLattice * glm::dvec4(p, 1.0)), outside);
  if (pr.sunTerm != glm::dvec3(0.0) || sunTransmittance) {
    const float tauSun = float(tauS) + outside[0];
    if (pr.sunTerm != glm::dvec3(0.0)) g += pr.sunTerm * oct.eval(double(tauSun));
    if (sunTransmittance) *sunTransmittance = std::exp(-tauSun);
  }
  if (pr.skyTerm != glm::dvec3(0.0)) {
    glm::dvec3 m(0.0);
    if (pr.sky.empty()) {
      m = oct.eval(0.0);
    } else {
      const double coarse = params.stepVoxels * params.skyStepFactor;
      for (size_t i = 0; i < pr.sky.size(); ++i) {
        const double tau = march(grid, pr.sampler, L, p, pr.sky[i], coarse, params.marchSteps, k, maxDepth);
        m += oct.eval(stride > 1 ? double(float(tau) + outside[1 + i]) : tau);
      }
      m /= double(pr.sky.size());
    }
    g += pr.skyTerm * m;
  }
  return glm::vec3(g);
}

}  // namespace

double sunDepthOutside(const LightingParams& params, const glm::dvec3& p) {
  if (params.terrainShadow && !params.terrainShadow->lit(p)) return kBehindTerrain;
  return params.volumeShadows ? params.volumeShadows->opticalDepth(p, params.shadowSelf) : 0.0;
}

bool hasSkyDepthOutside(const LightingParams& params) {
  const SkyShadows* sky = params.skyShadows;
  if (!sky || sky->empty() || params.ambient == glm::vec3(0.0f)) return false;
  if (params.skyDirections < 1 || params.skyDirections > kMaxSkyDirectionsOutside ||
      sky->directions.size() != size_t(params.skyDirections))
    return false;
  for (int v : sky->along.front().volume)
    if (v != params.shadowSelf) return true;
  return false;
}

int depthOutsideStride(const LightingParams& params) {
  const bool sun = params.sunRadiance != glm::vec3(0.0f) && hasSunDepthOutside(params);
  if (hasSkyDepthOutside(params)) return 1 + params.skyDirections;
  return sun ? 1 : 0;
}

void depthsOutside(const LightingParams& params, int stride, const glm::dvec3& p, float* out) {
  if (stride == 0) return;
  out[0] = params.sunRadiance != glm::vec3(0.0f) ? float(sunDepthOutside(params, p)) : 0.0f;
  for (int i = 1; i < stride; ++i) out[i] = float(params.skyShadows->opticalDepth(size_t(i - 1), p, params.shadowSelf));
}

bool hasSunDepthOutside(const LightingParams& params) {
  if (params.terrainShadow && !params.terrainShadow->empty()) return true;
  if (!params.volumeShadows) return false;
  for (int v : params.volumeShadows->volume)
    if (v != params.shadowSelf) return true;
  return false;
}

double scatterAgainProbability(const DensityGrid& grid, const glm::dvec3& p, const LightingParams& params) {
  const Prepared pr(grid, params);
  const double tauS = march(grid, pr.sampler, pr.latticeFromWorld, p, pr.sun, params.stepVoxels, params.marchSteps,
                            params.extinctionPerDensity, pr.oct.maxDepth());
  return scatterAgain(grid, pr, p, params, tauS);
}

glm::vec3 vertexRadianceAt(const DensityGrid& grid, const glm::dvec3& p, const LightingParams& params) {
  const Prepared pr(grid, params);
  return radianceAt(grid, pr, p, params);
}

LightingParams deterministicPart(const LightingParams& params) {
  LightingParams p = params;
  if (p.walkPaths > 0) p.octaves = 1;  // the walks are the multiply scattered light
  return p;
}

std::vector<glm::vec3> computeVertexRadiance(const LatticeMesh& mesh, const LightingParams& params,
                                             std::vector<float>& sunTransmittance, WalkStats* walkStats) {
  std::vector<glm::vec3> out(mesh.values.size());
  sunTransmittance.assign(mesh.values.size(), 1.0f);
  if (out.empty()) return out;
  const DensityGrid grid = denseGridOf(mesh);
  const LightingParams single = deterministicPart(params);
  const Prepared pr(grid, single);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, out.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t v = r.begin(); v != r.end(); ++v)
      out[v] = radianceAt(grid, pr, glm::dvec3(mesh.vertexLattice[v]), single, &sunTransmittance[v]);
  });
  const std::vector<glm::vec3> walks = multipleScatteringWalks(grid, params, walkStats);
  if (!walks.empty())
    for (size_t v = 0; v < out.size(); ++v) out[v] += walks[grid.index(mesh.vertexLattice[v])];
  return out;
}

std::vector<glm::vec3> computeVertexRadiance(const LatticeMesh& mesh, const LightingParams& params) {
  std::vector<float> sunTransmittance;
  return computeVertexRadiance(mesh, params, sunTransmittance, nullptr);
}

std::vector<glm::vec3> computeGridRadiance(const DensityGrid& grid, const LightingParams& params) {
  std::vector<glm::vec3> out(grid.values.size());
  if (out.empty()) return out;
  const LightingParams single = deterministicPart(params);
  const Prepared pr(grid, single);
  const size_t nx = size_t(grid.dims.x), nxy = nx * size_t(grid.dims.y);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, out.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const glm::dvec3 p(double(i % nx), double((i % nxy) / nx), double(i / nxy));
      out[i] = radianceAt(grid, pr, p, single);
    }
  });
  const std::vector<glm::vec3> walks = multipleScatteringWalks(grid, params);
  for (size_t i = 0; i < walks.size(); ++i) out[i] += walks[i];
  return out;
}

GpuLightingUniforms packLightingUniforms(const LatticeMesh& mesh, const LightingParams& p) {
  GpuLightingUniforms u{};
  u.latticeFromRel = glm::mat4(glm::mat3(glm::inverse(glm::dmat3(mesh.worldFromLattice))));
  u.sunDirection = glm::vec4(glm::vec3(sunDir(p)), float(p.extinctionPerDensity));
  u.sunRadiance = glm::vec4(0.25f * p.sunRadiance, float(p.stepVoxels));
  u.ambient = glm::vec4(0.5f * p.ambient, float(p.octaveExtinction));
  u.albedo = glm::vec4(p.albedo, float(p.octaveContribution));
  u.vertexDims = glm::ivec4(glm::max(mesh.vertexDims, glm::ivec3(1)), int(mesh.values.size()));
  u.counts = glm::ivec4(p.walkPaths > 0 ? 1 : std::clamp(p.octaves, 1, 16), std::max(p.skyDirections, 0), p.marchSteps,
                        std::max(p.escapeRing, 0));
  u.coarse = glm::vec4(float(p.stepVoxels * p.skyStepFactor), float(kEscapeMaxDepth), float(p.stepVoxels * p.escapeStepFactor),
                       0.0f);
  glm::dvec3 eu, ev;
  orthonormalBasis(sunDir(p), eu, ev);
  u.escapeU = glm::vec4(glm::vec3(eu), float(octaveDepthScale(p.phase)));
  u.escapeV = glm::vec4(glm::vec3(ev), 0.0f);
  return u;
}

}  // namespace nebel
