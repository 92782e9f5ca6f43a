// Small volume scenes for GPU tests, built in memory (no files): a dense box of values on a lattice
// and a SceneDesc that views it.
#pragma once

#include "gpu_test.h"

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <functional>
#include <string>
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

// The pixel budgets of the volume methods against the reference (tests/gpu/test_volume_pixels.cpp
// states why): max and RMS error of RGB and alpha, relative where a value exceeds 1.
struct PixelBudget {
  double maxAbs;
  double rms;
};
PixelBudget pixelBudget(VolumeMethod m);
const char* methodName(VolumeMethod m);

// A method and a primitive: every way a volume is drawn, for parameterised pixel tests.
struct Variant {
  VolumeMethod method;
  VolumePrimitive primitive;
};
std::vector<Variant> allVariants();
std::string variantName(const Variant& v);  // "exact_cells"

// One frame on the GPU and the CPU reference of it, compared (RGB and alpha, relative above 1).
struct ReferenceComparison {
  ImageRGBA gpu, ref;
  ImageDiff diff;
  uint64_t tets = 0;
};
ReferenceComparison renderAgainstReference(vk::Context& ctx, const SceneDesc& scene, const std::vector<LatticeMesh>& meshes,
                                           double threshold);

// Deterministic value noise in [0, 1] (hash of the lattice point, smoothed): for "noise blob" scenes.
float hashNoise(int x, int y, int z, uint32_t seed);

}  // namespace nebel::test
