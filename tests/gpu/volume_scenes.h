// Small volume scenes for GPU tests, built in memory (no files): a dense box of values on a lattice
// and a SceneDesc that views it.
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <functional>
#include <vector>

namespace nebel::test {

// value(x, y, z) at voxel centres x, y, z in [0, n); voxel size `voxel` metres; voxel (0,0,0) at `origin`.
LatticeMesh boxMesh(glm::ivec3 n, double voxel, const std::function<float(int, int, int)>& value,
                    glm::dvec3 origin = glm::dvec3(0.0));

// 64x48, the camera looking at `centre` from `eye`, one volume with the given functions and method.
SceneDesc volumeScene(glm::dvec3 eye, glm::dvec3 centre, TransferRGB emission, TransferScalar absorption,
                      VolumeMethod method);

TransferRGB rampEmission(glm::vec3 atOne);     // e(s) = s x atOne
TransferScalar rampAbsorption(float atOne);   // rho(s) = s x atOne

// A Gaussian blob around `centre` (voxels) of variance `width` voxels^2, modulated by hashNoise and cut to
// 0 below 0.08, so the mesh has a ragged boundary: the "noise blob" of the GPU tests.
float noiseBlob(int x, int y, int z, double centre, double width);
// Its transfer functions: multi-knot emission and extinction (up to 8 per metre).
void noiseBlobTransfer(TransferRGB& emission, TransferScalar& absorption);

// Deterministic value noise in [0, 1] (hash of the lattice point, smoothed): for "noise blob" scenes.
float hashNoise(int x, int y, int z, uint32_t seed);

}  // namespace nebel::test
