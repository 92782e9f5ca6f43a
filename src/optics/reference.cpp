// The CPU reference renderer (see reference.h): one atmosphere along every ray.
#include "optics/reference.h"

#include "core/error.h"
#include "optics/bvh.h"
#include "optics/lighting.h"
#include "optics/shading.h"
#include "terrain/fog_prisms.h"
#include "terrain/sun_horizon.h"
#include "terrain/terrain_data.h"
#include "volume/kuhn.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace nebel {
namespace {

// 8-point Gauss-Legendre on [-1, 1]: nodes +-x[i], weights w[i] (segment.cpp's kGl).
constexpr double kGlX[4] = {0.1834346424956498049, 0.5255324099163289858, 0.7966664774136267396,
                            0.9602898564975362317};
constexpr double kGlW[4] = {0.3626837833783619830, 0.3137066458778872873, 0.2223810344533744706,
                            0.1012285362903762592};

// Beyond this optical depth in every channel nothing behind shows in double (exp(-745) is the least
// subnormal; the margin covers emission ratios up to e^55 between front and back).
constexpr double kOpaqueDepth = 800.0;
// The most sub-intervals of one smooth stretch: far beyond what depth or haze ask on any sane scene
// (the depth criterion stops at kOpaqueDepth / 0.25 = 3200 before the rest is invisible).
constexpr double kMaxSubIntervals = 1 << 20;

// (1 - exp(-x)) / x, 1 at 0; without cancellation near 0 (expm1).
double depthFactor(double x) { return x == 0.0 ? 1.0 : -std::expm1(-x) / x; }

double minOf(const glm::dvec3& v) { return std::min({v.x, v.y, v.z}); }
double maxOf(const glm::dvec3& v) { return std::max({v.x, v.y, v.z}); }

// 1 - mean(T) over the channels; alphaFromTau itself when they agree (volumes and fog: bit for bit).
double alphaOf(const glm::dvec3& tau) {
  if (tau.x == tau.y && tau.y == tau.z) return alphaFromTau(tau.x);
  return (alphaFromTau(tau.x) + alphaFromTau(tau.y) + alphaFromTau(tau.z)) / 3.0;
}

double srgbToLinear(uint8_t v) {
  const double c = v / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// A prism's 5 bounding planes (fog_prisms.cpp writePrisms, in double, world space): bottom, top, the 3
// walls; each as (n, p) with x inside where dot(n, x - p) <= 0; n = 0: a degenerate face, no bound.
struct PrismPlanesD {
  glm::dvec3 n[5], p[5];
};

PrismPlanesD prismPlanes(const glm::dvec3 lo[3], const glm::dvec3 hi[3]) {
  const glm::dvec3 up(0.0, 1.0, 0.0);
  PrismPlanesD P;
  glm::dvec3 nb = glm::cross(lo[1] - lo[0], lo[2] - lo[0]);
  if (nb.y > 0) nb = -nb;
  glm::dvec3 nt = glm::cross(hi[1] - hi[0], hi[2] - hi[0]);
  if (nt.y < 0) nt = -nt;
  P.n[0] = nb, P.p[0] = lo[0];
  P.n[1] = nt, P.p[1] = hi[0];
  for (int k = 0; k < 3; ++k) {
    const glm::dvec3 e = lo[(k + 1) % 3] - lo[k];
    glm::dvec3 n = glm::cross(e, up);
    if (glm::dot(n, lo[(k + 2) % 3] - lo[k]) > 0) n = -n;
    P.n[2 + k] = n, P.p[2 + k] = lo[k];
  }
  return P;
}

}  // namespace

// The terrain, the fog layers and the haze: what a scene adds to its volumes.
struct ReferenceRenderer::Surfaces {
  // Terrain (hasTerrain): the mesh, its vertices in world space, the GPU's vertex normals, a BVH over
  // its triangles, and the albedo texture decoded to linear (or one albedo).
  bool hasTerrain = false;
  TerrainMesh terrain;
  std::vector<glm::dvec3> world;
  std::vector<glm::dvec3> normals;
  Bvh triangles;
  uint32_t texWidth = 0, texHeight = 0;
  std::vector<glm::dvec3> texels;
  glm::dvec3 albedo{0.0};
  // With the frame's LOD mesh (ReferenceTerrainLod::Frame), its shadow as the renderer takes it: the
  // grid's sun horizon (terrain/sun_horizon.h); with the full-resolution mesh, a ray to the sun.
  bool gridShadow = false;
  SunHorizon horizon;
  double gridSpacing = 0.0;  // the LOD grid's larger spacing, metres

  struct Fog {
    std::unique_ptr<TerrainMesh> own;  // an extra layer's mesh; null: the ground fog (the terrain's)
    const TerrainMesh* mesh = nullptr;
    double displace = 0.0;
    glm::dvec3 emission{0.0};
    double extinction = 0.0;
    std::vector<uint32_t> prisms;  // the fogged triangles
    Bvh bvh;                       // over the prisms' boxes (primitive k = prisms[k])
    bool transparent = false;      // neither emits nor absorbs: left out of the rays
    void corners(uint32_t triangle, glm::dvec3 lo[3], glm::dvec3 hi[3]) const {
      for (int k = 0; k < 3; ++k) {
        const uint32_t v = mesh->indices[3 * size_t(triangle) + size_t(k)];
        lo[k] = mesh->origin + glm::dvec3(mesh->positions[v]) + glm::dvec3(0.0, displace, 0.0);
        hi[k] = lo[k] + glm::dvec3(0.0, double(std::max(mesh->fogThickness[v], 0.0f)), 0.0);
      }
    }
  };
  std::vector<Fog> fog;

  bool haze = false;
  glm::dvec3 hazeSeaLevel{0.0};  // density x rayleigh: extinction per metre at sea level
  double seaLevel = 0.0, scaleHeight = 1.0;
  glm::dvec3 betaAt(double y) const { return hazeSeaLevel * std::exp(-(y - seaLevel) / scaleHeight); }
  // The haze's optical depth along eye + t dir over [a, b] (closed form of glsl/haze.glsl).
  glm::dvec3 hazeDepth(const glm::dvec3& eye, const glm::dvec3& dir, double a, double b, double metresPerT) const {
    if (!(b > a)) return glm::dvec3(0.0);
    return betaAt(eye.y + a * dir.y) * ((b - a) * metresPerT * depthFactor((b - a) * dir.y / scaleHeight));
  }
};

// Per-ray working memory, kept per thread.
struct ReferenceRenderer::Scratch {
  std::vector<std::vector<Piece>> pieces;                   // per volume, in t order
  std::vector<std::vector<std::pair<double, double>>> fog;  // per fog layer: its union's intervals
  std::vector<double> cuts, smooth;
  std::vector<size_t> nextPiece, nextFog;
  std::vector<std::pair<int, const Piece*>> active;  // (volume, its piece) on the current interval
};

ReferenceRenderer::ReferenceRenderer(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes,
                                     ReferenceTerrainLod terrainLod, const TerrainData* terrain)
    : scene_(scene) {
  NEBEL_CHECK(meshes.size() == scene.volumes.size(), "{} meshes for {} volumes", meshes.size(), scene.volumes.size());
  // Refused before anything is loaded.
  if (scene.fog.enabled) {
    const char* why = "mip (maximum intensity) has no reference: it is not an integral along the ray";
    if (scene.fog.hasGround() && scene.fog.method == FogMethod::Mip) fail("fog.method: {}", why);
    for (size_t i = 0; i < scene.fog.layers.size(); ++i)
      if (scene.fog.layers[i].method == FogMethod::Mip) fail("fog.layers.{}.method: {}", i, why);
  }
  volumes_.resize(meshes.size());
  for (size_t v = 0; v < meshes.size(); ++v) {
    const LatticeMesh& m = meshes[v];
    Volume& vol = volumes_[v];
    vol.mesh = &m;
    vol.integrator = SegmentIntegrator(scene.volumes[v].emission, scene.volumes[v].absorption);
    vol.emissiveOnly = scene.volumes[v].method == VolumeMethod::Pcp;
    if (scene.volumes[v].optics == VolumeOptics::Cloud) {
      vol.cloud = true;
      vol.cloudK = scene.volumes[v].cloudExtinction;
      vol.albedo = glm::dvec3(scene.volumes[v].albedo);
      vol.phase = scene.volumes[v].phase;
      // vol.radiance: lightClouds, once the terrain (its shadow) is known.
    }
    double det = glm::determinant(m.worldFromLattice);
    NEBEL_CHECK(std::isfinite(det) && det != 0.0, "volume {}: singular worldFromLattice (det {})", v, det);
    vol.latticeFromWorld = glm::inverse(m.worldFromLattice);
    vol.cellDims = glm::max(m.vertexDims - 1, glm::ivec3(0));
    size_t count = size_t(vol.cellDims.x) * size_t(vol.cellDims.y) * size_t(vol.cellDims.z);
    vol.cellIndex.assign(count, -1);
    for (size_t c = 0; c < m.cells.size(); ++c) {
      glm::ivec3 p = m.cells[c].cell;
      NEBEL_CHECK(glm::all(glm::greaterThanEqual(p, glm::ivec3(0))) && glm::all(glm::lessThan(p, vol.cellDims)),
                  "volume {}: cell ({}, {}, {}) outside the lattice ({}, {}, {})", v, p.x, p.y, p.z, vol.cellDims.x,
                  vol.cellDims.y, vol.cellDims.z);
      vol.cellIndex[size_t(p.x) + size_t(vol.cellDims.x) * (size_t(p.y) + size_t(vol.cellDims.y) * size_t(p.z))] =
          int32_t(c);
    }
  }

  volumeShadows_ = buildVolumeShadows(scene, meshes, kMaxVolumeShadowMaps);
  skyShadows_ = buildSkyShadows(scene, meshes, LightingParams{}.skyDirections, kMaxVolumeShadowMaps);  // the renderer's
  if (!scene.terrain.enabled) lightClouds(nullptr);
  const bool haze = scene.haze.enabled && scene.haze.density > 0.0;
  if (!scene.terrain.enabled && !haze) return;
  surfaces_ = std::make_unique<Surfaces>();
  Surfaces& S = *surfaces_;
  if (haze) {
    S.haze = true;
    S.hazeSeaLevel = scene.haze.density * scene.haze.rayleigh;
    S.seaLevel = scene.haze.seaLevelMetres;
    S.scaleHeight = scene.haze.scaleHeightMetres;
  }
  if (!scene.terrain.enabled) return;

  TerrainData loaded;
  if (!terrain) {
    loaded = loadTerrain(scene);
    terrain = &loaded;
  }
  NEBEL_CHECK(terrain->lod, "terrain data without a LOD");
  // The frame's camera, as the renderer builds it (Renderer: Camera::fromDesc at the image size).
  const Camera camera = Camera::fromDesc(scene.camera, scene.image.width, scene.image.height);
  const std::array<glm::dvec4, 6> planes = camera.frustumPlanes();
  auto meshOf = [&](const TerrainLod& lod, double res) {
    return terrainLod == ReferenceTerrainLod::Full ? lod.buildFullResolution() : lod.build(camera.eye, planes, res);
  };

  S.hasTerrain = true;
  S.terrain = meshOf(*terrain->lod, scene.terrain.lodRes);
  S.gridShadow = terrainLod == ReferenceTerrainLod::Frame;
  S.gridSpacing = std::max(terrain->lod->gridSpacing().x, terrain->lod->gridSpacing().y);
  // The grid's sun horizon: the clouds' shadow from the terrain (the renderer's, vertex for vertex), and
  // with the frame's mesh the terrain's own.
  if (scene.sun.enabled && scene.terrain.shadows) S.horizon = sunHorizon(*terrain->lod, glm::dvec3(scene.sun.direction));
  lightClouds(&S.horizon);
  const TerrainMesh& tm = S.terrain;
  const size_t nv = tm.positions.size();
  S.world.resize(nv);
  for (size_t v = 0; v < nv; ++v) S.world[v] = tm.origin + glm::dvec3(tm.positions[v]);
  // TerrainRenderer::uploadTerrainMesh's vertex normals: area-weighted face normals of the float
  // positions, normalized, turned up.
  std::vector<glm::dvec3> sum(nv, glm::dvec3(0.0));
  for (size_t t = 0; t + 2 < tm.indices.size(); t += 3) {
    uint32_t a = tm.indices[t], b = tm.indices[t + 1], c = tm.indices[t + 2];
    glm::dvec3 n = glm::cross(glm::dvec3(tm.positions[b] - tm.positions[a]), glm::dvec3(tm.positions[c] - tm.positions[a]));
    sum[a] += n, sum[b] += n, sum[c] += n;
  }
  S.normals.resize(nv);
  for (size_t v = 0; v < nv; ++v) {
    glm::dvec3 n = glm::length(sum[v]) > 0 ? glm::normalize(sum[v]) : glm::dvec3(0, 1, 0);
    if (n.y < 0) n = -n;
    S.normals[v] = n;
  }
  {
    std::vector<BvhBox> boxes(tm.triangleCount());
    for (size_t t = 0; t < boxes.size(); ++t)
      for (int k = 0; k < 3; ++k) boxes[t].extend(S.world[tm.indices[3 * t + size_t(k)]]);
    S.triangles = Bvh(boxes);
  }
  const TerrainTexture& tex = terrain->texture;
  if (!tex.rgba.empty()) {
    S.texWidth = tex.width;
    S.texHeight = tex.height;
    S.texels.resize(size_t(tex.width) * tex.height);
    for (size_t i = 0; i < S.texels.size(); ++i)
      S.texels[i] = glm::dvec3(srgbToLinear(tex.rgba[4 * i]), srgbToLinear(tex.rgba[4 * i + 1]),
                               srgbToLinear(tex.rgba[4 * i + 2]));
  }
  S.albedo = glm::dvec3(scene.terrain.albedo);

  // Fog layers in the scene's order (TerrainData's): the ground fog on the terrain's mesh, then each
  // of fog.layers on its own.
  if (!scene.fog.enabled) return;
  const bool ground = scene.fog.hasGround();
  const size_t sceneLayers = (ground ? 1 : 0) + scene.fog.layers.size();
  NEBEL_CHECK(terrain->fogLayers.size() == sceneLayers, "terrain data with {} fog layers for a scene with {}",
              terrain->fogLayers.size(), sceneLayers);
  S.fog.resize(sceneLayers);
  for (size_t i = 0; i < sceneLayers; ++i) {
    const FogLayerData& d = terrain->fogLayers[i];
    const bool isGround = ground && i == 0;
    const FogLayerDesc& desc = isGround ? scene.fog : scene.fog.layers[i - (ground ? 1 : 0)];
    NEBEL_CHECK((d.lod == nullptr) == isGround, "terrain data's fog layer {} '{}' is not the scene's", i, d.name);
    Surfaces::Fog& f = S.fog[i];
    if (isGround) {
      f.mesh = &S.terrain;
    } else {
      f.own = std::make_unique<TerrainMesh>(meshOf(*d.lod, scene.terrain.lodRes * desc.lodResFactor));
      f.mesh = f.own.get();
    }
    f.displace = desc.displaceMetres;
    f.emission = glm::dvec3(desc.emission);
    f.extinction = desc.method == FogMethod::Preintegrated ? double(desc.absorption) : 0.0;
    f.transparent = f.emission == glm::dvec3(0.0) && f.extinction == 0.0;
    std::vector<BvhBox> boxes;
    for (size_t t = 0; t < f.mesh->triangleCount(); ++t) {
      if (!foggedTriangle(*f.mesh, t)) continue;
      f.prisms.push_back(uint32_t(t));
      glm::dvec3 lo[3], hi[3];
      f.corners(uint32_t(t), lo, hi);
      BvhBox& b = boxes.emplace_back();
      for (int k = 0; k < 3; ++k) b.extend(lo[k]), b.extend(hi[k]);
    }
    f.bvh = Bvh(boxes);
  }
}

ReferenceRenderer::~ReferenceRenderer() = default;

void ReferenceRenderer::setRadiance(int v, std::vector<glm::vec3> g) {
  Volume& vol = volumes_[size_t(v)];
  NEBEL_CHECK(vol.cloud && g.size() == vol.mesh->values.size(), "volume {}: {} radiance values for {} vertices", v,
              g.size(), vol.mesh->values.size());
  vol.radiance = std::move(g);
}

void ReferenceRenderer::lightClouds(const SunHorizon* terrainShadow) {
  for (size_t v = 0; v < volumes_.size(); ++v) {
    Volume& vol = volumes_[v];
    if (!vol.cloud) continue;
    LightingParams lighting = cloudLighting(scene_, scene_.volumes[v]);
    lighting.terrainShadow = terrainShadow;
    lighting.volumeShadows = &volumeShadows_;
    lighting.skyShadows = &skyShadows_;
    lighting.shadowSelf = int(v);
    vol.radiance = computeVertexRadiance(*vol.mesh, lighting, vol.sunTransmittance);
  }
}

const TerrainMesh* ReferenceRenderer::terrainMesh() const {
  return surfaces_ && surfaces_->hasTerrain ? &surfaces_->terrain : nullptr;
}

size_t ReferenceRenderer::fogLayerCount() const { return surfaces_ ? surfaces_->fog.size() : 0; }

const TerrainMesh& ReferenceRenderer::fogLayerMesh(size_t k) const {
  NEBEL_CHECK(k < fogLayerCount(), "fog layer {} of {}", k, fogLayerCount());
  return *surfaces_->fog[k].mesh;
}

glm::dvec3 ReferenceRenderer::hazeSource(const glm::dvec3& dir) const {
  if (!surfaces_ || !surfaces_->haze) return glm::dvec3(0.0);
  // glsl/haze.glsl hazeSource with the frame uniforms' sunRadiance (color x intensity, a float product).
  glm::dvec3 s = 0.5 * glm::dvec3(scene_.ambient);
  if (scene_.sun.enabled) {
    const double c = glm::dot(glm::normalize(dir), glm::dvec3(scene_.sun.direction));
    s += glm::dvec3(scene_.sun.color * scene_.sun.intensity) * (3.0 / 16.0) * (1.0 + c * c);
  }
  return s;
}

void ReferenceRenderer::volumePieces(int v, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                                     std::vector<Piece>& out) const {
  const Volume& vol = volumes_[size_t(v)];
  if (vol.mesh->cells.empty()) return;
  glm::dvec3 gain(0.0);  // the phase's single-scattering gain of this ray (0: isotropic, or no sun)
  if (vol.cloud && !vol.phase.isotropic() && scene_.sun.enabled)
    gain = (phase4pi(vol.phase, glm::dot(glm::normalize(glm::dvec3(scene_.sun.direction)), glm::normalize(dir))) - 1.0) *
           0.25 * glm::dvec3(scene_.sun.color * scene_.sun.intensity);
  const glm::dvec3 o = glm::dvec3(vol.latticeFromWorld * glm::dvec4(eye, 1.0));
  const glm::dvec3 d = glm::dvec3(vol.latticeFromWorld * glm::dvec4(dir, 0.0));
  // Clip to the vertex bbox [0, vertexDims - 1].
  double ta = t0, tb = t1;
  for (int a = 0; a < 3; ++a) {
    double hi = double(vol.cellDims[a]);
    if (d[a] == 0.0) {
      if (o[a] < 0.0 || o[a] > hi) return;
    } else {
      double u = (0.0 - o[a]) / d[a], w = (hi - o[a]) / d[a];
      if (u > w) std::swap(u, w);
      ta = std::max(ta, u);
      tb = std::min(tb, w);
    }
  }
  if (!(tb > ta)) return;
  // Every integer-plane crossing inside (ta, tb).
  std::vector<double> ts{ta, tb};
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) continue;
    double ua = o[a] + ta * d[a], ub = o[a] + tb * d[a];
    double lo = std::min(ua, ub), hi = std::max(ua, ub);
    for (double k = std::ceil(lo); k <= hi; k += 1.0) {
      double t = (k - o[a]) / d[a];
      if (t > ta && t < tb) ts.push_back(t);
    }
  }
  std::sort(ts.begin(), ts.end());
  const LatticeMesh& mesh = *vol.mesh;
  for (size_t q = 0; q + 1 < ts.size(); ++q) {
    const double ca = ts[q], cb = ts[q + 1];
    if (!(cb > ca)) continue;
    glm::dvec3 pm = o + (0.5 * (ca + cb)) * d;
    glm::ivec3 c;
    for (int a = 0; a < 3; ++a) c[a] = std::clamp(int(std::floor(pm[a])), 0, vol.cellDims[a] - 1);
    int32_t idx = vol.cellIndex[size_t(c.x) + size_t(vol.cellDims.x) * (size_t(c.y) + size_t(vol.cellDims.y) * size_t(c.z))];
    if (idx < 0) continue;
    const LatticeCell& cell = mesh.cells[size_t(idx)];
    // local u(t) = oc + t d. With leafDiagonals_, axes where the cell's corner 0 is odd are mirrored
    // (u -> 1 - u), so the Kuhn split below runs along the cell's all-even to all-odd diagonal.
    glm::dvec3 oc = o - glm::dvec3(c), dl = d;
    int mask = 0;
    if (leafDiagonals_)
      for (int a = 0; a < 3; ++a)
        if (c[a] & 1) {
          oc[a] = 1.0 - oc[a];
          dl[a] = -d[a];
          mask |= 1 << a;
        }
    // Cut at the planes u_i = u_j.
    double cuts[5] = {ca, 0, 0, 0, cb};
    int nc = 1;
    const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (const auto& pr : pairs) {
      double dd = dl[pr[0]] - dl[pr[1]];
      if (dd == 0.0) continue;
      double t = -(oc[pr[0]] - oc[pr[1]]) / dd;
      if (t > ca && t < cb) cuts[nc++] = t;
    }
    for (int x = 2; x < nc; ++x)  // insertion sort of the (at most 3) inner cuts
      for (int y = x; y > 1 && cuts[y] < cuts[y - 1]; --y) std::swap(cuts[y], cuts[y - 1]);
    cuts[nc++] = cb;
    for (int r = 0; r + 1 < nc; ++r) {
      const double pa = cuts[r], pb = cuts[r + 1];
      if (!(pb > pa)) continue;
      glm::dvec3 um = oc + (0.5 * (pa + pb)) * dl;
      // Tet p: the axis order with u[a0] >= u[a1] >= u[a2] at the midpoint.
      int p = 0;
      for (; p < 5; ++p) {
        const int* ax = kKuhnAxes[p];
        if (um[ax[0]] >= um[ax[1]] && um[ax[1]] >= um[ax[2]]) break;
      }
      const int* ax = kKuhnAxes[p];
      double sv[4];
      uint32_t corner[4];
      for (int j = 0; j < 4; ++j) {
        corner[j] = cell.corners[size_t(kuhnCorner(p, j) ^ mask)];
        sv[j] = double(mesh.values[corner[j]]);
      }
      auto weights = [&](double t, double w[4]) {
        glm::dvec3 u = oc + t * dl;  // the tet's linear function (barycentrics of the Kuhn simplex)
        w[0] = 1.0 - u[ax[0]];
        w[1] = u[ax[0]] - u[ax[1]];
        w[2] = u[ax[1]] - u[ax[2]];
        w[3] = u[ax[2]];
      };
      double wa[4], wb[4];
      weights(pa, wa);
      weights(pb, wb);
      Piece piece{pa, pb, 0.0, 0.0, glm::dvec3(0.0), glm::dvec3(0.0)};
      for (int j = 0; j < 4; ++j) {
        piece.s0 += wa[j] * sv[j];
        piece.s1 += wb[j] * sv[j];
      }
      if (vol.cloud)
        for (int j = 0; j < 4; ++j) {
          // The phase of this ray: g + (4 pi p(mu) - 1) E/(4 pi) T per vertex (lighting.h LightingParams::phase).
          const glm::dvec3 g = glm::dvec3(vol.radiance[corner[j]]) + gain * double(vol.sunTransmittance[corner[j]]);
          piece.g0 += wa[j] * g;
          piece.g1 += wb[j] * g;
        }
      out.push_back(piece);
    }
  }
}

namespace {

// A piece's linear value at t within it: its own end values exactly at its ends.
double along(double t0, double t1, double v0, double v1, double t) {
  if (t == t0) return v0;
  if (t == t1) return v1;
  return v0 + (v1 - v0) * ((t - t0) / (t1 - t0));
}
glm::dvec3 along(double t0, double t1, const glm::dvec3& v0, const glm::dvec3& v1, double t) {
  if (t == t0) return v0;
  if (t == t1) return v1;
  return v0 + (v1 - v0) * ((t - t0) / (t1 - t0));
}

}  // namespace

SegmentResult ReferenceRenderer::pieceResult(int v, const Piece& p, double a, double b, double metresPerT) const {
  const Volume& vol = volumes_[size_t(v)];
  const double sa = along(p.t0, p.t1, p.s0, p.s1, a), sb = along(p.t0, p.t1, p.s0, p.s1, b);
  if (vol.cloud)
    return integrateCloudSegment(sa, sb, along(p.t0, p.t1, p.g0, p.g1, a), along(p.t0, p.t1, p.g0, p.g1, b),
                                 (b - a) * metresPerT, vol.cloudK, vol.albedo, vol.emissiveOnly);
  return vol.integrator.integrate(sa, sb, (b - a) * metresPerT, vol.emissiveOnly);
}

std::vector<RaySegment> ReferenceRenderer::segments(const glm::dvec3& eye, const glm::dvec3& dir, double t0,
                                                    double t1) const {
  std::vector<RaySegment> out;
  if (!(t1 > t0)) return out;
  const double metresPerT = glm::length(dir);
  std::vector<Piece> pieces;
  for (int v = 0; v < int(volumes_.size()); ++v) {
    pieces.clear();
    volumePieces(v, eye, dir, t0, t1, pieces);
    for (const Piece& p : pieces) out.push_back({p.t0, p.t1, pieceResult(v, p, p.t0, p.t1, metresPerT), v});
  }
  if (volumes_.size() > 1)
    std::stable_sort(out.begin(), out.end(), [](const RaySegment& a, const RaySegment& b) { return a.t0 < b.t0; });
  return out;
}

void ReferenceRenderer::fogUnion(size_t k, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                                 std::vector<std::pair<double, double>>& out) const {
  out.clear();
  const Surfaces::Fog& f = surfaces_->fog[k];
  if (!(t1 > t0)) return;
  f.bvh.query(eye, dir, t0, t1, [&](uint32_t prim, double&) {
    glm::dvec3 lo[3], hi[3];
    f.corners(f.prisms[prim], lo, hi);
    const PrismPlanesD P = prismPlanes(lo, hi);
    // fog_pcp.frag's clip: entries raise tIn, exits lower tOut; a plane parallel to the ray with the
    // ray outside it rejects the prism.
    double tIn = t0, tOut = t1;
    for (int q = 0; q < 5; ++q) {
      if (P.n[q] == glm::dvec3(0.0)) continue;  // a degenerate face bounds nothing
      const double num = glm::dot(P.n[q], eye - P.p[q]), den = glm::dot(P.n[q], dir);
      if (den > 0.0) tOut = std::min(tOut, -num / den);
      else if (den < 0.0) tIn = std::max(tIn, -num / den);
      else if (num > 0.0) return;
    }
    if (tOut > tIn) out.emplace_back(tIn, tOut);
  });
  // The union: sorted by entry, overlapping intervals merged, and touching ones: two prisms sharing a
  // wall compute its crossing each from its own plane (opposite normals, different corners), which may
  // differ in the last bits, so a gap of 1e-12 relative is a shared wall, not a gap in the fog.
  std::sort(out.begin(), out.end());
  size_t n = 0;
  for (size_t i = 0; i < out.size(); ++i) {
    if (n > 0 && out[i].first <= out[n - 1].second + 1e-12 * std::abs(out[n - 1].second))
      out[n - 1].second = std::max(out[n - 1].second, out[i].second);
    else
      out[n++] = out[i];
  }
  out.resize(n);
}

std::vector<std::pair<double, double>> ReferenceRenderer::fogIntervals(size_t k, const glm::dvec3& eye,
                                                                       const glm::dvec3& dir, double t0,
                                                                       double t1) const {
  NEBEL_CHECK(k < fogLayerCount(), "fog layer {} of {}", k, fogLayerCount());
  std::vector<std::pair<double, double>> out;
  fogUnion(k, eye, dir, t0, t1, out);
  return out;
}

namespace {

// Moller-Trumbore: where the ray o + t d meets triangle (a, b, c), t and the barycentrics (u, v) of b
// and c; false where it misses. `frontOnly`: only from the side its counter-clockwise normal faces
// (det > 0); `edge`: the edges inclusive by this much.
bool rayTriangle(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c,
                 bool frontOnly, double edge, double& t, double& u, double& v) {
  const glm::dvec3 e1 = b - a, e2 = c - a;
  const glm::dvec3 p = glm::cross(d, e2);
  const double det = glm::dot(e1, p);
  if (frontOnly ? !(det > 0.0) : det == 0.0) return false;
  const glm::dvec3 s = o - a;
  u = glm::dot(s, p) / det;
  if (u < -edge || u > 1.0 + edge) return false;
  const glm::dvec3 q = glm::cross(s, e1);
  v = glm::dot(d, q) / det;
  if (v < -edge || u + v > 1.0 + edge) return false;
  t = glm::dot(e2, q) / det;
  return true;
}

}  // namespace

SurfaceHit ReferenceRenderer::terrainHit(const glm::dvec3& eye, const glm::dvec3& dir, double tMin, double tMax) const {
  SurfaceHit out;
  if (!surfaces_ || !surfaces_->hasTerrain) return out;
  const Surfaces& S = *surfaces_;
  const TerrainMesh& m = S.terrain;
  uint32_t best = std::numeric_limits<uint32_t>::max();
  double bestT = 0.0, bestU = 0.0, bestV = 0.0;
  // Front faces only (the ray meets the side the CCW-from-above normal faces, as the GPU's back-face
  // culling keeps), edges inclusive by 1e-12 so that no ray slips between two triangles sharing an edge.
  constexpr double kEdge = 1e-12;
  S.triangles.query(eye, dir, tMin, tMax, [&](uint32_t tri, double& tm) {
    double t = 0.0, u = 0.0, v = 0.0;
    if (!rayTriangle(eye, dir, S.world[m.indices[3 * size_t(tri)]], S.world[m.indices[3 * size_t(tri) + 1]],
                     S.world[m.indices[3 * size_t(tri) + 2]], true, kEdge, t, u, v))
      return;
    if (t < tMin || t > tm) return;
    if (best != std::numeric_limits<uint32_t>::max() && t >= bestT) return;
    best = tri, bestT = t, bestU = u, bestV = v;
    tm = t;
  });
  if (best == std::numeric_limits<uint32_t>::max()) return out;
  const uint32_t* idx = &m.indices[3 * size_t(best)];
  const double w[3] = {1.0 - bestU - bestV, bestU, bestV};
  glm::dvec3 n(0.0);
  glm::dvec2 uv(0.0);
  for (int k = 0; k < 3; ++k) {
    n += w[k] * S.normals[idx[k]];
    uv += w[k] * glm::dvec2(m.uv[idx[k]]);
  }
  out.t = bestT;
  out.normal = glm::normalize(n);
  if (S.texels.empty()) {
    out.albedo = S.albedo;
  } else {
    // Bilinear at level 0, texel centres at (i + 0.5) / width, clamped to the edge (the GPU's sampler).
    const double x = uv.x * S.texWidth - 0.5, y = uv.y * S.texHeight - 0.5;
    const double x0 = std::floor(x), y0 = std::floor(y);
    const double fx = x - x0, fy = y - y0;
    auto texel = [&](double i, double j) {
      const size_t ii = size_t(std::clamp(i, 0.0, double(S.texWidth - 1)));
      const size_t jj = size_t(std::clamp(j, 0.0, double(S.texHeight - 1)));
      return S.texels[jj * S.texWidth + ii];
    };
    out.albedo = (1 - fy) * ((1 - fx) * texel(x0, y0) + fx * texel(x0 + 1, y0)) +
                 fy * ((1 - fx) * texel(x0, y0 + 1) + fx * texel(x0 + 1, y0 + 1));
  }
  const glm::dvec3 p = eye + bestT * dir;
  out.radiance = surfaceRadiance(scene_, out.albedo, out.normal, sunPastTerrain(p, out.normal) ? sunThroughVolumes(p) : 0.0,
                                 skyThroughVolumes(p));
  return out;
}

double ReferenceRenderer::sunThroughVolumes(const glm::dvec3& p) const {
  if (volumeShadows_.empty()) return 1.0;
  return transmittanceThroughVolumes(p, glm::normalize(glm::dvec3(scene_.sun.direction)), volumeShadows_.volume);
}

double ReferenceRenderer::skyThroughVolumes(const glm::dvec3& p) const {
  if (skyShadows_.empty()) return 1.0;
  double occluded = 0.0;
  for (size_t k = 0; k < skyShadows_.directions.size(); ++k)
    occluded += skyShadows_.weights[k] * (1.0 - transmittanceThroughVolumes(p, skyShadows_.directions[k], skyShadows_.along[k].volume));
  return 1.0 - occluded;
}

double ReferenceRenderer::transmittanceThroughVolumes(const glm::dvec3& p, const glm::dvec3& dir,
                                                      const std::vector<int>& volumes) const {
  std::vector<Piece> pieces;
  double tau = 0.0;
  for (int v : volumes) {
    const Volume& vol = volumes_[size_t(v)];
    pieces.clear();
    volumePieces(v, p, dir, 0.0, std::numeric_limits<double>::max(), pieces);
    for (const Piece& q : pieces) {
      const double len = q.t1 - q.t0;  // metres: dir is a unit vector
      if (!(len > 0.0)) continue;
      if (vol.cloud) {
        tau += vol.cloudK * 0.5 * (std::max(q.s0, 0.0) + std::max(q.s1, 0.0)) * len;
        continue;
      }
      // An emissive volume's absorption(s): the segment integral's optical depth (exact between knots).
      tau += vol.integrator.integrate(q.s0, q.s1, len).opticalDepth;
    }
  }
  return std::exp(-tau);
}

bool ReferenceRenderer::sunPastTerrain(const glm::dvec3& p, const glm::dvec3& normal) const {
  // The terrain's shadow, exactly: a ray from the point towards the sun meets the terrain's mesh or not
  // (the GPU's terrain/sun_horizon.h grid approximates it). None with the sun overhead (no ray up meets
  // a height field) or terrain.shadows off; none lit with the sun at or below the horizon.
  if (!scene_.sun.enabled || !scene_.terrain.shadows || !surfaces_ || !surfaces_->hasTerrain) return true;
  if (surfaces_->gridShadow) return surfaces_->horizon.surfaceLit(p.x, p.z);
  const glm::dvec3 toSun = glm::normalize(glm::dvec3(scene_.sun.direction));
  if (!(toSun.y > 0.0)) return false;
  // Hits within one grid cell of the point (horizontally) do not count: there the triangles' facets
  // turn from the sun where the shading's interpolated normal does not (the shadow terminator: speckles
  // on lit slopes), and the smooth normal's n.l is the shading there, as the GPU's horizon takes it
  // from one cell away.
  const double horizontal = std::hypot(toSun.x, toSun.z);
  if (!(horizontal > 1e-9)) return true;
  const double eps = surfaces_->gridSpacing / horizontal;  // one cell along the ray, metres
  const glm::dvec3 origin = p + 1e-7 * (glm::length(p) + 1.0) * normal;
  bool blocked = false;
  const Surfaces& S = *surfaces_;
  const TerrainMesh& m = S.terrain;
  S.triangles.query(origin, toSun, 0.0, std::numeric_limits<double>::infinity(), [&](uint32_t tri, double& tm) {
    if (blocked) return;
    double t = 0.0, u = 0.0, v = 0.0;  // either face blocks the sun
    if (rayTriangle(origin, toSun, S.world[m.indices[3 * size_t(tri)]], S.world[m.indices[3 * size_t(tri) + 1]],
                    S.world[m.indices[3 * size_t(tri) + 2]], false, 0.0, t, u, v) &&
        t > eps)
      blocked = true, tm = -1.0;  // any hit: prune the rest of the query
  });
  return !blocked;
}

ReferenceRenderer::Scratch& ReferenceRenderer::threadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

void ReferenceRenderer::gather(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1, Scratch& sc) const {
  const Surfaces* S = surfaces_.get();
  const size_t nVol = volumes_.size(), nFog = S ? S->fog.size() : 0;
  sc.pieces.resize(nVol);
  sc.fog.resize(nFog);
  for (size_t v = 0; v < nVol; ++v) {
    sc.pieces[v].clear();
    if (t1 > t0) volumePieces(int(v), eye, dir, t0, t1, sc.pieces[v]);
  }
  for (size_t k = 0; k < nFog; ++k) {
    sc.fog[k].clear();
    if (t1 > t0 && !S->fog[k].transparent) fogUnion(k, eye, dir, t0, t1, sc.fog[k]);
  }
}

MediaIntegral ReferenceRenderer::sweep(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                                       double hazeFrom, Scratch& sc) const {
  MediaIntegral out;
  const double metresPerT = glm::length(dir);
  const Surfaces* S = surfaces_.get();
  const bool haze = S && S->haze && t1 > hazeFrom;
  const size_t nVol = sc.pieces.size(), nFog = sc.fog.size();
  sc.cuts.clear();
  for (const std::vector<Piece>& ps : sc.pieces)
    for (const Piece& p : ps) sc.cuts.push_back(p.t0), sc.cuts.push_back(p.t1);
  for (const auto& iv : sc.fog)
    for (const auto& [a, b] : iv) sc.cuts.push_back(a), sc.cuts.push_back(b);
  if (haze) {
    sc.cuts.push_back(hazeFrom);
    sc.cuts.push_back(t1);
    if (t0 > hazeFrom && t0 < t1) sc.cuts.push_back(t0);
  }
  std::sort(sc.cuts.begin(), sc.cuts.end());
  sc.cuts.erase(std::unique(sc.cuts.begin(), sc.cuts.end()), sc.cuts.end());

  const glm::dvec3 source = haze ? hazeSource(dir) : glm::dvec3(0.0);
  sc.nextPiece.assign(nVol, 0);
  sc.nextFog.assign(nFog, 0);
  for (size_t q = 0; q + 1 < sc.cuts.size(); ++q) {
    const double a = sc.cuts[q], b = sc.cuts[q + 1];
    // What covers [a, b]: every span's ends are cuts, so a span either contains it or misses it.
    sc.active.clear();
    for (size_t v = 0; v < nVol; ++v) {
      const std::vector<Piece>& ps = sc.pieces[v];
      size_t& i = sc.nextPiece[v];
      while (i < ps.size() && ps[i].t1 <= a) ++i;
      if (i < ps.size() && ps[i].t0 <= a) sc.active.emplace_back(int(v), &ps[i]);
    }
    const size_t nActive = sc.active.size();
    const auto* act = sc.active.data();
    glm::dvec3 fogE(0.0);
    double fogRho = 0.0;
    int nFogActive = 0;
    for (size_t k = 0; k < nFog; ++k) {
      const auto& iv = sc.fog[k];
      size_t& i = sc.nextFog[k];
      while (i < iv.size() && iv[i].second <= a) ++i;
      if (i < iv.size() && iv[i].first <= a) {
        fogE += S->fog[k].emission;
        fogRho += S->fog[k].extinction;
        ++nFogActive;
      }
    }
    const bool hazeHere = haze && a >= hazeFrom;
    if (nActive == 0 && nFogActive == 0 && !hazeHere) continue;

    glm::dvec3 radiance(0.0), depth(0.0);
    double other = 0.0;
    const double L = (b - a) * metresPerT;
    if (nActive == 1 && nFogActive == 0 && !hazeHere) {
      // One volume alone: the exact segment integral (and the image of volumes alone, bit for bit).
      const SegmentResult r = pieceResult(act[0].first, *act[0].second, a, b, metresPerT);
      radiance = r.radiance;
      depth = glm::dvec3(r.opticalDepth);
      other = r.opticalDepth;
    } else if (nActive == 0 && !hazeHere) {
      // Constant fog: e / rho (1 - exp(-rho L)), e L without extinction.
      other = fogRho * L;
      depth = glm::dvec3(other);
      radiance = fogRho > 0.0 ? fogE * (-std::expm1(-other) / fogRho) : fogE * L;
    } else if (nActive == 0 && nFogActive == 0) {
      // The haze alone: glsl/haze.glsl's closed form, in-scattering S (1 - T).
      depth = S->hazeDepth(eye, dir, a, b, metresPerT);
      radiance = source * glm::dvec3(-std::expm1(-depth.x), -std::expm1(-depth.y), -std::expm1(-depth.z));
    } else {
      // The sum of everything here, numerically. Split where an emissive volume's s crosses a knot of
      // its transfer functions: between the cuts every term is smooth (linear, a cloud's quadratic, the
      // haze's exponential).
      sc.smooth.clear();
      sc.smooth.push_back(a);
      for (size_t j = 0; j < nActive; ++j) {
        const Volume& vol = volumes_[size_t(act[j].first)];
        if (vol.cloud) continue;
        const Piece& p = *act[j].second;
        const double sa = along(p.t0, p.t1, p.s0, p.s1, a), sb = along(p.t0, p.t1, p.s0, p.s1, b);
        if (sa == sb) continue;
        const double lo = std::min(sa, sb), hi = std::max(sa, sb);
        const std::vector<double>& knots = vol.integrator.knots();
        for (auto it = std::upper_bound(knots.begin(), knots.end(), lo); it != knots.end() && *it < hi; ++it) {
          const double t = a + (*it - sa) / (sb - sa) * (b - a);
          if (t > a && t < b) sc.smooth.push_back(t);
        }
      }
      std::sort(sc.smooth.begin(), sc.smooth.end());
      sc.smooth.push_back(b);
      // Volume j's emission and extinction at t (inside [a, b]).
      auto volumeAt = [&](size_t j, double t, glm::dvec3& e, double& rho) {
        const Volume& vol = volumes_[size_t(act[j].first)];
        const Piece& p = *act[j].second;
        const double s = along(p.t0, p.t1, p.s0, p.s1, t);
        if (vol.cloud) {
          const double r = vol.cloudK * std::max(s, 0.0);
          e = vol.albedo * along(p.t0, p.t1, p.g0, p.g1, t) * r;
          rho = vol.emissiveOnly ? 0.0 : r;
        } else {
          e = vol.integrator.emission(s);
          rho = vol.emissiveOnly ? 0.0 : std::max(vol.integrator.absorption(s), 0.0);
        }
      };
      // E(t) and the linear part of K(t) (volumes and fog: the same in every channel).
      auto sumAt = [&](double t, glm::dvec3& e, double& rho) {
        e = fogE;
        rho = fogRho;
        for (size_t j = 0; j < nActive; ++j) {
          glm::dvec3 ej;
          double rj;
          volumeAt(j, t, ej, rj);
          e += ej;
          rho += rj;
        }
        if (hazeHere) e += S->betaAt(eye.y + t * dir.y) * source;
      };
      const double hazeRate = hazeHere ? std::abs(dir.y) / S->scaleHeight : 0.0;  // the exponent's change per unit t
      for (size_t m = 0; m + 1 < sc.smooth.size(); ++m) {
        const double c = sc.smooth[m], d = sc.smooth[m + 1];
        if (!(d > c)) continue;
        glm::dvec3 ec;
        double rc, rd;
        sumAt(c, ec, rc);
        sumAt(d, ec, rd);
        // Optical depth from u to x within [c, d]: the linear part's trapezoid (exact) plus the haze's
        // closed form.
        auto linearAt = [&](double x) { return rc + (rd - rc) * ((x - c) / (d - c)); };
        auto depthBetween = [&](double u, double x, double ru, double rx) {
          glm::dvec3 dep(0.5 * (x - u) * metresPerT * (ru + rx));
          if (hazeHere) dep += S->hazeDepth(eye, dir, u, x, metresPerT);
          return dep;
        };
        const glm::dvec3 total = depthBetween(c, d, rc, rd);
        const double subs = std::min(
            kMaxSubIntervals,
            std::max({1.0, std::ceil(maxOf(total) / maxSubDepth_), std::ceil(hazeRate * (d - c) / maxHazeStep_)}));
        glm::dvec3 local(0.0);  // depth from c to the sub-interval's start
        glm::dvec3 sub(0.0);
        for (double i = 0; i < subs; i += 1) {
          const double u = c + (d - c) * (i / subs), x1 = i + 1 >= subs ? d : c + (d - c) * ((i + 1) / subs);
          if (minOf(depth + local) > kOpaqueDepth) break;  // nothing behind shows
          const double ru = linearAt(u);
          const double half = 0.5 * (x1 - u), mid = 0.5 * (u + x1);
          glm::dvec3 acc(0.0);
          for (int g = 0; g < 4; ++g)
            for (double sign : {-1.0, 1.0}) {
              const double x = mid + sign * half * kGlX[g];
              glm::dvec3 e;
              double r;
              sumAt(x, e, r);
              const glm::dvec3 dep = depthBetween(u, x, ru, linearAt(x));
              acc += kGlW[g] * e * glm::exp(-dep);
            }
          sub += glm::exp(-local) * (half * metresPerT) * acc;
          local += depthBetween(u, x1, ru, linearAt(x1));
        }
        radiance += glm::exp(-depth) * sub;
        depth += total;
        other += 0.5 * (d - c) * metresPerT * (rc + rd);
      }
    }
    out.radiance += glm::exp(-out.opticalDepth) * radiance;
    out.opticalDepth += depth;
    out.otherOpticalDepth += other;
  }
  return out;
}

MediaIntegral ReferenceRenderer::integrateMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                                                double hazeFrom) const {
  Scratch& sc = threadScratch();
  gather(eye, dir, t0, t1, sc);
  return sweep(eye, dir, t0, t1, hazeFrom, sc);
}

SegmentResult ReferenceRenderer::traceMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const {
  const MediaIntegral m = integrateMedia(eye, dir, t0, t1, std::numeric_limits<double>::infinity());
  return {m.radiance, m.otherOpticalDepth};
}

glm::dvec4 ReferenceRenderer::tracePixel(const Camera& camera, double x, double y) const {
  const glm::dvec3 dir = camera.rayDirection(x, y);
  const double nearT = camera.nearMetres, farT = camera.farMetres;
  double tEnd = farT;
  bool surface = false;
  glm::dvec3 behind(0.0);
  const double hit = groundHitDepth(scene_, camera.eye, dir);
  // The near plane clips the ground as the GPU's rasteriser clips it: a ray whose ground hit is
  // closer than `near` (planar depth) sees past it, like render's image. So for the terrain.
  if (hit >= nearT && hit <= farT) {
    tEnd = hit;
    surface = true;
    glm::dvec3 p = camera.eye + hit * dir;
    behind = glm::dvec3(groundRadiance(scene_, p.x, p.z, sunThroughVolumes(p), skyThroughVolumes(p)));
  }
  const SurfaceHit t = terrainHit(camera.eye, dir, nearT, tEnd);
  if (t.t >= 0.0 && (!surface || t.t < tEnd)) {
    tEnd = t.t;
    surface = true;
    behind = t.radiance;
  }
  Scratch& sc = threadScratch();
  gather(camera.eye, dir, nearT, tEnd, sc);
  const bool haze = surfaces_ && surfaces_->haze;
  if (!haze || surface) {
    if (!surface) behind = glm::dvec3(skyRadiance(scene_, glm::vec3(glm::normalize(dir))));
    const MediaIntegral m = sweep(camera.eye, dir, nearT, tEnd, haze ? 0.0 : std::numeric_limits<double>::infinity(), sc);
    return glm::dvec4(m.radiance + glm::exp(-m.opticalDepth) * behind, alphaOf(m.opticalDepth));
  }
  // A sky ray through haze (reference.h): the other media up to the end of the last of them, the haze
  // from the eye to there, and the sky less the haze's own part in front of that end. Every span
  // gathered lies within [near, last], so the same spans serve.
  const glm::dvec3 sky(skyRadiance(scene_, glm::vec3(glm::normalize(dir))));
  double last = -1.0;
  for (const auto& ps : sc.pieces)
    if (!ps.empty()) last = std::max(last, ps.back().t1);
  for (const auto& iv : sc.fog)
    if (!iv.empty()) last = std::max(last, iv.back().second);
  if (last < 0.0) return glm::dvec4(sky, 0.0);
  const MediaIntegral m = sweep(camera.eye, dir, nearT, last, 0.0, sc);
  const glm::dvec3 hazeDepth = surfaces_->hazeDepth(camera.eye, dir, 0.0, last, glm::length(dir));
  const glm::dvec3 scattered(-std::expm1(-hazeDepth.x), -std::expm1(-hazeDepth.y), -std::expm1(-hazeDepth.z));
  const glm::dvec3 rgb = m.radiance + std::exp(-m.otherOpticalDepth) * (sky - hazeSource(dir) * scattered);
  return glm::dvec4(rgb, alphaFromTau(m.otherOpticalDepth));
}

ImageRGBA ReferenceRenderer::render(Progress* progress) const {
  const int w = scene_.image.width, h = scene_.image.height;
  const Camera camera = Camera::fromDesc(scene_.camera, w, h);
  ImageRGBA img;
  img.width = w;
  img.height = h;
  img.pixels.assign(size_t(w) * size_t(h) * 4, 0.0f);
  tbb::parallel_for(0, h, [&](int j) {
    for (int i = 0; i < w; ++i) {
      glm::dvec4 c = tracePixel(camera, i + 0.5, j + 0.5);
      float* px = img.at(i, j);
      for (int k = 0; k < 4; ++k) px[k] = float(c[k]);
    }
    if (progress) progress->advance();
  });
  return img;
}

ImageRGBA renderReference(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, Progress* progress,
                          ReferenceTerrainLod terrainLod) {
  return ReferenceRenderer(scene, meshes, terrainLod).render(progress);
}

}  // namespace nebel
