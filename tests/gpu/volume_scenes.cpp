// Small in-memory volume scenes for the GPU tests.
#include "volume_scenes.h"

#include "core/enum_names.h"
#include "optics/reference.h"
#include "volume/vdb_volume.h"

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

namespace nebel::test {

LatticeMesh boxMesh(glm::ivec3 n, double voxel, const std::function<float(int, int, int)>& value, glm::dvec3 origin) {
  std::vector<float> values(size_t(n.x) * n.y * n.z);
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) values[size_t(x) + size_t(n.x) * (size_t(y) + size_t(n.y) * z)] = value(x, y, z);
  glm::dmat4 worldFromIndex = glm::scale(glm::translate(glm::dmat4(1.0), origin), glm::dvec3(voxel));
  return buildLatticeMesh(n, values, worldFromIndex);
}

SceneDesc volumeScene(glm::dvec3 eye, glm::dvec3 centre, TransferRGB emission, TransferScalar absorption,
                      VolumeMethod method) {
  SceneDesc s;
  s.image.width = 64;
  s.image.height = 48;
  s.image.background = {0.1f, 0.15f, 0.3f};
  s.camera.position = eye;
  s.camera.lookAt = centre;
  s.camera.fovYDeg = 40.0;
  s.camera.nearMetres = 0.05;
  s.camera.farMetres = 1000.0;
  VolumeDesc v;
  v.file = "in-memory";
  v.emission = std::move(emission);
  v.absorption = std::move(absorption);
  v.method = method;
  s.volumes.push_back(v);
  // The seed's primitive unless a test asks for another (the scene default is bricks): the tests of the
  // lattice source (its sort, its slabs) go through here.
  s.quality.primitive = VolumePrimitive::Tets;
  return s;
}

TransferRGB rampEmission(glm::vec3 atOne) {
  TransferRGB t;
  t.knots = {0.0f, 1.0f};
  t.values = {glm::vec3(0.0f), atOne};
  return t;
}

TransferScalar rampAbsorption(float atOne) {
  TransferScalar t;
  t.knots = {0.0f, 1.0f};
  t.values = {0.0f, atOne};
  return t;
}

float noiseBlob(int x, int y, int z, double centre, double width) {
  double r2 = (x - centre) * (x - centre) + (y - centre) * (y - centre) + (z - centre) * (z - centre);
  float v = float(std::exp(-r2 / width)) * (0.6f + 0.4f * hashNoise(x, y, z, 7));
  return v < 0.08f ? 0.0f : v;
}

void noiseBlobTransfer(TransferRGB& e, TransferScalar& rho) {
  e.knots = {0.0f, 0.3f, 0.6f, 1.0f};
  e.values = {glm::vec3(0.0f), glm::vec3(1.2f, 0.3f, 0.1f), glm::vec3(0.4f, 0.8f, 1.5f), glm::vec3(2.0f)};
  rho.knots = {0.0f, 0.5f, 1.0f};
  rho.values = {0.0f, 2.0f, 8.0f};
}

PixelBudget pixelBudget(VolumeMethod m) {
  if (m == VolumeMethod::Exact) return {1e-3, 1e-3};
  return {2.0 / 255.0, 1.0 / 255.0};
}

const char* methodName(VolumeMethod m) {
  return enumName(m).data();  // the table's names are string literals
}

std::vector<Variant> allVariants() {
  std::vector<Variant> v;
  for (const EnumName<VolumePrimitive>& p : kVolumePrimitiveNames)
    for (const EnumName<VolumeMethod>& m : kVolumeMethodNames) v.push_back({m.value, p.value});  // every method
  return v;
}

std::string variantName(const Variant& v) {
  return std::string(methodName(v.method)) + "_" + std::string(enumName(v.primitive));
}

ReferenceComparison renderAgainstReference(vk::Context& ctx, const SceneDesc& scene, const std::vector<LatticeMesh>& meshes,
                                           double threshold) {
  ReferenceComparison c;
  FrameStats stats;
  c.gpu = renderGpu(ctx, scene, &stats, meshes);
  c.ref = renderReference(scene, meshes);
  c.diff = compareImages(c.gpu, c.ref, threshold, /*withAlpha=*/true, /*relative=*/true);
  c.tets = stats.tets;
  return c;
}

float hashNoise(int x, int y, int z, uint32_t seed) {
  uint32_t h = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u ^ uint32_t(z) * 83492791u ^ seed * 2654435761u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  h ^= h >> 15;
  return float(h & 0xFFFFFFu) / float(0xFFFFFF);
}

}  // namespace nebel::test
