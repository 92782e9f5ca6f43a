// The volumes' sun-space maps of optical depth (volume_shadow.h).
#include "optics/volume_shadow.h"

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace nebel {

glm::dvec3 VolumeShadowMap::mapCoordinates(const glm::dvec3& p) const {
  return {(glm::dot(p, u) - lo.x) / (hi.x - lo.x) * (res - 1), (glm::dot(p, v) - lo.y) / (hi.y - lo.y) * (res - 1),
          hi.z - glm::dot(p, s)};
}

double VolumeShadowMap::opticalDepth(const glm::dvec3& p) const {
  if (res < 2 || slices < 2) return 0.0;
  const glm::dvec3 c = mapCoordinates(p);
  const double last = double(res - 1);
  if (!(c.x >= 0.0 && c.x <= last && c.y >= 0.0 && c.y <= last)) return 0.0;  // no column meets the box
  const int i = std::min(int(c.x), res - 2), j = std::min(int(c.y), res - 2);
  const double fx = c.x - i, fy = c.y - j;
  auto bilinear = [&](auto at) {
    return (1 - fy) * ((1 - fx) * at(0, 0) + fx * at(1, 0)) + fy * ((1 - fx) * at(0, 1) + fx * at(1, 1));
  };
  // The extent at p bilinearly from the four columns around it (linear across columns wherever the box's
  // faces the columns cross are planes), p's place in it, and tau there trilinearly.
  auto column = [&](int di, int dj) { return size_t(i + di) + size_t(res) * size_t(j + dj); };
  const double tIn = bilinear([&](int di, int dj) { return double(extent[column(di, dj)].x); });
  const double tOut = bilinear([&](int di, int dj) { return double(extent[column(di, dj)].y); });
  const double f = tOut > tIn ? std::clamp((c.z - tIn) / (tOut - tIn), 0.0, 1.0) : (c.z >= tIn ? 1.0 : 0.0);
  const double z = f * (slices - 1);
  const int k = std::min(int(z), slices - 2);
  const double fz = z - k;
  const size_t plane = size_t(res) * size_t(res);
  auto slice = [&](int dk) {
    return bilinear([&](int di, int dj) { return double(tau[column(di, dj) + plane * size_t(k + dk)]); });
  };
  return (1 - fz) * slice(0) + fz * slice(1);
}

double VolumeShadowMap::total() const {
  double m = 0.0;
  const size_t plane = size_t(res) * size_t(res);
  for (size_t i = 0; i < plane && tau.size() >= plane; ++i) m = std::max(m, double(tau[tau.size() - plane + i]));
  return m;
}

double VolumeShadows::opticalDepth(const glm::dvec3& p, int skip) const {
  double t = 0.0;
  for (size_t m = 0; m < maps.size(); ++m)
    if (volume[m] != skip) t += maps[m].opticalDepth(p);
  return t;
}

size_t VolumeShadows::bytes() const {
  size_t b = 0;
  for (const VolumeShadowMap& m : maps) b += m.tau.size() * sizeof(float) + m.extent.size() * sizeof(glm::vec2);
  return b;
}

VolumeShadowMap buildVolumeShadowMap(const DensityGrid& grid, const std::function<double(float)>& rho,
                                     const glm::dvec3& sunDirection, int res, int slices) {
  VolumeShadowMap m;
  m.res = std::max(res, 2);
  m.slices = std::max(slices, 2);
  const double n = glm::length(sunDirection);
  m.s = n > 0.0 && std::isfinite(n) ? sunDirection / n : glm::dvec3(0.0, 1.0, 0.0);
  // The lattice box's corners.
  const glm::dvec3 top(glm::max(grid.dims - 1, glm::ivec3(0)));
  glm::dvec3 corners[8];
  for (int c = 0; c < 8; ++c)
    corners[c] = glm::dvec3(grid.worldFromLattice * glm::dvec4(c & 1 ? top.x : 0.0, c & 2 ? top.y : 0.0, c & 4 ? top.z : 0.0, 1.0));
  // The columns' axes (u, v) _|_ s: of the rotations of Frisvad's basis in steps of half a degree, the one
  // whose rectangle around the box's projection is the smallest, so that the columns cover the box and
  // not the empty corners of a rectangle around its slanted projection (a thin deck seen along a grazing
  // direction projects to a long narrow band: across it the columns are then res to the band's width).
  glm::dvec3 u0, v0;
  orthonormalBasis(m.s, u0, v0);
  double bestArea = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 180; ++a) {
    const double angle = a * std::numbers::pi / 360.0;  // [0, pi/2): a rectangle's symmetry
    const glm::dvec3 u = std::cos(angle) * u0 + std::sin(angle) * v0, v = glm::cross(m.s, u);
    glm::dvec2 lo(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const glm::dvec3& w : corners) {
      const glm::dvec2 q(glm::dot(w, u), glm::dot(w, v));
      lo = glm::min(lo, q), hi = glm::max(hi, q);
    }
    const double area = (hi.x - lo.x) * (hi.y - lo.y);
    if (area < bestArea * (1.0 - 1e-9)) bestArea = area, m.u = u, m.v = v;
  }
  // The box's corners in (u, v, s).
  m.lo = glm::dvec3(std::numeric_limits<double>::infinity());
  m.hi = -m.lo;
  for (const glm::dvec3& w : corners) {
    const glm::dvec3 q(glm::dot(w, m.u), glm::dot(w, m.v), glm::dot(w, m.s));
    m.lo = glm::min(m.lo, q);
    m.hi = glm::max(m.hi, q);
  }
  // A flat box (one lattice layer) still spans a little on every axis.
  for (int a = 0; a < 3; ++a) {
    const double pad = 1e-9 * (1.0 + std::abs(m.lo[a]) + std::abs(m.hi[a]));
    if (!(m.hi[a] - m.lo[a] > pad)) m.lo[a] -= pad, m.hi[a] += pad;
  }
  const glm::dmat4 latticeFromWorld = glm::inverse(grid.worldFromLattice);
  const glm::dvec3 d = glm::dmat3(latticeFromWorld) * (-m.s);  // lattice units per metre, away from the sun
  const double dmax = std::max({std::abs(d.x), std::abs(d.y), std::abs(d.z)});
  const double maxStep = dmax > 0.0 ? 0.5 / dmax : 1.0;       // half a voxel along the dominant axis, metres
  const double depth = m.hi.z - m.lo.z;
  const size_t plane = size_t(m.res) * size_t(m.res);
  m.tau.assign(plane * size_t(m.slices), 0.0f);
  m.extent.assign(plane, glm::vec2(0.0f));
  std::vector<char> meets(plane, 0);
  const glm::ivec3 dims = grid.dims;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, plane, 64), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t c = r.begin(); c != r.end(); ++c) {
      const int i = int(c % size_t(m.res)), j = int(c / size_t(m.res));
      const double cu = m.lo.x + (m.hi.x - m.lo.x) * i / (m.res - 1), cv = m.lo.y + (m.hi.y - m.lo.y) * j / (m.res - 1);
      // The column from the sun's side: x(t) = start + t d (lattice), t in metres from the plane s = hi.z.
      const glm::dvec3 start(latticeFromWorld * glm::dvec4(cu * m.u + cv * m.v + m.hi.z * m.s, 1.0));
      // Its part inside the lattice box: [tIn, tOut].
      double tIn = 0.0, tOut = depth;
      for (int a = 0; a < 3; ++a) {
        const double hiA = double(dims[a] - 1);
        if (std::abs(d[a]) < 1e-300) {
          if (start[a] < -1e-9 || start[a] > hiA + 1e-9) tOut = -1.0;
          continue;
        }
        double t0 = (0.0 - start[a]) / d[a], t1 = (hiA - start[a]) / d[a];
        if (t0 > t1) std::swap(t0, t1);
        tIn = std::max(tIn, t0);
        tOut = std::min(tOut, t1);
      }
      if (!(tOut > tIn)) continue;  // misses the box: tau 0, the extent its neighbours' (below)
      meets[c] = 1;
      m.extent[c] = glm::vec2(float(tIn), float(tOut));
      const double sliceLength = (tOut - tIn) / (m.slices - 1);
      const int sub = std::max(1, int(std::ceil(sliceLength / maxStep - 1e-9)));
      const double h = sliceLength / sub;
      double tau = 0.0;
      for (int k = 1; k < m.slices; ++k) {
        const double a = tIn + (k - 1) * sliceLength;
        double sum = 0.0;
        for (int q = 0; q < sub; ++q) sum += rho(float(grid.sampleKuhn(start + (a + (q + 0.5) * h) * d)));
        tau += sum * h;
        m.tau[c + plane * size_t(k)] = float(tau);
      }
    }
  });
  // The columns that miss the box take the mean extent of their neighbours that have one, ring by ring.
  std::vector<char> known = meets;
  const bool any = std::find(known.begin(), known.end(), char(1)) != known.end();
  for (bool grew = any; grew;) {
    grew = false;
    std::vector<char> next = known;
    for (size_t c = 0; c < plane; ++c) {
      if (known[c]) continue;
      const int i = int(c % size_t(m.res)), j = int(c / size_t(m.res));
      glm::dvec2 sum(0.0);
      int count = 0;
      const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
      for (int q = 0; q < 4; ++q) {
        const int x = i + di[q], y = j + dj[q];
        if (x < 0 || y < 0 || x >= m.res || y >= m.res) continue;
        const size_t e = size_t(x) + size_t(m.res) * size_t(y);
        if (known[e]) sum += glm::dvec2(m.extent[e]), ++count;
      }
      if (count == 0) continue;
      m.extent[c] = glm::vec2(sum / double(count));
      next[c] = 1;
      grew = true;
    }
    known.swap(next);
  }
  if (!any) std::fill(m.extent.begin(), m.extent.end(), glm::vec2(0.0f, float(depth)));
  return m;
}

double SkyShadows::visibility(const glm::dvec3& p) const {
  if (empty()) return 1.0;
  double occluded = 0.0;
  for (size_t k = 0; k < along.size(); ++k) occluded += weights[k] * -std::expm1(-along[k].opticalDepth(p));
  return 1.0 - occluded;
}

size_t SkyShadows::bytes() const {
  size_t b = 0;
  for (const VolumeShadows& v : along) b += v.bytes();
  return b;
}

double SkyVisibilityGrid::at(double x, double z) const {
  if (empty()) return 1.0;
  const double gi = (x - origin.x) / spacing.x, gj = (z - origin.y) / spacing.y, last = double(size - 1);
  if (!(gi >= 0.0 && gi <= last && gj >= 0.0 && gj <= last)) return 1.0;
  const int i = std::min(int(gi), size - 2), j = std::min(int(gj), size - 2);
  const double fx = gi - i, fz = gj - j;
  auto V = [&](int a, int b) { return double(texels[size_t(b) * size_t(size) + size_t(a)]); };
  return (1 - fz) * ((1 - fx) * V(i, j) + fx * V(i + 1, j)) + fz * ((1 - fx) * V(i, j + 1) + fx * V(i + 1, j + 1));
}

int skyVisibilityGridSize(const QualityDesc& quality) { return std::clamp(8 * quality.skyMap, 2, 4096); }

SkyVisibilityGrid skyVisibilityGrid(const SkyShadows& sky, const std::vector<LatticeMesh>& meshes, double lowest,
                                    const std::function<double(double, double)>& height, int size) {
  SkyVisibilityGrid out;
  if (sky.empty() || size < 2) return out;
  // Where a ray from a surface point at height >= lowest along w_k can meet a volume's box: the box's
  // own (x, z) extent and its projection along -w_k onto y = lowest (the shadow volume's sections at
  // every height lie between the two).
  glm::dvec2 lo(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int v : sky.along.front().volume) {
    const LatticeMesh& m = meshes[size_t(v)];
    const glm::dvec3 top(glm::max(m.vertexDims - 1, glm::ivec3(0)));
    for (int c = 0; c < 8; ++c) {
      const glm::dvec3 p(m.worldFromLattice * glm::dvec4(c & 1 ? top.x : 0.0, c & 2 ? top.y : 0.0, c & 4 ? top.z : 0.0, 1.0));
      lo = glm::min(lo, glm::dvec2(p.x, p.z)), hi = glm::max(hi, glm::dvec2(p.x, p.z));
      for (const glm::dvec3& w : sky.directions) {
        const double t = std::max(p.y - lowest, 0.0) / w.y;
        const glm::dvec2 q(p.x - t * w.x, p.z - t * w.z);
        lo = glm::min(lo, q), hi = glm::max(hi, q);
      }
    }
  }
  if (!(hi.x > lo.x)) hi.x = lo.x + 1.0;
  if (!(hi.y > lo.y)) hi.y = lo.y + 1.0;
  out.size = size;
  out.origin = lo;
  out.spacing = (hi - lo) / double(size - 1);
  out.texels.assign(size_t(size) * size_t(size), 1.0f);
  tbb::parallel_for(0, size, [&](int j) {
    for (int i = 0; i < size; ++i) {
      const double x = out.origin.x + i * out.spacing.x, z = out.origin.y + j * out.spacing.y;
      out.texels[size_t(j) * size_t(size) + size_t(i)] = float(sky.visibility({x, height(x, z), z}));
    }
  });
  return out;
}

bool sceneHasVolumeShadows(const SceneDesc& scene) {
  return scene.sun.enabled && scene.quality.shadowMap >= 2 && !scene.volumes.empty() &&
         (scene.terrain.enabled || scene.ground.enabled || scene.volumes.size() > 1);
}

bool sceneHasSkyShadows(const SceneDesc& scene) {
  return scene.ambient != glm::vec3(0.0f) && scene.quality.skyMap >= 2 && !scene.volumes.empty() &&
         (scene.terrain.enabled || scene.ground.enabled || scene.volumes.size() > 1);
}

namespace {

// The maps of the scene's volumes that take light, along `direction`, res x res columns.
VolumeShadows buildMaps(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, size_t maxMaps,
                        const glm::dvec3& direction, int res, std::vector<std::string>* notices, const char* what,
                        const char* effect) {
  VolumeShadows out;
  for (size_t i = 0; i < meshes.size() && i < scene.volumes.size(); ++i) {
    const VolumeDesc& desc = scene.volumes[i];
    const bool cloud = desc.optics == VolumeOptics::Cloud;
    if (cloud ? !(desc.cloudExtinction > 0.0) : !(desc.absorption.maxValue() > 0.0f)) continue;
    if (meshes[i].values.empty()) continue;
    if (out.maps.size() == maxMaps) {
      if (notices)
        notices->push_back(fmt::format("volumes.{}: beyond the {} volumes the {} maps hold: it {}", i, maxMaps, what, effect));
      continue;
    }
    const DensityGrid grid = denseGridOf(meshes[i]);
    std::function<double(float)> rho;
    if (cloud) {
      const double k = desc.cloudExtinction;
      rho = [k](float f) { return f > 0.0f ? k * double(f) : 0.0; };
    } else {
      const TransferScalar& a = desc.absorption;
      rho = [&a](float f) { return std::max(0.0, double(a.eval(f))); };
    }
    out.maps.push_back(buildVolumeShadowMap(grid, rho, direction, res, scene.quality.shadowSlices));
    out.volume.push_back(int(i));
  }
  return out;
}

}  // namespace

VolumeShadows buildVolumeShadows(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, size_t maxMaps,
                                 std::vector<std::string>* notices) {
  if (!sceneHasVolumeShadows(scene)) return {};
  return buildMaps(scene, meshes, maxMaps, glm::dvec3(scene.sun.direction), scene.quality.shadowMap, notices, "shadow", "casts no shadow");
}

SkyShadows buildSkyShadows(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, int directions,
                           size_t maxVolumes, std::vector<std::string>* notices) {
  SkyShadows out;
  if (!sceneHasSkyShadows(scene) || directions < 1) return out;
  out.directions = skyDirections(directions);
  double sum = 0.0;
  for (const glm::dvec3& w : out.directions) sum += w.y;
  for (const glm::dvec3& w : out.directions) out.weights.push_back(w.y / sum);
  for (size_t k = 0; k < out.directions.size(); ++k)  // the notices once (the same volumes each time)
    out.along.push_back(buildMaps(scene, meshes, maxVolumes, out.directions[k], scene.quality.skyMap,
                                  k == 0 ? notices : nullptr, "sky", "occludes no sky"));
  return out;
}

}  // namespace nebel
