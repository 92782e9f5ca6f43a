// The nebel subcommands; main.cpp parses the command line into these option structs.
#pragma once

#include "core/scene.h"
#include "volume/lattice_mesh.h"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace nebel {

namespace vk {
class Context;
}

struct CommonOptions {
  std::string device;  // --device NAME|INDEX
  bool verbose = false;
  bool quiet = false;
};

struct RenderOptions {
  CommonOptions common;
  std::string scene;
  std::string output;
  int width = 0;   // 0 = from the scene
  int height = 0;
  int frames = 0;           // --frames; 0: not given (one frame, or the camera path's length)
  std::string frameRange;   // --frame-range FIRST:LAST[:STEP]
  double fps = 24.0;        // --fps: an animation frame's time is its number / fps
  double orbitDeg = 0.0;
  std::string statsFile;
  std::string layers;       // --layers beauty,volumes,...|all: a multi-layer EXR a frame
  std::vector<std::string> overrides;
};

struct ReferenceOptions {
  CommonOptions common;
  std::string scene;
  std::string output;
  int width = 0;
  int height = 0;
  std::string terrainLod = "full";  // --terrain-lod: the full-resolution terrain, or the frame's LOD mesh
  std::vector<std::string> overrides;
};

// `nebel bench`: the scene at a sweep of quality settings, each timed and compared with the reference;
// one CSV row per setting (docs/accuracy.md).
struct BenchOptions {
  CommonOptions common;
  std::string scene;
  std::string csv;
  int width = 0;
  int height = 0;
  int frames = 3;  // timed frames per setting (after one untimed frame)
  std::vector<std::string> overrides;
};

// One row of `nebel bench` (and nebel.bench in Python): a setting, its time and its error against the
// reference (linear radiance).
struct BenchRow {
  std::string setting;
  std::vector<std::string> overrides;
  double frameMs = 0.0, setupMs = 0.0;
  uint64_t tets = 0, prisms = 0, triangles = 0;
  double maxErr = 0.0, rmse = 0.0, p99Err = 0.0, refMax = 0.0;
  std::string reference;  // "cpu" (the oracle, full-resolution terrain), or "gpu-exact" and its own overrides
};
// The sweep of `nebel bench`: sceneWith(extra) is the scene with the setting's overrides applied;
// `meshes` its volumes (no setting changes them); `what` names the scene in messages.
std::vector<BenchRow> benchSweep(vk::Context& ctx, const std::function<SceneDesc(const std::vector<std::string>&)>& sceneWith,
                                 const std::vector<LatticeMesh>& meshes, int frames, bool quiet, const std::string& what);

// Shared by the subcommands and the viewer: a path's extension in lower case (".exr"), and a text
// file written whole or not at all (a temporary file renamed over it; UserError naming the path).
std::string lowerExtension(const std::filesystem::path& p);
void writeTextAtomic(const std::filesystem::path& path, const std::string& text);

int runRender(const RenderOptions& options);
int runReference(const ReferenceOptions& options);
int runBench(const BenchOptions& options);
int runInfo(const std::string& file);
int runDevices();

}  // namespace nebel
