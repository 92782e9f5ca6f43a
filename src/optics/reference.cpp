// The CPU reference renderer (see reference.h).
#include "optics/reference.h"

#include "core/error.h"
#include "optics/lighting.h"
#include "optics/shading.h"
#include "volume/kuhn.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace nebel {

ReferenceRenderer::ReferenceRenderer(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes)
    : scene_(scene) {
  NEBEL_CHECK(meshes.size() == scene.volumes.size(), "{} meshes for {} volumes", meshes.size(), scene.volumes.size());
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
      vol.radiance = computeVertexRadiance(m, cloudLighting(scene, scene.volumes[v]));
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
}

void ReferenceRenderer::setRadiance(int v, std::vector<glm::vec3> g) {
  Volume& vol = volumes_[size_t(v)];
  NEBEL_CHECK(vol.cloud && g.size() == vol.mesh->values.size(), "volume {}: {} radiance values for {} vertices", v,
              g.size(), vol.mesh->values.size());
  vol.radiance = std::move(g);
}

void ReferenceRenderer::volumeSegments(int v, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                                       std::vector<RaySegment>& out) const {
  const Volume& vol = volumes_[size_t(v)];
  if (vol.mesh->cells.empty()) return;
  const glm::dvec3 o = glm::dvec3(vol.latticeFromWorld * glm::dvec4(eye, 1.0));
  const glm::dvec3 d = glm::dvec3(vol.latticeFromWorld * glm::dvec4(dir, 0.0));
  const double metresPerT = glm::length(dir);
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
      double sa = 0.0, sb = 0.0;
      for (int j = 0; j < 4; ++j) {
        sa += wa[j] * sv[j];
        sb += wb[j] * sv[j];
      }
      RaySegment seg;
      seg.t0 = pa;
      seg.t1 = pb;
      seg.volume = v;
      if (vol.cloud) {
        glm::dvec3 ga(0.0), gb(0.0);
        for (int j = 0; j < 4; ++j) {
          ga += wa[j] * glm::dvec3(vol.radiance[corner[j]]);
          gb += wb[j] * glm::dvec3(vol.radiance[corner[j]]);
        }
        seg.result = integrateCloudSegment(sa, sb, ga, gb, (pb - pa) * metresPerT, vol.cloudK, vol.albedo, vol.emissiveOnly);
      } else {
        seg.result = vol.integrator.integrate(sa, sb, (pb - pa) * metresPerT, vol.emissiveOnly);
      }
      out.push_back(seg);
    }
  }
}

std::vector<RaySegment> ReferenceRenderer::segments(const glm::dvec3& eye, const glm::dvec3& dir, double t0,
                                                    double t1) const {
  std::vector<RaySegment> out;
  if (!(t1 > t0)) return out;
  for (int v = 0; v < int(volumes_.size()); ++v) volumeSegments(v, eye, dir, t0, t1, out);
  if (volumes_.size() > 1)
    std::stable_sort(out.begin(), out.end(), [](const RaySegment& a, const RaySegment& b) { return a.t0 < b.t0; });
  return out;
}

SegmentResult ReferenceRenderer::traceMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const {
  SegmentResult acc;
  for (const RaySegment& s : segments(eye, dir, t0, t1)) compositeFrontToBack(acc, s.result);
  return acc;
}

glm::dvec4 ReferenceRenderer::tracePixel(const Camera& camera, double x, double y) const {
  const glm::dvec3 dir = camera.rayDirection(x, y);
  double tEnd = camera.farMetres;
  glm::dvec3 behind;
  const double hit = groundHitDepth(scene_, camera.eye, dir);
  // The near plane clips the ground as the GPU's rasteriser clips it: a ray whose ground hit is
  // closer than `near` (planar depth) sees past it, like render's image.
  if (hit >= camera.nearMetres && hit <= camera.farMetres) {
    tEnd = hit;
    glm::dvec3 p = camera.eye + hit * dir;
    behind = glm::dvec3(groundRadiance(scene_, p.x, p.z));
  } else {
    behind = glm::dvec3(skyRadiance(scene_, glm::vec3(glm::normalize(dir))));
  }
  SegmentResult media = traceMedia(camera.eye, dir, camera.nearMetres, tEnd);
  const double T = std::exp(-media.opticalDepth);
  return glm::dvec4(media.radiance + T * behind, alphaFromTau(media.opticalDepth));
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

ImageRGBA renderReference(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, Progress* progress) {
  return ReferenceRenderer(scene, meshes).render(progress);
}

}  // namespace nebel
