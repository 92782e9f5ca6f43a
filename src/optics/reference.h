// `nebel reference`: the CPU renderer in double precision, the oracle of all pixel tests.
//
// Pixel (i, j): dir = Camera::rayDirection(i + 0.5, j + 0.5) (planar depth t along eye + t dir, world
// distance t |dir|). The ray runs from planar depth near to min(far, ground hit); behind it lies the
// ground (groundRadiance at the hit) or the sky (skyRadiance(normalize(dir))). A ground hit nearer
// than `near` ends the ray at near with the ground behind it. rgb = media radiance + T x behind,
// alpha = 1 - T (T = transmittance of the media).
//
// Volumes: the ray is mapped into lattice coordinates (inverse of the affine worldFromLattice: still a
// line, same t), cut at every integer plane of the vertex bbox (all crossings, sorted; each interval's
// cell is found from its midpoint, so rays exactly through vertices, along edges or axis-parallel need
// no special cases: they only make zero-length intervals, which are skipped), and in each non-empty
// cell cut again at the planes u_i = u_j into pieces inside single Kuhn tets (kuhn.h). s at both ends
// comes from the tet's linear interpolation; integrateSegment does the rest. Segments are composited
// front to back; several volumes' segments are merged by their start t (overlapping volumes are not
// mixed: each segment is composited whole, in the order of its start). VolumeMethod::Pcp volumes are
// emission only: they absorb nothing (their own emission is still dimmed by absorbing media in front).
#pragma once

#include "core/camera.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/scene.h"
#include "optics/segment.h"
#include "volume/lattice_mesh.h"

#include <glm/glm.hpp>

#include <vector>

namespace nebel {

// A media segment along a ray: planar-depth interval [t0, t1] and its integral.
struct RaySegment {
  double t0 = 0.0, t1 = 0.0;
  SegmentResult result;
  int volume = 0;
};

class ReferenceRenderer {
 public:
  // `meshes`: one per scene.volumes[i] (same order); kept by reference: must outlive the renderer.
  ReferenceRenderer(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes);

  // Optics cloud: replaces volume v's g per vertex (by default the CPU lighting, computeVertexRadiance;
  // tests give the GPU's to isolate the raster's error from the lighting's).
  void setRadiance(int v, std::vector<glm::vec3> g);
  // Split every cell along its all-even to all-odd corner diagonal instead of Kuhn's 0 -> 7: the field
  // of the LOD hierarchy's leaves (src/volume/tet_hierarchy.h lodLeafField), for testing LOD renders.
  void setLeafDiagonals(bool on) { leafDiagonals_ = on; }

  // All media segments along eye + t dir for t in [t0, t1], sorted by start t.
  std::vector<RaySegment> segments(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const;
  // Their front-to-back composite (radiance, optical depth).
  SegmentResult traceMedia(const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1) const;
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
    double cloudK = 0.0;
    glm::dvec3 albedo{1.0};
  };
  void volumeSegments(int v, const glm::dvec3& eye, const glm::dvec3& dir, double t0, double t1,
                      std::vector<RaySegment>& out) const;

  const SceneDesc& scene_;
  std::vector<Volume> volumes_;
  bool leafDiagonals_ = false;
};

using ReferenceImage = ImageRGBA;  // rgba in ImageRGBA::pixels (w x h x 4, row 0 at the top)
ImageRGBA renderReference(const SceneDesc& scene, const std::vector<LatticeMesh>& meshes, Progress* progress = nullptr);

}  // namespace nebel
