// Procedural clouds: the CloudField of cloudgen.h sampled at its voxel centres, then the same lattice
// mesh (and value policy) as a file's grid.
#include "volume/procedural_volume.h"

#include "volume/cloudgen.h"
#include "volume/vdb_volume.h"

#include <glm/gtc/matrix_transform.hpp>
#include <tbb/parallel_for.h>

namespace nebel {

LatticeMesh proceduralCloudMesh(const VolumeDesc& desc) {
  CloudSpec spec;
  spec.type = parseCloudType(desc.procedural.type);
  spec.seed = desc.procedural.seed;
  spec.size = desc.procedural.size;
  CloudField field(spec);
  glm::ivec3 n = field.layout().dims;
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

LatticeMesh loadSceneVolume(const VolumeDesc& desc) {
  return desc.procedural.enabled ? proceduralCloudMesh(desc) : loadVolumeMesh(desc);
}

}  // namespace nebel
