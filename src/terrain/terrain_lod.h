// View-dependent continuous terrain LOD: Röttger, Heidrich, Slusallek & Seidel, "Real-Time Generation
// of Continuous Levels of Detail for Height Fields" (WSCG 1998), as libMini implements it
// (docs: shared/docs/anchors.md section 1):
//  - the height map (and the fog map) is resampled bilinearly to S x S, S = 2^n + 1 (S <= 8193, and at
//    most 16 grid points a map pixel: lodGridSize);
//  - d2 of a node (centre m, size s grid cells) = max |a + b - 2m| over its two diagonals and its four
//    edges (a, b the end points, m the mid point), divided by the node's edge length s x D metres;
//    d2 is propagated upwards: each node's d2 >= K x the d2 of its 4 children and of the 8 children of
//    its edge neighbours that touch it, K = l1 / (2 l2), l1 = 2 x child size x minres,
//    l2 = l1 - distance(child centre, node centre) (libMini's `propagate`; the paper's K = C/(2(C-1))
//    bound), so that neighbouring nodes differ by at most one level and the mesh is crack-free;
//  - the fog map's d2 (fog metres x fogAttenuation) is merged into the terrain's d2 by max;
//  - a node is subdivided while f < 1, f = (dx^2 + dz^2 + dv^2) / (s D max(sqrt(res) d2, minres))^2,
//    i.e. dist < max(sqrt(res) x d2 x nodeSize, minres x nodeSize), dx, dz from the node centre to the
//    eye, dv = max(|eye height above the ground below it| - minOffset x minres x D, 0) (the vertical term);
//  - geomorphing: a subdivided node's centre blends from the coarse value (mean of the diagonal through
//    its parent's centre) to its true height with weight min(1, (340 - 340 f) / 255); edge midpoints use
//    the smaller weight of the two nodes sharing the edge (fog thickness is blended the same way);
//  - frustum culling of nodes by their bounding boxes (terrain + fog top) against 6 planes;
//  - triangle fans around node centres, skipping edge midpoints whose neighbour is not subdivided.
#pragma once

#include "core/scene.h"
#include "terrain/heightmap.h"

#include <glm/glm.hpp>

#include <array>
#include <cstdint>
#include <mutex>
#include <vector>

namespace nebel {

struct TerrainMesh {
  glm::dvec3 origin{0.0};               // world position of the map centre at height 0
  std::vector<glm::vec3> positions;     // relative to origin, metres
  std::vector<float> fogThickness;      // metres per vertex (thicknessScale x map value), geomorphed; 0 = none
  std::vector<glm::vec2> uv;            // texture coordinates in [0,1], v = 0 on the -z edge (image row 0)
  std::vector<uint32_t> indices;        // triangle list, CCW seen from above (+y)

  size_t triangleCount() const { return indices.size() / 3; }
};

// Tuning beyond the scene contract (defaults: libMini's and the Yukon demo's).
struct TerrainLodOptions {
  double fogAttenuation = 0.33;  // fog d2 weight (libMini `fogatt`, Yukon 0.33)
  double minOffset = 0.1;        // libMini `minoff`: the vertical term ignores this x minres x D metres
  // Vertical unit of d2 in metres. 1 (default): metric d2; at the Yukon demo camera this gives 7,107
  // triangles against libMini's 6,638 (tests/terrain). Smaller values refine more (0.33: 34,132).
  double d2UnitMetres = 1.0;
  bool culling = true;
};

// The side S = 2^n + 1 of the LOD grid for maps of these sizes (a fog map of 0x0: none): the smallest
// covering the longer side of either map, at most 8193, and at most kLodPointsPerPixel grid points per
// pixel of the larger map, so a thin map (8193x3) gets a coarser square (513) instead of 8193^2
// points. A square or mildly oblong map (aspect up to about 4:1) keeps the smallest covering square.
inline constexpr double kLodPointsPerPixel = 16.0;
int lodGridSize(int width, int height, int fogWidth, int fogHeight);

class TerrainLod {
 public:
  // heights: values x terrain.heightScale = metres; fog (optional): values x fog->thicknessScale = metres
  // (fog ignored when fog or fogDesc is null). The same class builds the LOD of an extra fog layer
  // (scene.h FogLayerDesc): `heights` is then the layer's base and `terrain` carries its height scale.
  // Throws UserError for empty maps or bad parameters.
  TerrainLod(const HeightField& heights, const HeightField* fog, const TerrainDesc& terrain,
             const FogLayerDesc* fogDesc, const TerrainLodOptions& options = {});

  // One frame's mesh. frustumPlanes: world space, inside where dot(n, p) + d >= 0 (n = xyz, d = w);
  // planes with n = 0 and d >= 0 accept everything. res: Röttger's resolution constant.
  // Deterministic: the same inputs give bit-identical meshes.
  TerrainMesh build(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& frustumPlanes, double res) const;
  // The full-resolution mesh: every node subdivided down to grid cells, every geomorphing weight 1,
  // nothing culled (fullResolutionTriangles() triangles, each vertex at its grid point's true height and
  // fog), independent of the eye: the CPU reference's terrain. A huge `res` in build() is not the same:
  // a node whose d2 is 0 (a planar patch) still stops at minres x its size from the eye, and its
  // weights fall below 1 between f = 0.25 and 1 (tests/terrain/test_terrain_lod.cpp).
  TerrainMesh buildFullResolution() const;

  // 2 (S-1)^2: the triangles of the resampled grid at full resolution.
  size_t fullResolutionTriangles() const;

  int gridSize() const { return S_; }                  // S = 2^n + 1
  // The resampled grid the full-resolution mesh stands on: S x S heights (metres, row j on z = Z(j)),
  // grid point (i, j) at x = origin.x + i spacing.x, z = origin.y + j spacing.y.
  const std::vector<float>& gridHeights() const { return y_; }
  glm::dvec2 gridOrigin() const { return {X(0), Z(0)}; }
  glm::dvec2 gridSpacing() const { return {dx_, dz_}; }
  double heightAt(double x, double z) const;           // bilinear on the resampled grid, metres
  // The heights every LOD mesh's fog can span, [lowest ground, highest ground + thickness] in metres
  // (geomorphing blends grid values, so it stays inside); without fog, the ground's range.
  glm::dvec2 fogHeightRange() const;
  static std::array<glm::dvec4, 6> allInside();        // planes that cull nothing

 private:
  TerrainMesh build(const glm::dvec3& eye, const std::array<glm::dvec4, 6>& frustumPlanes, double res, bool full) const;
  size_t idx(int i, int j) const { return size_t(j) * size_t(S_) + size_t(i); }
  double X(int i) const { return -0.5 * sizeX_ + i * dx_; }
  double Z(int j) const { return -0.5 * sizeZ_ + j * dz_; }

  int S_ = 0;
  double sizeX_ = 0, sizeZ_ = 0, dx_ = 0, dz_ = 0, D_ = 0;
  double minres_ = 9.0;
  TerrainLodOptions opt_;
  bool hasFog_ = false;
  std::vector<float> y_;          // metres, S x S, row j on z = Z(j)
  std::vector<float> fog_;        // metres (empty without fog)
  std::vector<float> d2_;         // per node centre: d2 normalised by the node's edge length (d2 units)
  std::vector<float> boxMin_, boxMax_;  // per node centre: height range (terrain and fog bottom .. fog top)
  // build()'s per-grid-point scratch (geomorph weights, vertex slots), kept zeroed between builds by
  // resetting only what a build touched: allocating and zeroing 8 bytes x S^2 afresh each frame (8 MiB
  // at S = 1025, Yukon) cost more than the LOD itself, mostly in page faults. Builds take turns.
  mutable std::mutex scratchMutex_;
  mutable std::vector<float> scratchW_;
  mutable std::vector<uint32_t> scratchVmap_;
  mutable std::vector<size_t> scratchTouched_;

  friend struct LodBuilder;
};

struct ScreenSpaceErrorStats {
  double maxPixels = 0, meanPixels = 0;  // vertical error / (2 tan(fovy/2) dist / imageHeight)
  double maxMetres = 0, meanMetres = 0;
  size_t samples = 0;                    // full-resolution grid points covered by the mesh
};

// The vertical error of the LOD mesh against the full-resolution height field (its own grid points, as
// value x heightScale), at every grid point under a mesh triangle, projected to pixels at the point's
// distance from the eye for a vertical field of view fovYDeg and an image imageHeight pixels high.
// Returns the maximum in pixels; `stats` (optional) gets max and mean in pixels and metres.
double screenSpaceError(const TerrainMesh& mesh, const HeightField& heights, const TerrainDesc& terrain,
                        const glm::dvec3& eye, double fovYDeg, int imageHeight,
                        ScreenSpaceErrorStats* stats = nullptr);

}  // namespace nebel
