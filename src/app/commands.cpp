// The subcommands: scene -> renderer -> frames -> image (and stats), and the file inspectors.
#include "app/commands.h"

#include "core/camera.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "core/tonemap.h"
#include "optics/reference.h"
#include "render/renderer.h"
#include "vk/context.h"
#include "volume/procedural_volume.h"
#include "volume/vdb_volume.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <unistd.h>

namespace nebel {

std::string lowerExtension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = char(std::tolower((unsigned char)c));
  return ext;
}

void writeTextAtomic(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail("{}: cannot write", path.string());
    out << text;
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      fail("{}: write failed", path.string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    fail("{}: cannot write ({})", path.string(), ec.message());
  }
}

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Progress on stderr for longer work, only on a terminal.
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled && ::isatty(2)), start_(Clock::now()) {}
  void update(const char* what, int done, int total) {
    if (!enabled_ || msSince(start_) < 1000.0) return;
    std::fprintf(stderr, "\r%s %d/%d", what, done, total);
    shown_ = true;
  }
  ~Progress() {
    if (shown_) std::fprintf(stderr, "\r\033[K");
  }

 private:
  bool enabled_;
  bool shown_ = false;
  Clock::time_point start_;
};

// Scene set-up shared by render and reference: the scene with command-line sizes, and its meshes.
SceneDesc loadSceneFor(const std::string& file, const std::vector<std::string>& overrides, int width, int height) {
  SceneDesc scene = loadScene(file, overrides);
  if (width) scene.image.width = width;
  if (height) scene.image.height = height;
  Camera::fromDesc(scene.camera, scene.image.width, scene.image.height);  // validates before any heavy work
  return scene;
}

std::vector<LatticeMesh> loadMeshes(const SceneDesc& scene, bool verbose) {
  std::vector<LatticeMesh> meshes;
  for (const VolumeDesc& v : scene.volumes) {
    Clock::time_point t0 = Clock::now();
    meshes.push_back(loadSceneVolume(v));
    if (verbose)
      std::fprintf(stderr, "nebel: %s grid '%s': %zu cells, %zu tets, %zu vertices in %.0f ms\n",
                   v.procedural.enabled ? ("procedural " + v.procedural.type).c_str() : v.file.c_str(), v.grid.c_str(), meshes.back().cells.size(), meshes.back().tetCount(), meshes.back().values.size(),
                   msSince(t0));
  }
  return meshes;
}

void checkOutputName(const std::string& output) {
  std::string ext = lowerExtension(output);
  if (ext != ".exr" && ext != ".png") fail("{}: unknown image format '{}' (use .exr or .png)", output, ext);
}

}  // namespace

namespace {

// One scene (one step of a series): meshes, renderer, frames, image and stats.
void renderScene(const RenderOptions& o, const SceneDesc& scene, const std::string& output, const std::string& statsFile,
                 Clock::time_point setupStart) {
  std::vector<LatticeMesh> meshes = loadMeshes(scene, o.common.verbose);
  size_t meshTets = 0, meshBytes = 0;
  for (const LatticeMesh& m : meshes) {
    meshTets += m.tetCount();
    meshBytes += m.cells.size() * sizeof(LatticeCell) + m.values.size() * (sizeof(float) + sizeof(glm::ivec3));
  }

  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  vk::Context ctx(co);
  Renderer renderer(ctx, scene, scene.image.width, scene.image.height, meshes);
  meshes.clear();  // uploaded
  double setupMs = msSince(setupStart);

  Progress progress(!o.common.quiet);
  FrameStats stats;
  std::map<std::string, double> passTotals;
  std::vector<std::string> passOrder;
  double frameTotalMs = 0.0;
  CameraDesc camera = scene.camera;
  for (int frame = 0; frame < o.frames; ++frame) {
    if (frame > 0 && o.orbitDeg != 0.0) camera = Camera::orbit(camera, o.orbitDeg);
    Clock::time_point t0 = Clock::now();
    bool last = frame + 1 == o.frames;
    CameraDesc next = o.orbitDeg != 0.0 ? Camera::orbit(camera, o.orbitDeg) : camera;
    renderer.renderFrame(camera, stats, /*measureLodError=*/!statsFile.empty() && last, last ? nullptr : &next);
    frameTotalMs += msSince(t0);
    for (auto& [name, ms] : stats.passMs) {
      if (!passTotals.count(name)) passOrder.push_back(name);
      passTotals[name] += ms;
    }
    progress.update("frame", frame + 1, o.frames);
  }
  ImageRGBA image = renderer.readback();
  for (float& v : image.pixels)
    if (!std::isfinite(v)) v = 0.0f;  // never reached by design; a last guard that no NaN is written

  if (ctx.validationMessageCount() > 0)
    fail("{} Vulkan validation message(s) while rendering {}", ctx.validationMessageCount(), o.scene);

  DisplaySettings display{scene.image.exposureEv, scene.image.tonemap};
  writeImage(output, image, display);

  if (!statsFile.empty()) {
    nlohmann::ordered_json j;
    j["device"] = ctx.summary.name;
    j["device_type"] = ctx.summary.type;
    j["scene"] = o.scene;
    j["width"] = scene.image.width;
    j["height"] = scene.image.height;
    j["frames"] = o.frames;
    j["frame_ms"] = frameTotalMs / o.frames;
    j["setup_ms"] = setupMs;
    nlohmann::ordered_json passes = nlohmann::ordered_json::object();
    for (const auto& name : passOrder) passes[name] = passTotals[name] / o.frames;
    j["passes"] = passes;
    j["tets"] = stats.tets;
    j["prisms"] = stats.prisms;
    nlohmann::ordered_json layers = nlohmann::ordered_json::array();
    for (const auto& [name, count] : stats.fogLayerPrisms) layers.push_back({{"name", name}, {"prisms", count}});
    j["fog_layers"] = layers;
    j["lod_error_px"] = scene.quality.lodErrorPixels;
    j["triangles"] = stats.triangles;
    j["tets_per_s"] = frameTotalMs > 0 ? double(stats.tets) / (frameTotalMs / o.frames) * 1e3 : 0.0;
    if (stats.lodErrorMeasured)  // the last frame's terrain LOD against the full-resolution map
      j["terrain_error_px"] = {{"max", stats.lodErrorMaxPixels}, {"mean", stats.lodErrorMeanPixels}};
    j["mesh_tets"] = meshTets;
    j["bytes_per_tet"] = meshTets ? double(renderer.volumeGpuBytes()) / double(meshTets) : 0.0;
    j["cpu_mesh_bytes_per_tet"] = meshTets ? double(meshBytes) / double(meshTets) : 0.0;
    j["volume_gpu_bytes"] = renderer.volumeGpuBytes();
    j["validation"] = ctx.validationEnabled();
    writeTextAtomic(statsFile, j.dump(2) + "\n");
  }
  if (o.common.verbose) {
    std::fprintf(stderr, "nebel: set-up %.1f ms, %.2f ms a frame over %d frame(s)\n", setupMs, frameTotalMs / o.frames, o.frames);
    for (const auto& name : passOrder) std::fprintf(stderr, "nebel:   %-16s %8.3f ms GPU\n", name.c_str(), passTotals[name] / o.frames);
  }
}

}  // namespace

int runRender(const RenderOptions& o) {
  checkOutputName(o.output);
  if (!o.statsFile.empty() && std::filesystem::path(o.statsFile) == std::filesystem::path(o.output))
    fail("--stats {}: the same file as the output image", o.statsFile);
  Clock::time_point setupStart = Clock::now();
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  int steps = seriesSteps(scene);
  if (steps == 0) {
    renderScene(o, scene, o.output, o.statsFile, setupStart);
    return 0;
  }
  // A time series: one image per step, named by the output's {frame} field.
  if (o.output.find("{frame") == std::string::npos)
    fail("-o {}: the scene is a time series of {} steps; put a {{frame}} field in the output name, e.g. "
         "storm_{{frame:02}}.png", o.output, steps);
  for (int step = 0; step < steps; ++step) {
    int frame = seriesFrame(scene, step);
    std::string output = formatFrame(o.output, frame, "-o");
    std::string stats = o.statsFile.empty() ? "" : formatFrame(o.statsFile, frame, "--stats");
    renderScene(o, sceneAtStep(scene, step), output, stats, step == 0 ? setupStart : Clock::now());
    if (!o.common.quiet) std::fprintf(stderr, "nebel: step %d/%d -> %s\n", step + 1, steps, output.c_str());
  }
  return 0;
}

int runReference(const ReferenceOptions& o) {
  checkOutputName(o.output);
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  std::vector<LatticeMesh> meshes = loadMeshes(scene, o.common.verbose);
  Clock::time_point t0 = Clock::now();
  ImageRGBA image = renderReference(scene, meshes);
  if (o.common.verbose) std::fprintf(stderr, "nebel: reference in %.0f ms\n", msSince(t0));
  writeImage(o.output, image, DisplaySettings{scene.image.exposureEv, scene.image.tonemap});
  return 0;
}

int runInfo(const std::string& file) {
  std::filesystem::path path(file);
  if (!std::filesystem::exists(path)) fail("{}: no such file", file);
  std::string ext = lowerExtension(path);
  if (ext == ".json") {
    SceneDesc s = loadScene(path);
    std::printf("%s: scene, %dx%d, %zu volume(s)%s%s%s\n", file.c_str(), s.image.width, s.image.height, s.volumes.size(),
                s.ground.enabled ? ", ground" : "", s.sky.enabled ? ", sky" : "", s.sun.enabled ? ", sun" : "");
    return 0;
  }
  if (ext == ".exr") {
    ImageRGBA img = readExr(path);
    std::printf("%s: OpenEXR, %dx%d RGBA float\n", file.c_str(), img.width, img.height);
    return 0;
  }
  if (ext == ".png") {
    int w, h, c;
    readPng(path, w, h, c);
    std::printf("%s: PNG, %dx%d, %d channel(s)\n", file.c_str(), w, h, c);
    return 0;
  }
  if (ext == ".vdb") {
    std::vector<GridSummary> grids = describeVdbFile(path);
    std::printf("%s: OpenVDB, %zu grid(s)\n", file.c_str(), grids.size());
    for (const GridSummary& g : grids) {
      std::printf("  %s: %s, %s, %llu active voxels, index bbox [%d %d %d]..[%d %d %d], voxel size [%g %g %g], %s",
                  g.name.c_str(), g.valueType.c_str(), g.gridClass.c_str(), (unsigned long long)g.activeVoxels,
                  g.indexMin.x, g.indexMin.y, g.indexMin.z, g.indexMax.x, g.indexMax.y, g.indexMax.z, g.voxelSize.x,
                  g.voxelSize.y, g.voxelSize.z, g.transformType.c_str());
      if (g.hasValueRange) std::printf(", values %g..%g", g.minValue, g.maxValue);
      std::printf("\n");
    }
    return 0;
  }
  fail("{}: unknown file type '{}' (nebel info reads .json, .exr, .png, .vdb)", file, ext);
}

int runDevices() {
  auto devices = vk::Context::listDevices();
  for (size_t i = 0; i < devices.size(); ++i)
    std::printf("%zu: %s (%s, %s) Vulkan %u.%u\n", i, devices[i].name.c_str(), devices[i].type.c_str(),
                devices[i].driver.c_str(), VK_API_VERSION_MAJOR(devices[i].apiVersion), VK_API_VERSION_MINOR(devices[i].apiVersion));
  return 0;
}

}  // namespace nebel
