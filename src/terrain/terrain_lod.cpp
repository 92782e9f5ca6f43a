// Röttger et al. 1998 continuous terrain LOD, following libMini (see terrain_lod.h and
// shared/docs/anchors.md section 1). Own implementation: node arrays indexed by node centre, a pull
// formulation of the d2 propagation (deterministic and parallel per level), per-frame scratch arrays
// (build() is const and thread-safe), indexed triangle lists instead of GL fans.
#include "terrain/terrain_lod.h"

#include "core/error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace nebel {

namespace {
constexpr int kMaxGrid = 8193;
// Corner directions in CCW order seen from above (grid i = +x, j = +z; screen = (x, -z)).
constexpr int kCornerDi[4] = {+1, -1, -1, +1};
constexpr int kCornerDj[4] = {-1, -1, +1, +1};
// Edge k runs from corner k to corner k+1; its midpoint direction:
constexpr int kMidDi[4] = {0, -1, 0, +1};
constexpr int kMidDj[4] = {-1, 0, +1, 0};
}  // namespace

int lodGridSize(int width, int height, int fogWidth, int fogHeight) {
  const int need = std::max({width, height, fogWidth, fogHeight});
  // The grid holds what the maps hold, not the square of their longer side: an 8193x3 map would be a
  // 8193^2 grid (67 M points, gigabytes of LOD arrays and meshes) for 25 K samples.
  const double budget = std::max(kLodPointsPerPixel * std::max(double(width) * height, double(fogWidth) * fogHeight), 9.0);
  int S = 3;
  while (S < need && S < kMaxGrid && double(2 * S - 1) * double(2 * S - 1) <= budget) S = 2 * S - 1;
  return S;
}

TerrainLod::TerrainLod(const HeightField& heights, const HeightField* fog, const TerrainDesc& terrain,
                       const FogLayerDesc* fogDesc, const TerrainLodOptions& options)
    : opt_(options) {
  const std::string what = terrain.heightMap.empty() ? std::string("terrain") : terrain.heightMap.string();
  if (heights.width < 2 || heights.height < 2 ||
      heights.values.size() != size_t(heights.width) * size_t(heights.height))
    fail("{}: height map is {}x{}, need at least 2x2", what, heights.width, heights.height);
  if (!(terrain.sizeMetres.x > 0) || !(terrain.sizeMetres.y > 0) || !std::isfinite(terrain.sizeMetres.x) ||
      !std::isfinite(terrain.sizeMetres.y))
    fail("{}: terrain size must be positive, got {} x {}", what, terrain.sizeMetres.x, terrain.sizeMetres.y);
  if (!std::isfinite(terrain.heightScale)) fail("{}: terrain heightScale must be finite", what);
  if (!(terrain.lodMinRes >= 2.0) || !std::isfinite(terrain.lodMinRes))
    fail("{}: terrain lodMinRes must be >= 2 (crack-free LOD needs it), got {}", what, terrain.lodMinRes);
  if (!(opt_.d2UnitMetres > 0)) fail("{}: d2 unit must be positive", what);
  minres_ = terrain.lodMinRes;
  hasFog_ = fog != nullptr && fogDesc != nullptr;
  if (hasFog_) {
    if (fog->width < 2 || fog->height < 2 || fog->values.size() != size_t(fog->width) * size_t(fog->height))
      fail("{}: fog map is {}x{}, need at least 2x2", fogDesc->thicknessMap.string(), fog->width, fog->height);
    if (!std::isfinite(fogDesc->thicknessScale) || fogDesc->thicknessScale < 0 ||
        !std::isfinite(fogDesc->displaceMetres))
      fail("{}: fog thicknessScale must be finite and >= 0", fogDesc->thicknessMap.string());
  }

  S_ = lodGridSize(heights.width, heights.height, hasFog_ ? fog->width : 0, hasFog_ ? fog->height : 0);
  sizeX_ = terrain.sizeMetres.x;
  sizeZ_ = terrain.sizeMetres.y;
  dx_ = sizeX_ / (S_ - 1);
  dz_ = sizeZ_ / (S_ - 1);
  D_ = 0.5 * (dx_ + dz_);

  const size_t n = size_t(S_) * size_t(S_);
  y_.resize(n);
  if (hasFog_) fog_.resize(n);
  const double hs = terrain.heightScale;
  const double fs = hasFog_ ? fogDesc->thicknessScale : 0.0;
  tbb::parallel_for(tbb::blocked_range<int>(0, S_), [&](const tbb::blocked_range<int>& r) {
    for (int j = r.begin(); j < r.end(); ++j)
      for (int i = 0; i < S_; ++i) {
        double u = double(i) / (S_ - 1), v = double(j) / (S_ - 1);
        y_[idx(i, j)] = float(heights.sample(u * (heights.width - 1), v * (heights.height - 1)) * hs);
        if (hasFog_)
          fog_[idx(i, j)] = float(std::max(0.0, fog->sample(u * (fog->width - 1), v * (fog->height - 1)) * fs));
      }
  });

  // d2 and bounding boxes, bottom-up, one level at a time (each level reads only finished levels).
  d2_.assign(n, 0.0f);
  boxMin_.assign(n, 0.0f);
  boxMax_.assign(n, 0.0f);
  const double unit = opt_.d2UnitMetres;
  const double fogAtt = opt_.fogAttenuation;
  const double displace = hasFog_ ? fogDesc->displaceMetres : 0.0;
  for (int s = 2; s < S_; s *= 2) {
    const int h = s / 2, q = s / 4;
    const int count = (S_ - 1) / s;
    tbb::parallel_for(tbb::blocked_range<int>(0, count), [&](const tbb::blocked_range<int>& r) {
      for (int bj = r.begin(); bj < r.end(); ++bj) {
        const int j = h + bj * s;
        for (int i = h; i < S_; i += s) {
          auto rough = [&](const std::vector<float>& a) {
            auto Y = [&](int di, int dj) { return double(a[idx(i + di * h, j + dj * h)]); };
            double m = Y(0, 0);
            double d = std::abs(Y(-1, -1) + Y(1, 1) - 2 * m);
            d = std::max(d, std::abs(Y(1, -1) + Y(-1, 1) - 2 * m));
            d = std::max(d, std::abs(Y(-1, -1) + Y(1, -1) - 2 * Y(0, -1)));
            d = std::max(d, std::abs(Y(-1, 1) + Y(1, 1) - 2 * Y(0, 1)));
            d = std::max(d, std::abs(Y(-1, -1) + Y(-1, 1) - 2 * Y(-1, 0)));
            d = std::max(d, std::abs(Y(1, -1) + Y(1, 1) - 2 * Y(1, 0)));
            return d;
          };
          const double edge = s * D_;
          double d2 = rough(y_) / (edge * unit);
          if (hasFog_) d2 = std::max(d2, rough(fog_) * fogAtt / (edge * unit));
          float bmin, bmax;
          if (s == 2) {
            bmin = std::numeric_limits<float>::max();
            bmax = -bmin;
            for (int dj = -1; dj <= 1; ++dj)
              for (int di = -1; di <= 1; ++di) {
                size_t k = idx(i + di, j + dj);
                float y = y_[k];
                float bottom = y, top = y;
                if (hasFog_ && fog_[k] > 0) {  // the prism spans y + displace .. y + displace + fog
                  bottom = float(y + std::min(0.0, displace));
                  top = float(y + std::max(0.0, displace + fog_[k]));
                }
                bmin = std::min(bmin, bottom);
                bmax = std::max(bmax, top);
              }
          } else {
            // pull the children's d2 (libMini `propagate`: parent and the two parent-level neighbours
            // across each child's outer edges), K = l1 / (2 l2)
            const double l1 = 2.0 * h * D_ * minres_;
            auto pull = [&](int di, int dj) {  // offsets in units of q
              int ci = i + di * q, cj = j + dj * q;
              if (ci < 0 || cj < 0 || ci >= S_ || cj >= S_) return;
              double dist = std::sqrt(std::pow(di * q * dx_, 2) + std::pow(dj * q * dz_, 2));
              double l2 = l1 - dist;
              d2 = std::max(d2, double(d2_[idx(ci, cj)]) * l1 / (2.0 * l2));
            };
            for (int sj = -1; sj <= 1; sj += 2)
              for (int si = -1; si <= 1; si += 2) {
                pull(si, sj);      // own children
                pull(3 * si, sj);  // children of the left/right neighbours touching this node
                pull(si, 3 * sj);  // children of the neighbours above/below touching this node
              }
            bmin = std::numeric_limits<float>::max();
            bmax = -bmin;
            for (int k = 0; k < 4; ++k) {
              size_t c = idx(i + kCornerDi[k] * q, j + kCornerDj[k] * q);
              bmin = std::min(bmin, boxMin_[c]);
              bmax = std::max(bmax, boxMax_[c]);
            }
          }
          d2_[idx(i, j)] = float(d2);
          boxMin_[idx(i, j)] = bmin;
          boxMax_[idx(i, j)] = bmax;
        }
      }
    });
  }
}

size_t TerrainLod::fullResolutionTriangles() const { return 2 * size_t(S_ - 1) * size_t(S_ - 1); }

glm::dvec2 TerrainLod::fogHeightRange() const {
  glm::dvec2 r(std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest());
  for (size_t i = 0; i < y_.size(); ++i) {
    r.x = std::min(r.x, double(y_[i]));
    r.y = std::max(r.y, double(y_[i]) + (hasFog_ ? std::max(double(fog_[i]), 0.0) : 0.0));
  }
  return r;
}

double TerrainLod::heightAt(double x, double z) const {
  double gi = std::clamp((x + 0.5 * sizeX_) / dx_, 0.0, double(S_ - 1));
  double gj = std::clamp((z + 0.5 * sizeZ_) / dz_, 0.0, double(S_ - 1));
  int i0 = std::min(int(gi), S_ - 2), j0 = std::min(int(gj), S_ - 2);
  double fx = gi - i0, fz = gj - j0;
  auto Y = [&](int i, int j) { return double(y_[idx(i, j)]); };
  return (1 - fz) * ((1 - fx) * Y(i0, j0) + fx * Y(i0 + 1, j0)) +
         fz * ((1 - fx) * Y(i0, j0 + 1) + fx * Y(i0 + 1, j0 + 1));
}

std::array<glm::dvec4, 6> TerrainLod::allInside() {
  std::array<glm::dvec4, 6> p;
  p.fill(glm::dvec4(0.0, 0.0, 0.0, 1.0));
  return p;
}

// Per-frame state of one build() call.
struct LodBuilder {
  const TerrainLod& t;
  const std::array<glm::dvec4, 6>& planes;
  glm::dvec3 eye;
  double c = 0, df2 = 0;
  std::vector<float>& w;          // geomorph weight per node centre, 0 = not subdivided
  std::vector<uint32_t>& vmap;    // grid point -> vertex index + 1
  std::vector<size_t>& touched;   // grid points whose w or vmap this build set
  TerrainMesh mesh;
  bool full = false;              // buildFullResolution: every node subdivided, weights 1, nothing culled

  struct Val {
    float h, f;
  };

  bool culled(int i, int j, int s) const {
    if (full || !t.opt_.culling) return false;
    const int h = s / 2;
    const size_t k = t.idx(i, j);
    const double x0 = t.X(i - h), x1 = t.X(i + h), z0 = t.Z(j - h), z1 = t.Z(j + h);
    const double y0 = t.boxMin_[k], y1 = t.boxMax_[k];
    for (const glm::dvec4& p : planes) {
      double px = p.x >= 0 ? x1 : x0, py = p.y >= 0 ? y1 : y0, pz = p.z >= 0 ? z1 : z0;
      if (p.x * px + p.y * py + p.z * pz + p.w < 0) return true;
    }
    return false;
  }

  void refine(int i, int j, int s, bool root) {
    const size_t k = t.idx(i, j);
    touched.push_back(k);
    if (root || full) {
      w[k] = 1.0f;
    } else {
      const double ex = t.X(i) - eye.x, ez = t.Z(j) - eye.z;
      const double r = s * t.D_ * std::max(c * double(t.d2_[k]), t.minres_);
      const double f = (ex * ex + ez * ez + df2) / (r * r);
      if (!(f < 1.0)) return;
      // libMini: bc = 255 for f <= 0.25, else 340 - 340 f; as a weight in [0,1] (never 0 for f < 1)
      w[k] = f <= 0.25 ? 1.0f : std::max(float((340.0 - 340.0 * f) / 255.0), std::numeric_limits<float>::min());
    }
    if (s < 4 || culled(i, j, s)) return;
    const int q = s / 4;
    for (int c4 = 0; c4 < 4; ++c4) refine(i + kCornerDi[c4] * q, j + kCornerDj[c4] * q, s / 2, false);
  }

  uint32_t vertex(int i, int j, Val v) {
    uint32_t& slot = vmap[t.idx(i, j)];
    if (slot == 0) {
      mesh.positions.emplace_back(float(t.X(i)), v.h, float(t.Z(j)));
      mesh.fogThickness.push_back(v.f);
      mesh.uv.emplace_back(float(double(i) / (t.S_ - 1)), float(double(j) / (t.S_ - 1)));
      slot = uint32_t(mesh.positions.size());
      touched.push_back(t.idx(i, j));
    }
    return slot - 1;
  }

  Val truth(int i, int j) const {
    size_t k = t.idx(i, j);
    return {t.y_[k], t.hasFog_ ? t.fog_[k] : 0.0f};
  }
  static Val mix(Val coarse, Val fine, float a) {
    return {coarse.h + (fine.h - coarse.h) * a, coarse.f + (fine.f - coarse.f) * a};
  }
  static Val avg(Val a, Val b) { return {0.5f * (a.h + b.h), 0.5f * (a.f + b.f)}; }

  // Node centre (i, j), size s; corners e[0..3] (CCW, kCornerDi/Dj); quad: this node's quadrant in its
  // parent (its corner quad is the parent's corner, corner quad+2 the parent's centre); -1 for the root.
  void draw(int i, int j, int s, const Val e[4], int quad) {
    if (culled(i, j, s)) return;
    const int h = s / 2, q = s / 4;
    const float wc = w[t.idx(i, j)];
    // At full resolution every value is the grid's own (mix with weight 1 can be an ulp off it).
    const Val m0 = quad < 0 || full ? truth(i, j) : mix(avg(e[quad], e[(quad + 2) % 4]), truth(i, j), wc);
    bool child[4];
    for (int k = 0; k < 4; ++k)
      child[k] = s >= 4 && w[t.idx(i + kCornerDi[k] * q, j + kCornerDj[k] * q)] > 0.0f;
    Val mid[4];
    bool has[4];
    for (int k = 0; k < 4; ++k) {
      const int mi = i + kMidDi[k] * h, mj = j + kMidDj[k] * h;
      const int ni = i + kMidDi[k] * s, nj = j + kMidDj[k] * s;  // neighbour's centre
      const float wn = (ni < 0 || nj < 0 || ni >= t.S_ || nj >= t.S_) ? 1.0f : w[t.idx(ni, nj)];
      const float wm = std::min(wc, wn);
      const Val line = avg(e[k], e[(k + 1) % 4]);
      if (wm > 0.0f) {
        mid[k] = full ? truth(mi, mj) : mix(line, truth(mi, mj), wm);
        has[k] = true;
      } else {
        mid[k] = line;  // forced by a subdivided child: a vertex on the straight edge
        has[k] = child[k] || child[(k + 1) % 4];
      }
    }
    // the fan around the centre, ring c0 m0 c1 m1 c2 m2 c3 m3; quadrant k owns m(k-1) - c(k) - m(k)
    const uint32_t vc = vertex(i, j, m0);
    int ringI[8], ringJ[8];
    Val ringV[8];
    bool ringOn[8];
    for (int k = 0; k < 4; ++k) {
      ringI[2 * k] = i + kCornerDi[k] * h;
      ringJ[2 * k] = j + kCornerDj[k] * h;
      ringV[2 * k] = e[k];
      ringOn[2 * k] = true;
      ringI[2 * k + 1] = i + kMidDi[k] * h;
      ringJ[2 * k + 1] = j + kMidDj[k] * h;
      ringV[2 * k + 1] = mid[k];
      ringOn[2 * k + 1] = has[k];
    }
    for (int a = 0; a < 8; ++a) {
      if (!ringOn[a]) continue;
      int b = (a + 1) % 8;
      if (!ringOn[b]) b = (b + 1) % 8;  // an absent midpoint: the two corners directly
      // the quadrant(s) this segment lies in: corner a (even) -> quadrant a/2; midpoint a -> quadrant b/2
      const int qa = (a % 2 == 0) ? a / 2 : b / 2;
      if (child[qa]) continue;
      if (b - a == 2 || b - a == -6) {  // spans two quadrants (both unsubdivided, else it was forced)
        if (child[(qa + 1) % 4]) continue;
      }
      uint32_t va = vertex(ringI[a], ringJ[a], ringV[a]);
      uint32_t vb = vertex(ringI[b], ringJ[b], ringV[b]);
      mesh.indices.insert(mesh.indices.end(), {vc, va, vb});
    }
    for (int k = 0; k < 4; ++k) {
      if (!child[k]) continue;
      Val ce[4];
      ce[k] = e[k];
      ce[(k + 1) % 4] = mid[k];
      ce[(k + 2) % 4] = m0;
      ce[(k + 3) % 4] = mid[(k + 3) % 4];
      draw(i + kCornerDi[k] * q, j + kCornerDj[k] * q, s / 2, ce, k);
    }
  }
};

TerrainMesh TerrainLod::build(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& planes, double res) const {
  return build(eye, planes, res, false);
}

TerrainMesh TerrainLod::buildFullResolution() const {
  return build(glm::dvec3(0.0), allInside(), std::numeric_limits<double>::infinity(), true);
}

TerrainMesh TerrainLod::build(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& planes, double res,
                              bool full) const {
  std::lock_guard<std::mutex> lock(scratchMutex_);
  const size_t n = size_t(S_) * size_t(S_);
  if (scratchW_.size() != n) scratchW_.assign(n, 0.0f), scratchVmap_.assign(n, 0u);  // zero from here on
  LodBuilder b{*this, planes, eye, 0.0, 0.0, scratchW_, scratchVmap_, scratchTouched_, {}, full};
  b.c = std::sqrt(std::max(res, 0.0));
  double off = std::abs(eye.y - heightAt(eye.x, eye.z));
  if (opt_.minOffset > 0) off = std::max(off - opt_.minOffset * minres_ * D_, 0.0);
  b.df2 = off * off;
  const int r = S_ / 2;
  b.refine(r, r, S_ - 1, true);
  LodBuilder::Val e[4];
  for (int k = 0; k < 4; ++k) e[k] = b.truth(r + kCornerDi[k] * r, r + kCornerDj[k] * r);
  b.draw(r, r, S_ - 1, e, -1);
  for (size_t k : scratchTouched_) scratchW_[k] = 0.0f, scratchVmap_[k] = 0u;  // zero again for the next build
  scratchTouched_.clear();
  b.mesh.origin = glm::dvec3(0.0);
  return std::move(b.mesh);
}

double screenSpaceError(const TerrainMesh& mesh, const HeightField& heights, const TerrainDesc& terrain,
                        const glm::dvec3& eye, double fovYDeg, int imageHeight, ScreenSpaceErrorStats* stats) {
  ScreenSpaceErrorStats st;
  if (heights.width < 2 || heights.height < 2 || imageHeight <= 0) {
    if (stats) *stats = st;
    return 0.0;
  }
  const double gx = terrain.sizeMetres.x / (heights.width - 1), gz = terrain.sizeMetres.y / (heights.height - 1);
  const double x0 = -0.5 * terrain.sizeMetres.x, z0 = -0.5 * terrain.sizeMetres.y;
  const double pixelAngle = 2.0 * std::tan(glm::radians(fovYDeg) * 0.5) / imageHeight;
  std::vector<uint8_t> seen(size_t(heights.width) * size_t(heights.height), 0);
  double sumPx = 0, sumM = 0;
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    glm::dvec3 p[3];
    for (int k = 0; k < 3; ++k) p[k] = mesh.origin + glm::dvec3(mesh.positions[mesh.indices[t + k]]);
    const double area = (p[1].x - p[0].x) * (p[2].z - p[0].z) - (p[2].x - p[0].x) * (p[1].z - p[0].z);
    if (std::abs(area) < 1e-12) continue;
    double mnx = std::min({p[0].x, p[1].x, p[2].x}), mxx = std::max({p[0].x, p[1].x, p[2].x});
    double mnz = std::min({p[0].z, p[1].z, p[2].z}), mxz = std::max({p[0].z, p[1].z, p[2].z});
    int c0 = std::max(0, int(std::ceil((mnx - x0) / gx - 1e-9)));
    int c1 = std::min(heights.width - 1, int(std::floor((mxx - x0) / gx + 1e-9)));
    int r0 = std::max(0, int(std::ceil((mnz - z0) / gz - 1e-9)));
    int r1 = std::min(heights.height - 1, int(std::floor((mxz - z0) / gz + 1e-9)));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        size_t k = size_t(r) * size_t(heights.width) + size_t(c);
        if (seen[k]) continue;
        const double x = x0 + c * gx, z = z0 + r * gz;
        const double l1 = ((p[1].x - x) * (p[2].z - z) - (p[2].x - x) * (p[1].z - z)) / area;
        const double l2 = ((p[2].x - x) * (p[0].z - z) - (p[0].x - x) * (p[2].z - z)) / area;
        const double l3 = 1.0 - l1 - l2;
        const double eps = -1e-9;
        if (l1 < eps || l2 < eps || l3 < eps) continue;
        seen[k] = 1;
        const double hm = l1 * p[0].y + l2 * p[1].y + l3 * p[2].y;
        const double ht = double(heights.values[k]) * terrain.heightScale;
        const double err = std::abs(ht - hm);
        const double dist = glm::length(glm::dvec3(x, ht, z) - eye);
        const double px = err / (std::max(dist, 1e-6) * pixelAngle);
        st.maxMetres = std::max(st.maxMetres, err);
        st.maxPixels = std::max(st.maxPixels, px);
        sumM += err;
        sumPx += px;
        ++st.samples;
      }
  }
  if (st.samples) {
    st.meanMetres = sumM / double(st.samples);
    st.meanPixels = sumPx / double(st.samples);
  }
  if (stats) *stats = st;
  return st.maxPixels;
}

}  // namespace nebel
