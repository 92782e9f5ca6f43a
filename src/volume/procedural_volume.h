// Volumes a scene generates instead of reading ("procedural" in a volume): the noise clouds of
// `nebel mkcloud`, meshed in memory.
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

namespace nebel {

// The mesh of desc.procedural (world = desc.worldFromFile x the cloud's own frame, base at y = 0).
LatticeMesh proceduralCloudMesh(const VolumeDesc& desc);

// loadVolumeMesh or proceduralCloudMesh, whichever the description asks for, checked as a whole: the grid
// budget, and a cloud's largest extinction (absorption x the largest density) at most
// kMaxExtinctionPerMetre. `index`: the volume's place in scene.volumes (messages name volumes.N).
LatticeMesh loadSceneVolume(const VolumeDesc& desc, size_t index);

}  // namespace nebel
