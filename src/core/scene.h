// The scene description: plain structs parsed from a JSON scene file (docs/scene-format.md), with
// command-line overrides applied. Parsing, description and construction are separate steps: nothing
// here loads data files or touches the device.
#pragma once

#include "core/transfer.h"

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace nebel {

enum class Tonemap { None, Aces, Reinhard };

struct ImageDesc {
  int width = 512;
  int height = 384;
  glm::vec3 background{0.0f};  // linear radiance behind everything
  float exposureEv = 0.0f;     // PNG only: radiance x 2^ev before the tone map
  Tonemap tonemap = Tonemap::Aces;
};

struct CameraDesc {
  glm::dvec3 position{0.0, 2.0, 10.0};  // metres, world
  glm::dvec3 lookAt{0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  double fovYDeg = 45.0;  // vertical field of view
  double nearMetres = 0.1;  // planar distance along the view axis
  double farMetres = 100000.0;
};

// Sky gradient behind the scene, by the elevation of the view ray; absent: the background colour.
struct SkyDesc {
  bool enabled = false;
  glm::vec3 zenith{0.25f, 0.45f, 0.85f};
  glm::vec3 horizon{0.75f, 0.82f, 0.92f};
};

// An opaque, infinite ground plane y = height, Lambertian.
struct GroundDesc {
  bool enabled = false;
  double heightMetres = 0.0;
  glm::vec3 albedo{0.3f, 0.3f, 0.3f};
  double checkerMetres = 0.0;  // side of a checker pattern (albedo x 0.6 on odd squares); 0 = off
};

struct SunDesc {
  bool enabled = false;
  glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit, towards the sun
  glm::vec3 color{1.0f};
  float intensity = 3.0f;  // irradiance scale: sun radiance reaching a surface facing it = color x intensity
};

enum class VolumeMethod { Preintegrated, Exact, Pcp };

struct VolumeDesc {
  std::filesystem::path file;  // absolute (resolved against the scene file's folder)
  std::string grid = "density";
  TransferRGB emission;        // e(s): RGB radiance per metre
  TransferScalar absorption;   // rho(s): extinction per metre
  VolumeMethod method = VolumeMethod::Preintegrated;
  glm::dmat4 worldFromFile{1.0};  // "transform": world from the file's world space
  double densityScale = 1.0;      // s = densityScale x voxel value
};

struct QualityDesc {
  glm::ivec3 preintTable{128, 128, 64};  // (Sf, Sb, l) resolution of the pre-integration table
};

struct SceneDesc {
  std::filesystem::path file;  // the scene file ("" for scenes built in code)
  ImageDesc image;
  CameraDesc camera;
  SkyDesc sky;
  GroundDesc ground;
  SunDesc sun;
  glm::vec3 ambient{0.1f};  // sky irradiance on surfaces (radiance units), independent of the sky gradient
  std::vector<VolumeDesc> volumes;
  QualityDesc quality;
};

// Reads and validates a scene file; `overrides` are "key.path=value" strings (value: JSON, or a bare
// string). Throws UserError naming file:line:column or the key and the problem.
SceneDesc loadScene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});

// Same, from JSON text (`name` is used in messages; relative paths resolve against `baseDir`).
SceneDesc parseScene(const std::string& text, const std::string& name, const std::filesystem::path& baseDir,
                     const std::vector<std::string>& overrides = {});

}  // namespace nebel
