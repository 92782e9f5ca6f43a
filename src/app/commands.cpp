// The subcommands: scene -> renderer -> frames -> image (and stats), and the file inspectors.
#include "app/commands.h"

#include "app/outputs.h"
#include "core/camera.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/image_compare.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "core/temp_files.h"
#include "core/tonemap.h"
#include "optics/reference.h"
#include "render/renderer.h"
#include "render/volume_renderer.h"
#include "terrain/terrain_data.h"
#include "vk/context.h"
#include "vk/resources.h"
#include "volume/procedural_volume.h"
#include "volume/vdb_volume.h"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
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
  TrackedTemp tracked(tmp);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail("{}: cannot write ({})", path.string(), std::strerror(errno));
    out << text;
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      fail("{}: write failed", path.string());
    }
  }
  injectSignalInWrite();
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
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
    meshes.push_back(loadSceneVolume(v, meshes.size()));
    if (verbose)
      std::fprintf(stderr, "nebel: %s grid '%s': %zu cells, %zu tets, %zu vertices in %.0f ms\n",
                   v.procedural.enabled ? fmt::format("procedural {}", enumName(v.procedural.type)).c_str() : v.file.c_str(), v.grid.c_str(), meshes.back().cells.size(), meshes.back().tetCount(), meshes.back().values.size(),
                   msSince(t0));
  }
  return meshes;
}

// The sizes the user sets, against the device before anything is built, each error naming its key:
// the colour and depth targets (image.width x image.height) and a volume's pre-integration table
// (built as RGBA32F; an axis beyond maxImageDimension3D is clamped by the Renderer, with a notice).
// vk::Buffer and vk::Image check every allocation again, naming the allocation.
void checkOutputName(const std::string& output) {
  std::string ext = lowerExtension(output);
  if (ext != ".exr" && ext != ".png") fail("{}: unknown image format '{}' (use .exr or .png)", output, ext);
}

// The frame loop shared by render and bench: `frames` frames from `start`, turning orbitDeg a frame.
struct FrameRun {
  FrameStats stats;  // the last frame's
  std::vector<std::pair<std::string, double>> passMs;  // mean GPU ms a frame per pass, in frame order
  double frameMs = 0.0;                                // mean wall time a frame
};

FrameRun renderFrames(Renderer& renderer, const CameraDesc& start, int frames, double orbitDeg, bool measureLodError,
                      Progress* progress) {
  FrameRun run;
  std::map<std::string, double> passTotals;
  std::vector<std::string> passOrder;
  double totalMs = 0.0;
  CameraDesc camera = start;
  for (int frame = 0; frame < frames; ++frame) {
    if (frame > 0 && orbitDeg != 0.0) camera = Camera::orbit(camera, orbitDeg);
    Clock::time_point t0 = Clock::now();
    bool last = frame + 1 == frames;
    CameraDesc next = orbitDeg != 0.0 ? Camera::orbit(camera, orbitDeg) : camera;
    renderer.renderFrame(camera, run.stats, measureLodError && last, last ? nullptr : &next);
    totalMs += msSince(t0);
    for (auto& [name, ms] : run.stats.passMs) {
      if (!passTotals.count(name)) passOrder.push_back(name);
      passTotals[name] += ms;
    }
    if (progress) progress->update("frame", frame + 1, frames);
  }
  run.frameMs = totalMs / frames;
  for (const auto& name : passOrder) run.passMs.push_back({name, passTotals[name] / frames});
  return run;
}

// A non-finite pixel means a value of the scene overflowed float on the way (the load-time ranges of
// docs/scene-format.md exist to prevent it): an error, never an image with the pixels silently zeroed.
void checkFinite(const ImageRGBA& image, const std::string& what) {
  size_t bad = 0, firstBad = 0;
  for (size_t i = 0; i < image.pixels.size(); ++i)
    if (!std::isfinite(image.pixels[i]) && bad++ == 0) firstBad = i / 4;
  if (bad)
    fail("{}: {} of {} pixel values are not finite (NaN or infinite; the first at pixel ({}, {})): a scene value "
         "overflows the renderer's float range",
         what, bad, image.pixels.size(), firstBad % size_t(std::max(image.width, 1)),
         firstBad / size_t(std::max(image.width, 1)));
}

// The last frame's colour target, every pixel finite.
ImageRGBA readFinite(Renderer& renderer, const std::string& what) {
  ImageRGBA image = renderer.readback();
  checkFinite(image, what);
  return image;
}

}  // namespace

namespace {

// One scene (one step of a series): meshes, renderer, frames, image and stats.
void renderScene(const RenderOptions& o, const SceneDesc& scene, const std::string& output, const std::string& statsFile,
                 Clock::time_point setupStart) {
  std::vector<LatticeMesh> meshes = loadMeshes(scene, o.common.verbose);
  // The terrain's maps and LODs, like the meshes before the device (a bad map fails without one).
  std::shared_ptr<const TerrainData> terrain;
  if (scene.terrain.enabled) terrain = std::make_shared<const TerrainData>(loadTerrain(scene));
  size_t meshTets = 0, meshBytes = 0;
  for (const LatticeMesh& m : meshes) {
    meshTets += m.tetCount();
    meshBytes += m.cells.size() * sizeof(LatticeCell) + m.values.size() * (sizeof(float) + sizeof(glm::ivec3));
  }

  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  vk::Context ctx(co);
  Renderer::checkFitsDevice(ctx, scene, scene.image.width, scene.image.height);
  Renderer renderer(ctx, scene, scene.image.width, scene.image.height, meshes, std::move(terrain));
  meshes.clear();  // uploaded
  double setupMs = msSince(setupStart);
  if (!o.common.quiet)
    for (const std::string& notice : renderer.notices()) std::fprintf(stderr, "nebel: %s\n", notice.c_str());

  Progress progress(!o.common.quiet);
  FrameRun run = renderFrames(renderer, scene.camera, o.frames, o.orbitDeg, /*measureLodError=*/!statsFile.empty(), &progress);
  const FrameStats& stats = run.stats;
  ImageRGBA image = readFinite(renderer, o.scene);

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
    j["frame_ms"] = run.frameMs;
    j["setup_ms"] = setupMs;
    nlohmann::ordered_json passes = nlohmann::ordered_json::object();
    for (const auto& [name, ms] : run.passMs) passes[name] = ms;
    j["passes"] = passes;
    j["tets"] = stats.tets;
    j["prisms"] = stats.prisms;
    nlohmann::ordered_json layers = nlohmann::ordered_json::array();
    for (const auto& [name, count] : stats.fogLayerPrisms) layers.push_back({{"name", name}, {"prisms", count}});
    j["fog_layers"] = layers;
    j["notices"] = renderer.notices();
    j["lod_error_px"] = scene.quality.lodErrorPixels;
    j["triangles"] = stats.triangles;
    j["tets_per_s"] = run.frameMs > 0 ? double(stats.tets) / run.frameMs * 1e3 : 0.0;
    if (stats.lodErrorMeasured)  // the last frame's terrain LOD against the full-resolution map
      j["terrain_error_px"] = {{"max", stats.lodErrorMaxPixels}, {"mean", stats.lodErrorMeanPixels}};
    j["mesh_tets"] = meshTets;
    j["bytes_per_tet"] = meshTets ? double(renderer.volumeGpuBytes()) / double(meshTets) : 0.0;
    j["cpu_mesh_bytes_per_tet"] = meshTets ? double(meshBytes) / double(meshTets) : 0.0;
    j["volume_gpu_bytes"] = renderer.volumeGpuBytes();
    // What the scene made on the device: pre-integration tables, and the device memory held after the
    // frames (Buffer and Image allocations, total and by allocation name).
    std::set<VkImage> tables;  // volumes alike share one
    for (size_t i = 0; i < renderer.volumeCount(); ++i)
      if (VkImage t = renderer.volume(i).preintTable().handle()) tables.insert(t);
    j["tables"] = tables.size();
    j["device_bytes"] = ctx.liveDeviceBytes();
    nlohmann::ordered_json byName = nlohmann::ordered_json::object();
    for (const auto& [name, bytes] : ctx.liveDeviceBytesByName()) byName[name] = bytes;
    j["device_bytes_by_name"] = byName;
    j["validation"] = ctx.validationEnabled();
    writeTextAtomic(statsFile, j.dump(2) + "\n");
  }
  if (o.common.verbose) {
    std::fprintf(stderr, "nebel: set-up %.1f ms, %.2f ms a frame over %d frame(s)\n", setupMs, run.frameMs, o.frames);
    for (const auto& [name, ms] : run.passMs) std::fprintf(stderr, "nebel:   %-16s %8.3f ms GPU\n", name.c_str(), ms);
  }
}

}  // namespace

namespace {

// Every file `nebel render` writes, step by step (one step without a series): -o and --stats with
// {frame} formatted, named for messages.
std::vector<std::vector<NamedPath>> renderOutputs(const RenderOptions& o, const SceneDesc& scene) {
  const int steps = seriesSteps(scene);
  if (steps == 0) {
    std::vector<NamedPath> one = {{"-o", o.output}};
    if (!o.statsFile.empty()) one.push_back({"--stats", o.statsFile});
    return {one};
  }
  // A time series: one image (and stats file) per step, named by the {frame} field.
  if (o.output.find("{frame") == std::string::npos)
    fail("-o {}: the scene is a time series of {} steps; put a {{frame}} field in the output name, e.g. "
         "storm_{{frame:02}}.png", o.output, steps);
  if (!o.statsFile.empty() && o.statsFile.find("{frame") == std::string::npos)
    fail("--stats {}: the scene is a time series of {} steps; put a {{frame}} field in the stats name too, e.g. "
         "storm_{{frame:02}}.json", o.statsFile, steps);
  std::vector<std::vector<NamedPath>> out;
  for (int step = 0; step < steps; ++step) {
    const int frame = seriesFrame(scene, step);
    const std::string at = fmt::format(" (series frame {})", frame);
    std::vector<NamedPath> files = {{"-o" + at, formatFrame(o.output, frame, "-o")}};
    if (!o.statsFile.empty()) files.push_back({"--stats" + at, formatFrame(o.statsFile, frame, "--stats")});
    out.push_back(files);
  }
  return out;
}

}  // namespace

int runRender(const RenderOptions& o) {
  checkOutputName(o.output);
  if (!std::isfinite(o.orbitDeg) || std::abs(o.orbitDeg) > 360.0)
    fail("--orbit {}: must be a number of degrees in [-360, 360]", o.orbitDeg);
  Clock::time_point setupStart = Clock::now();
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  // Every output of every step checked against the others and the inputs, and staged (its folder
  // proven writable), before the first frame; all of them are renamed into place at the end.
  const std::vector<std::vector<NamedPath>> steps = renderOutputs(o, scene);
  std::vector<NamedPath> all;
  for (const auto& files : steps) all.insert(all.end(), files.begin(), files.end());
  checkOutputs(all, sceneInputs(scene));
  OutputStage stage;
  std::vector<std::pair<std::string, std::string>> staged;  // (image, stats) per step
  for (const auto& files : steps)
    staged.push_back({stage.stage(files[0]).string(), files.size() > 1 ? stage.stage(files[1]).string() : ""});
  if (seriesSteps(scene) == 0) {
    renderScene(o, scene, staged[0].first, staged[0].second, setupStart);
  } else {
    for (size_t step = 0; step < steps.size(); ++step) {
      renderScene(o, sceneAtStep(scene, int(step)), staged[step].first, staged[step].second,
                  step == 0 ? setupStart : Clock::now());
      if (!o.common.quiet)
        std::fprintf(stderr, "nebel: step %zu/%zu -> %s\n", step + 1, steps.size(), steps[step][0].path.c_str());
    }
  }
  stage.commit();
  return 0;
}

int runReference(const ReferenceOptions& o) {
  checkOutputName(o.output);
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  const NamedPath output{"-o", o.output};
  checkOutputs({output}, sceneInputs(scene));
  OutputStage stage;
  const std::filesystem::path staged = stage.stage(output);
  std::vector<LatticeMesh> meshes = loadMeshes(scene, o.common.verbose);
  Clock::time_point t0 = Clock::now();
  ImageRGBA image = renderReference(scene, meshes);
  checkFinite(image, o.scene);
  if (o.common.verbose) std::fprintf(stderr, "nebel: reference in %.0f ms\n", msSince(t0));
  writeImage(staged, image, DisplaySettings{scene.image.exposureEv, scene.image.tonemap});
  stage.commit();
  return 0;
}

namespace {

// One setting of `nebel bench`: a readable name, the --set overrides that make it, and those of its
// reference's field (empty: the scene's own; a terrain `res` row is judged against a finer terrain).
struct BenchSetting {
  std::string name;
  std::vector<std::string> overrides;
  std::vector<std::string> field;
};

std::vector<std::string> eachVolume(const SceneDesc& scene, const std::string& keyValue) {
  std::vector<std::string> out;
  for (size_t i = 0; i < scene.volumes.size(); ++i) out.push_back(fmt::format("volumes.{}.{}", i, keyValue));
  return out;
}

std::vector<std::string> joined(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// "key=name": a --set override choosing an enum value by its scene-file name.
template <NamedEnum E>
std::string choose(const char* key, E value) {
  return fmt::format("{}={}", key, enumName(value));
}

// Terrain `res` factors of the sweep, and the reference's (finer than every row).
constexpr double kTerrainResFactors[] = {1.0 / 16.0, 1.0 / 4.0, 1.0, 4.0};
constexpr double kTerrainReferenceResFactor = 16.0;

// The sweep: one knob at a time away from the scene's own settings, and only knobs the scene uses
// (no volumes: no method, table, LOD or sort rows; no terrain: no `res` rows).
std::vector<BenchSetting> benchSettings(const SceneDesc& scene) {
  std::vector<BenchSetting> out = {{"default", {}}};
  if (!scene.volumes.empty()) {
    auto allMethod = [&](VolumeMethod m) {
      return std::all_of(scene.volumes.begin(), scene.volumes.end(), [&](const VolumeDesc& v) { return v.method == m; });
    };
    for (VolumeMethod m : {VolumeMethod::Pcp, VolumeMethod::Preintegrated, VolumeMethod::Exact})
      if (!allMethod(m))
        out.push_back({choose("method", m), eachVolume(scene, choose("method", m))});
    // The table's knobs, with every volume pre-integrated.
    std::vector<std::string> preint = eachVolume(scene, choose("method", VolumeMethod::Preintegrated));
    for (int n : {16, 32, 64, 128, 256}) {
      glm::ivec3 t(n, n, n / 2);
      if (t == scene.quality.preintTable) continue;  // the scene's own: the default or method=preintegrated row
      out.push_back({fmt::format("table={}x{}x{}", t.x, t.y, t.z),
                     joined(preint, {fmt::format("quality.preint_table=[{},{},{}]", t.x, t.y, t.z)})});
    }
    if (scene.quality.preintPrecision == PreintPrecision::Float)
      out.push_back({choose("precision", PreintPrecision::Half),
                     joined(preint, {choose("quality.preint_precision", PreintPrecision::Half)})});
    if (scene.quality.preintLAxis == PreintLAxis::Log1p)
      out.push_back({choose("l_axis", PreintLAxis::Linear),
                     joined(preint, {choose("quality.preint_l_axis", PreintLAxis::Linear)})});
    for (double px : {0.5, 1.0, 2.0, 4.0, 8.0})
      if (px != scene.quality.lodErrorPixels) out.push_back({fmt::format("lod_error={}", px), {fmt::format("quality.lod_error={}", px)}});
    // The order matters only where the volumes sort (PCP adds in any order): centroid with pre-integration then.
    std::vector<std::string> sorted = allMethod(VolumeMethod::Pcp) ? preint : std::vector<std::string>{};
    if (scene.quality.sortKey == SortKey::Exact) {
      const std::string centroid = choose("quality.sort_key", SortKey::Centroid);
      // Equal cells' centre distances are an exact order (equal circumspheres: the power distance),
      // so with cells the centroid key only shows with tets; bricks have their octree's order.
      if (scene.quality.primitive == VolumePrimitive::Tets)
        out.push_back({choose("sort_key", SortKey::Centroid), joined(sorted, {centroid, "quality.lod_error=0"})});
      else
        out.push_back({choose("sort_key", SortKey::Centroid) + "+" + std::string(enumName(VolumePrimitive::Tets)),
                       joined(sorted, {centroid, "quality.lod_error=0",
                                       choose("quality.primitive", VolumePrimitive::Tets)})});
    }
    for (const EnumName<VolumePrimitive>& p : kVolumePrimitiveNames)
      if (p.value != scene.quality.primitive) out.push_back({choose("primitive", p.value), {choose("quality.primitive", p.value)}});
    // The bricks' knobs, with every volume drawn as bricks.
    const std::string bricks = choose("quality.primitive", VolumePrimitive::Bricks);
    for (int n : {4, 8, 16, 32, 64})
      if (n != scene.quality.brickSize)
        out.push_back({fmt::format("brick_size={}", n), {bricks, fmt::format("quality.brick_size={}", n)}});
    for (double px : {0.1, 0.5, 2.0})
      if (px != scene.quality.brickLodPixels)
        out.push_back({fmt::format("brick_lod={}", px), {bricks, fmt::format("quality.brick_lod={}", px)}});
  }
  if (scene.terrain.enabled) {
    std::vector<std::string> finer = {
        fmt::format("terrain.lod.res={:.17g}", scene.terrain.lodRes * kTerrainReferenceResFactor)};
    for (double f : kTerrainResFactors) {
      double res = scene.terrain.lodRes * f;
      out.push_back({fmt::format("terrain_res={:g}", res), {fmt::format("terrain.lod.res={:.17g}", res)}, finer});
    }
  }
  return out;
}

// A CSV field: quoted (quotes doubled) when it holds a comma, quote or newline.
std::string csvField(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

int runBench(const BenchOptions& o) {
  if (lowerExtension(o.csv) != ".csv") fail("--csv {}: the output must be a .csv file", o.csv);
  // The scene at a setting: the user's overrides, then the setting's; a series at its first step.
  auto sceneWith = [&](const std::vector<std::string>& extra) {
    SceneDesc s = loadSceneFor(o.scene, joined(o.overrides, extra), o.width, o.height);
    return seriesSteps(s) > 0 ? sceneAtStep(s, 0) : s;
  };
  SceneDesc base = sceneWith({});
  const NamedPath output{"--csv", o.csv};
  checkOutputs({output}, sceneInputs(loadSceneFor(o.scene, o.overrides, o.width, o.height)));
  OutputStage stage;
  const std::filesystem::path staged = stage.stage(output);
  std::vector<BenchSetting> settings = benchSettings(base);
  // No setting changes the volumes' data, so the meshes are loaded once.
  std::vector<LatticeMesh> meshes = loadMeshes(base, o.common.verbose);

  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  vk::Context ctx(co);
  struct Rendered {
    ImageRGBA image;
    FrameRun run;
    double setupMs = 0.0;
  };
  // One untimed frame first (pipelines warm, a cloud's radiance pass done), then `frames` timed ones.
  auto renderSetting = [&](const SceneDesc& scene) {
    Clock::time_point t0 = Clock::now();
    Renderer::checkFitsDevice(ctx, scene, scene.image.width, scene.image.height);
    Renderer renderer(ctx, scene, scene.image.width, scene.image.height, meshes);
    Rendered r;
    r.setupMs = msSince(t0);
    renderFrames(renderer, scene.camera, 1, 0.0, false, nullptr);
    r.run = renderFrames(renderer, scene.camera, o.frames, 0.0, false, nullptr);
    r.image = readFinite(renderer, o.scene);
    return r;
  };

  // The reference, once per field (the scene's, or a finer terrain's): every volume exact at full
  // resolution in the exact order. The CPU oracle (`nebel reference`) where it models the whole scene;
  // it draws no terrain or fog, so with those the GPU image at those settings stands in.
  const bool cpuReference = !base.terrain.enabled && !base.fog.enabled;
  std::vector<std::string> exactOverrides =
      joined(eachVolume(base, choose("method", VolumeMethod::Exact)),
             {"quality.lod_error=0", choose("quality.sort_key", SortKey::Exact)});
  std::map<std::vector<std::string>, std::pair<ImageRGBA, double>> references;  // field -> (image, max radiance)
  auto referenceFor = [&](const std::vector<std::string>& field) -> const std::pair<ImageRGBA, double>& {
    auto it = references.find(field);
    if (it != references.end()) return it->second;
    SceneDesc refScene = sceneWith(joined(field, exactOverrides));
    Clock::time_point t0 = Clock::now();
    ImageRGBA image = cpuReference ? renderReference(refScene, meshes) : renderSetting(refScene).image;
    double maxRadiance = 0.0;
    for (size_t p = 0; p < image.pixels.size(); ++p)
      if (p % 4 != 3) maxRadiance = std::max(maxRadiance, double(image.pixels[p]));
    if (!o.common.quiet)
      std::fprintf(stderr, "nebel bench: reference (%s%s%s) in %.0f ms\n", cpuReference ? "cpu" : "gpu, exact",
                   field.empty() ? "" : ", ", fmt::format("{}", fmt::join(field, ", ")).c_str(), msSince(t0));
    return references.emplace(field, std::make_pair(std::move(image), maxRadiance)).first->second;
  };

  std::string csv = "setting,overrides,frame_ms,setup_ms,tets,prisms,triangles,max_err,rmse,p99_err,ref_max,reference\n";
  for (size_t i = 0; i < settings.size(); ++i) {
    const BenchSetting& b = settings[i];
    const auto& [reference, refMax] = referenceFor(b.field);
    Rendered r = renderSetting(sceneWith(b.overrides));
    // Linear radiance (RGB): max and 99th percentile over pixels of the largest channel error, rms over channels.
    ImageDiff e = compareImages(r.image, reference);
    std::string referenceName = std::string(cpuReference ? "cpu" : "gpu-exact") + (b.field.empty() ? "" : ";") +
                                fmt::format("{}", fmt::join(b.field, ";"));
    csv += fmt::format("{},{},{:.4f},{:.1f},{},{},{},{:.6g},{:.6g},{:.6g},{:.6g},{}\n", csvField(b.name),
                       csvField(fmt::format("{}", fmt::join(b.overrides, ";"))), r.run.frameMs, r.setupMs,
                       r.run.stats.tets, r.run.stats.prisms, r.run.stats.triangles, e.maxAbs, e.rms, e.p99, refMax,
                       csvField(referenceName));
    if (!o.common.quiet)
      std::fprintf(stderr, "nebel bench: [%zu/%zu] %-22s %9.2f ms  %9llu tets  %7llu prisms  max %.3g  rms %.3g  p99 %.3g\n",
                   i + 1, settings.size(), b.name.c_str(), r.run.frameMs, (unsigned long long)r.run.stats.tets,
                   (unsigned long long)r.run.stats.prisms, e.maxAbs, e.rms, e.p99);
  }
  if (ctx.validationMessageCount() > 0)
    fail("{} Vulkan validation message(s) while benchmarking {}", ctx.validationMessageCount(), o.scene);
  writeTextAtomic(staged, csv);
  stage.commit();
  return 0;
}

int runInfo(const std::string& file) {
  std::filesystem::path path(file);
  if (!std::filesystem::exists(path)) fail("{}: no such file", file);
  if (std::filesystem::is_directory(path)) fail("{}: is a directory, not a file", file);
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
