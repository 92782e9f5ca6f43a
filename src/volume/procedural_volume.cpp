// Procedural clouds: the CloudField of cloudgen.h sampled at its voxel centres, then the same lattice
// mesh (and value policy) as a file's grid.
#include "volume/procedural_volume.h"

#include "core/enum_names.h"
#include "core/error.h"
#include "volume/cloudgen.h"
#include "volume/pvm.h"
#include "volume/vdb_volume.h"

#include <glm/gtc/matrix_transform.hpp>
#include <tbb/parallel_for.h>

#include <fstream>

namespace nebel {

LatticeMesh proceduralCloudMesh(const VolumeDesc& desc) {
  CloudSpec spec;
  spec.type = desc.procedural.type;
  spec.seed = desc.procedural.seed;
  spec.size = desc.procedural.size;
  CloudField field(spec);
  glm::ivec3 n = field.layout().dims;
  checkGridBudget(n, fmt::format("procedural {} (size {})", enumName(desc.procedural.type), desc.procedural.size));
  std::vector<float> values(size_t(n.x) * n.y * n.z);
  tbb::parallel_for(0, n.z, [&](int k) {
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i)
        values[size_t(i) + size_t(n.x) * (size_t(j) + size_t(n.y) * k)] = float(desc.densityScale) * field.densityAt(i, j, k);
  });
  glm::dvec3 origin = field.voxelCentre(0, 0, 0);
  glm::dmat4 fileFromIndex = glm::scale(glm::translate(glm::dmat4(1.0), origin), glm::dvec3(field.layout().voxelSize));
  return buildLatticeMesh(n, values, desc.worldFromFile * fileFromIndex);
}

namespace {

bool isPvmFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  char magic[4] = {};
  in.read(magic, 4);
  return in.gcount() == 4 && magic[0] == 'P' && magic[1] == 'V' && magic[2] == 'M';
}

// A PVM volume (Röttger's format, as `nebel import` reads it): values raw / max possible x
// density_scale; voxel (i, j, k) at (i, j, k) x the file's voxel scales in the file's frame.
LatticeMesh pvmMesh(const VolumeDesc& desc) {
  DenseVolume vol = readPvm(desc.file);
  checkVoxelMap(glm::scale(glm::dmat4(1.0), vol.scale), desc.worldFromFile, desc.file.string());
  glm::ivec3 n = vol.dims;
  checkGridBudget(n, desc.file.string());
  std::vector<float> values(size_t(vol.voxelCount()));
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i)
        values[size_t(i) + size_t(n.x) * (size_t(j) + size_t(n.y) * size_t(k))] = float(desc.densityScale) * vol.value(i, j, k);
  return buildLatticeMesh(n, values, desc.worldFromFile * glm::scale(glm::dmat4(1.0), vol.scale));
}

}  // namespace

LatticeMesh loadSceneVolume(const VolumeDesc& desc, size_t index) {
  LatticeMesh mesh;
  if (desc.procedural.enabled) {
    mesh = proceduralCloudMesh(desc);
  } else if (desc.array) {
    const ArrayVolume& a = *desc.array;
    const std::string what = fmt::format("volumes.{} (array '{}')", index, desc.arrayName);
    checkVoxelMap(a.fileFromIndex, desc.worldFromFile, what);
    checkGridBudget(a.dims, what);
    std::vector<float> values(a.values.size());
    for (size_t i = 0; i < values.size(); ++i) values[i] = float(desc.densityScale) * a.values[i];
    mesh = buildLatticeMesh(a.dims, values, desc.worldFromFile * a.fileFromIndex);
  } else {
    if (!std::filesystem::exists(desc.file)) fail("{}: no such file", desc.file.string());
    mesh = isPvmFile(desc.file) ? pvmMesh(desc) : loadVolumeMesh(desc);
  }
  // The budget on the mesh's own lattice (the non-zero voxels' box and one point around it), for every
  // source: the loaders checked what they allocate before (a dense grid's voxels, a VDB's active box).
  const std::string what = desc.procedural.enabled ? fmt::format("procedural {}", enumName(desc.procedural.type))
                            : desc.array             ? fmt::format("array '{}'", desc.arrayName)
                                                     : desc.file.string();
  checkGridBudget(mesh.vertexDims, what);
  if (desc.refine > 1) mesh = refineLatticeMesh(mesh, desc.refine, fmt::format("volumes.{} ({})", index, what));
  // A cloud's extinction k f is the renderers' product, not a number of the scene: bounded as an
  // emissive volume's absorption is (density_scale 1e12 gave 7e10 per metre; the reference's image
  // broke into speckles, and float's squares of it overflow beyond 1e19).
  if (desc.optics == VolumeOptics::Cloud) {
    const float densest = mesh.maxValue();
    const double rhoMax = desc.cloudExtinction * double(densest);
    if (rhoMax > kMaxExtinctionPerMetre)
      fail("volumes.{} ({}): optics cloud: its largest extinction, absorption {:g} x the largest density {:g} "
           "(density_scale {:g} x value), is {:g} per metre; at most {:g}",
           index, what, desc.cloudExtinction, densest, desc.densityScale, rhoMax, kMaxExtinctionPerMetre);
  }
  return mesh;
}

}  // namespace nebel
