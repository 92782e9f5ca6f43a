// `nebel reference`: the CPU renderer in double precision, the oracle of all pixel tests.
//
// ONE ATMOSPHERE. Along every pixel's ray all media (every volume, the ground fog and each fog layer,
// the haze) act as one medium whose emission E(t) and extinction K(t) (per RGB channel: the haze's is
// RGB) are the sums of theirs, and the pixel is the exact integral
//   L = integral_0^tEnd E(t) exp(-integral_0^t K) dt + exp(-integral_0^tEnd K) x behind.
//
// Rays. Pixel (i, j): dir = Camera::rayDirection(i + 0.5, j + 0.5) (planar depth t along eye + t dir,
// world distance t |dir|). The nearest opaque surface with planar depth in [near, far] ends the ray:
// the terrain (below) or the ground plane (groundHitDepth), whichever is nearer; a surface nearer than
// `near` is clipped as the GPU's rasteriser clips it (the ray sees past it). Behind lies that surface's
// radiance, else the sky (skyRadiance(normalize(dir)), or the background). Volumes and fog are clipped
// to [near, tEnd] as the GPU clips them; the haze starts at the eye (t = 0).
//
// Media.
// - Volumes: each ray is mapped into lattice coordinates (inverse of the affine worldFromLattice: still
//   a line, same t), cut at every integer plane of the vertex bbox (all crossings, sorted; each
//   interval's cell is found from its midpoint, so rays exactly through vertices, along edges or
//   axis-parallel need no special cases: they only make zero-length intervals, which are skipped), and
//   in each non-empty cell cut again at the planes u_i = u_j into pieces inside single Kuhn tets
//   (kuhn.h): s (a cloud's f and g) is linear along each piece. Emission e(s), extinction rho(s) (the
//   transfer functions); `optics: cloud`: emission albedo x g x k f, extinction k f. VolumeMethod::Pcp
//   volumes are emission only (no extinction; their light is still dimmed by the media in front).
// - Terrain: the opaque height field, one-sided (seen from above, as the GPU culls its back faces), in
//   one of two meshes (ReferenceTerrainLod): `full`, TerrainLod::buildFullResolution (every grid cell,
//   true heights: the height field itself), or `frame`, the LOD mesh the GPU draws this frame
//   (TerrainLod::build(eye, frustum planes, terrain.lod.res)). Rays meet its triangles through a BVH
//   (bvh.h, median split, double). Shaded as glsl/terrain.frag: the vertex normals are the area-weighted
//   sums of the face normals, normalized and turned up (TerrainRenderer::uploadTerrainMesh), interpolated
//   by the hit's barycentrics and normalized; the albedo is the texture (sRGB texels decoded, then
//   bilinear at level 0 with clamp to edge: the GPU's texture has one level and a linear sampler, so
//   this is its filter, in double rather than the sampler's fixed-point weights) or terrain.albedo; L =
//   albedo (ambient + sun.color sun.intensity max(n.l, 0)) (glsl/shading.glsl surfaceRadiance).
// - Fog (the ground fog on the terrain's mesh, each fog.layers entry on its own LOD mesh, built the same
//   two ways at the layer's res): a prism per fogged triangle (foggedTriangle: fog at a corner), bottom
//   = surface + displace, top = bottom + max(thickness, 0) per vertex, vertical walls, its 5 planes as
//   fog_prisms.cpp writePrisms makes them (a degenerate face, e.g. the wall over an edge with no fog at
//   either end, bounds nothing). A layer's medium is the UNION of its prisms along the ray (the
//   intervals each prism's planes clip, found through a BVH over the prisms' boxes, merged: shared walls
//   do not count twice), constant inside: emission `emission` per metre, extinction `absorption` for
//   `preintegrated`, none for the pcp forms. `mip` is no integral along a ray: refused (UserError).
// - Haze: extinction beta(y) = density rayleigh exp(-(y - sea_level) / scale_height) per channel, all of
//   it scattering, and the source S = sun.color sun.intensity 3/16 (1 + cos^2 theta) + ambient / 2
//   constant along the ray (theta between dir and the sun; glsl/haze.glsl hazeSource with the frame's
//   sunRadiance = color x intensity and ambient): emission beta(y) S. Off where density is 0.
//
// Surface rays integrate [0, tHit]: with the haze alone, L_surface T + S (1 - T) (glsl/terrain.frag);
// the ground plane gets the haze too (on the GPU it does not yet).
// Sky rays: the sky gradient already IS the atmosphere seen along the whole ray. Model: the haze goes on
// to infinity and L_sky is what the eye sees through all of it with nothing else on the ray. Behind
// tEnd (the far end of the last other medium on the ray) only haze remains; call X the radiance
// arriving at tEnd from beyond it, T_h(a, b) the haze's transmittance and T_o(a, b) the other media's.
// Then L_sky = S (1 - T_h(0, tEnd)) + T_h(0, tEnd) X (the haze alone in front of X), and the pixel is
//   L = integral_0^tEnd E exp(-integral K) dt + T_o(0, tEnd) T_h(0, tEnd) X
//     = integral_0^tEnd E exp(-integral K) dt + T_o(0, tEnd) (L_sky - S (1 - T_h(0, tEnd))).
// With no other media the integral is S (1 - T_h) and L = L_sky exactly (such a ray is L_sky, not
// integrated at all); a transparent medium changes nothing; any tEnd beyond the last medium gives the
// same L. (The factor is T_o, the media OTHER than the haze: with the haze's own T_h in it as well, a
// ray with no media would come out S (1 - T_h) + T_h (L_sky - S (1 - T_h)), not L_sky.)
// Alpha = 1 - mean over R, G, B of the transmittance of the media in front of what is behind: on a
// surface ray the haze's included (terrain.frag's A), on a sky ray not (the haze is part of the sky,
// which is alpha 0 like the background); without haze 1 - T = alphaFromTau(tau), as before.
//
// Integration. The ray is split at every boundary of every medium (volume pieces, fog interval ends,
// near, tEnd; and inside a volume piece at the transfer functions' knots where it is integrated
// numerically) and the elementary intervals composited front to back (radiance, per-channel optical
// depth). On each: one volume piece alone: SegmentIntegrator / integrateCloudSegment (segment.h), so a
// scene of volumes that do not overlap gives the image of the code before one atmosphere bit for bit;
// constant fog alone: e / rho (1 - exp(-rho L)), e L at rho = 0; the haze alone: haze.glsl's closed form
// (optical depth beta(start) L (1 - exp(-x)) / x, x = L dir.y / (|dir| scale_height); radiance
// S (1 - T)); anything else (volumes that overlap, a volume in fog or haze, fog in haze): the summed E
// and K by 8-point Gauss-Legendre on equal sub-intervals of optical depth <= 0.25 (any channel) over
// which the haze's exponential also changes by at most e^0.25, the optical depth to each node in closed
// form (linear parts exactly, the haze's exponential exactly), the transmittance carried exactly.
// Accuracy: 8-point Gauss-Legendre on exp(-a x) over a sub-interval whose exponent changes by 0.25 errs
// by ~1e-30 relative, so the result is exact to double rounding (~1e-14 relative, tested at 1e-9 against
// an independent quadrature in tests/optics/test_reference_media.cpp, and by convergence to 1e-12).
// Cost: the full-resolution terrain holds about 170 bytes a grid point (mesh, world positions, normals,
// BVH) and each fog layer ~40 bytes a fogged triangle; building them is serial. Measured (2 cores):
// scenes/yukon.json (1025^2 grid points) 2.4 s and 490 MB peak at 128 x 96, nearly all of it the set-up
// (`frame`: 0.13 s); scenes/default.json 0.8-1.2 s (0.37 s before, without terrain and fog).
#pragma once

#include "core/camera.h"
#include "core/enum_table.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/scene.h"
#include "optics/segment.h"
#include "optics/volume_shadow.h"
#include "volume/lattice_mesh.h"

#include <glm/glm.hpp>

#include <memory>
#include <span>
#include <utility>
#include <vector>

namespace nebel {

struct SunHorizon;
struct TerrainData;
struct TerrainMesh;

// Which terrain (and fog layer) meshes the reference intersects: the full-resolution height field, or
// the LOD mesh the GPU draws for this frame's camera (`nebel reference --terrain-lod`).
enum class ReferenceTerrainLod { Full, Frame };
constexpr EnumName<ReferenceTerrainLod> kReferenceTerrainLodNames[] = {
    {ReferenceTerrainLod::Full, "full"}, {ReferenceTerrainLod::Frame, "frame"}};
constexpr auto enumTable(ReferenceTerrainLod) { return std::span(kReferenceTerrainLodNames); }

// A media segment along a ray: planar-depth interval [t0, t1] and its integral.
struct RaySegment {
  double t0 = 0.0, t1 = 0.0;
  SegmentResult result;
  int volume = 0;
};

// The media's integral over part of a ray: radiance, optical depth per channel (the haze's included)
// and the optical depth of the media other than the haze (volumes and fog: one value for all channels).
struct MediaIntegral {
  glm::dvec3 radiance{0.0};
  glm::dvec3 opticalDepth{0.0};
  double otherOpticalDepth = 0.0;
};

// The nearest terrain point along a ray and its shading (without the haze).
struct SurfaceHit {
  double t = -1.0;  // planar depth; < 0: no hit
  glm::dvec3 normal{0.0, 1.0, 0.0};
  glm::dvec3 albedo{0.0};
  glm::dvec3 radiance{0.0};
};

class ReferenceRenderer {
 public:
  // `meshes`: one per scene.volumes[i] (same order); kept by reference: must outlive the renderer. The
  // terrain and its fog come from `terrain` when given (used during construction only), else from
  // loadTerrain(scene) where the scene has a terrain. Throws UserError for a scene it has no reference
  // of (a `mip` fog layer), naming the key.
  ReferenceRenderer(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes,
                    ReferenceTerrainLod terrainLod = ReferenceTerrainLod::Full, const TerrainData* terrain = nullptr);
  ~ReferenceRenderer();

  // Optics cloud: replaces volume v's g per vertex (by default the CPU lighting, computeVertexRadiance;
  // tests give the GPU's to isolate the raster's error from the lighting's).
  void setRadiance(int v, std::vector<glm::vec3> g);
  // Split every cell along its all-even to all-odd corner diagonal instead of Kuhn's 0 -> 7: the field
  // of the LOD hierarchy's leaves (src/volume/tet_hierarchy.h lodLeafField), for testing LOD renders.
  void setLeafDiagonals(bool on) { leafDiagonals_ = on; }
  // For tests: the numeric integrator's sub-interval optical depth and haze exponent step (0.25, 0.25).
  void setMixedQuadrature(double maxSubDepth, double maxHazeStep) {
    maxSubDepth_ = maxSubDepth;
    maxHazeStep_ = maxHazeStep;
  }

  // All volume segments along eye + t dir for t in [t0, t1], sorted by start t, each integrated alone.
  std::vector<RaySegment> segments(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const;
  // The volumes and fog on [t0, t1] as one medium (no haze): radiance and optical depth.
  SegmentResult traceMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const;
  // All media as one medium: volumes and fog on [t0, t1], the haze (if any) on [hazeFrom, t1].
  MediaIntegral integrateMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                               double hazeFrom) const;
  // The nearest terrain point with t in [tMin, tMax] (front faces only).
  SurfaceHit terrainHit(const glm::dvec3& eye, const glm::dvec3& dir, double tMin, double tMax) const;
  // Each `optics: cloud` volume's g per vertex (the CPU twin of the radiance pass), in the terrain's
  // shadow where given (the grid's sun horizon, as the renderer takes it).
  void lightClouds(const SunHorizon* terrainShadow);
  // Whether the sun reaches surface point p (unit normal there) past the terrain (its shadow): a ray to
  // the sun against the full-resolution mesh, or with the frame's LOD mesh the grid's sun horizon, as
  // the renderer shades it.
  bool sunPastTerrain(const glm::dvec3& p, const glm::dvec3& normal) const;
  // The sun's transmittance from point p through the volumes that cast a shadow (the renderer's:
  // optics/volume_shadow.h), exactly: the optical depth of each one's tets along the ray to the sun
  // (the GPU samples their sun-space maps). 1 where the scene has no volume shadows.
  double sunThroughVolumes(const glm::dvec3& p) const;
  // The fraction of the sky's light that reaches a horizontal surface at p past the volumes that occlude
  // it (the renderer's: optics/volume_shadow.h SkyShadows, the same K directions and weights), exactly:
  // 1 - sum_k c_k (1 - exp(-tau_k)), tau_k the optical depth of their tets along direction k. 1 where
  // the scene has no sky maps.
  double skyThroughVolumes(const glm::dvec3& p) const;
  // exp(-the optical depth of scene volumes `volumes`' tets from p along the unit direction `dir`).
  double transmittanceThroughVolumes(const glm::dvec3& p, const glm::dvec3& dir, const std::vector<int>& volumes) const;
  // The mesh terrainHit intersects (null without terrain), and fog layer k's (the ground fog first,
  // then fog.layers: the scene's order) with its union's intervals along a ray within [t0, t1].
  const TerrainMesh* terrainMesh() const;
  size_t fogLayerCount() const;
  const TerrainMesh& fogLayerMesh(size_t k) const;
  std::vector<std::pair<double, double>> fogIntervals(size_t k, const glm::dvec3& eye, const glm::dvec3& dir,
                                                      double t0, double t1) const;
  // The haze's source S for a ray direction (0 without haze).
  glm::dvec3 hazeSource(const glm::dvec3& dir) const;

  // One pixel sample at image point (x, y) in pixels: (rgb, alpha).
  glm::dvec4 tracePixel(const Camera& camera, double x, double y) const;
  // The whole image (TBB over rows); `progress`, where given, counts the rows (its total: the height).
  ImageRGBA render(Progress* progress = nullptr) const;

 private:
  struct Volume {
    const LatticeMesh* mesh = nullptr;
    glm::dmat4 latticeFromWorld{1.0};
    glm::ivec3 cellDims{0};
    std::vector<int32_t> cellIndex;  // dense (cellDims) -> index into mesh->cells, -1 = empty
    SegmentIntegrator integrator;
    bool emissiveOnly = false;
    bool cloud = false;                  // VolumeOptics::Cloud: g per vertex, rho = k f
    std::vector<glm::vec3> radiance;     // g per mesh vertex (computeVertexRadiance)
    std::vector<float> sunTransmittance; // and its sun transmittance (the phase's single scattering)
    PhaseDesc phase;
    double cloudK = 0.0;
    glm::dvec3 albedo{1.0};
  };
  // A piece of one volume inside one tet: s (a cloud's f) and g linear from t0 to t1.
  struct Piece {
    double t0, t1;
    double s0, s1;
    glm::dvec3 g0, g1;
  };
  struct Surfaces;  // the terrain, the fog layers and the haze (reference.cpp)
  struct Scratch;   // per-ray working memory
  static Scratch& threadScratch();  // one per thread

  void volumePieces(int v, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                    std::vector<Piece>& out) const;
  SegmentResult pieceResult(int v, const Piece& p, double a, double b, double metresPerT) const;
  // The volumes' pieces and the fog layers' unions on [t0, t1] into the scratch, then their sum with the
  // haze on [hazeFrom, t1] integrated (every gathered span within [t0, t1]).
  void gather(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1, Scratch& scratch) const;
  MediaIntegral sweep(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1, double hazeFrom,
                      Scratch& scratch) const;
  void fogUnion(size_t k, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                std::vector<std::pair<double, double>>& out) const;

  const SceneDesc& scene_;
  std::vector<Volume> volumes_;
  VolumeShadows volumeShadows_;  // the maps the clouds' lighting sees the other volumes through
  SkyShadows skyShadows_;        // and their sky maps
  std::unique_ptr<Surfaces> surfaces_;
  bool leafDiagonals_ = false;
  double maxSubDepth_ = 0.25, maxHazeStep_ = 0.25;
};

using ReferenceImage = ImageRGBA;  // rgba in ImageRGBA::pixels (w x h x 4, row 0 at the top)
ImageRGBA renderReference(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, Progress* progress = nullptr,
                          ReferenceTerrainLod terrainLod = ReferenceTerrainLod::Full);

}  // namespace nebel
