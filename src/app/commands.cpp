// The subcommands: scene -> renderer -> frames -> image (and stats), and the file inspectors.
#include "app/commands.h"

#include "app/outputs.h"
#include "app/video.h"
#include "core/animation.h"
#include "core/camera.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/image_compare.h"
#include "core/image_io.h"
#include "core/progress.h"
#include "core/scene.h"
#include "core/temp_files.h"
#include "core/tonemap.h"
#include "core/version.h"
#include "optics/reference.h"
#include "optics/volume_shadow.h"
#include "render/renderer.h"
#include "render/volume_renderer.h"
#include "terrain/geotiff.h"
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
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <tuple>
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

// Scene set-up shared by render and reference: the scene with command-line sizes, and its meshes.
SceneDesc loadSceneFor(const std::string& file, const std::vector<std::string>& overrides, int width, int height) {
  SceneDesc scene = loadScene(file, overrides);
  resolveTerrainGeoreference(scene);  // a GeoTIFF's size and height scale, where the scene leaves them out
  if (width) scene.image.width = width;
  if (height) scene.image.height = height;
  resolveFov(scene.camera, scene.image.width, scene.image.height);  // fov_x_deg, focal_length_mm at the final size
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

// Frames' times: the last frame's stats, the mean wall time a frame and the mean GPU ms a frame by pass.
struct FrameRun {
  FrameStats stats;  // the last frame's
  std::vector<std::pair<std::string, double>> passMs;  // mean GPU ms a frame per pass, in frame order
  double frameMs = 0.0;                                // mean wall time a frame
};

// Adds frames up into a FrameRun (render's whole run or one frame of it, bench's timed frames).
class FrameTimes {
 public:
  void add(const FrameStats& stats, double wallMs) {
    last_ = stats;
    totalMs_ += wallMs;
    ++frames_;
    for (const auto& [name, ms] : stats.passMs) {
      if (!passTotals_.count(name)) passOrder_.push_back(name);
      passTotals_[name] += ms;
    }
  }
  FrameRun run() const {
    FrameRun r;
    r.stats = last_;
    r.frameMs = frames_ ? totalMs_ / frames_ : 0.0;
    for (const auto& name : passOrder_) r.passMs.push_back({name, passTotals_.at(name) / frames_});
    return r;
  }

 private:
  FrameStats last_;
  double totalMs_ = 0.0;
  int frames_ = 0;
  std::map<std::string, double> passTotals_;
  std::vector<std::string> passOrder_;
};

// Bench's frame loop: `frames` frames of one camera (each but the last telling the renderer the next).
FrameRun renderFrames(Renderer& renderer, const CameraDesc& camera, int frames) {
  FrameTimes times;
  for (int frame = 0; frame < frames; ++frame) {
    FrameStats stats;
    Clock::time_point t0 = Clock::now();
    renderer.renderFrame(camera, stats, false, frame + 1 == frames ? nullptr : &camera);
    times.add(stats, msSince(t0));
  }
  return times.run();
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

// The statistics file of a run (docs/cli.md): the device, the frames' times by pass, what was drawn,
// and the device memory held.
nlohmann::ordered_json renderStats(const vk::Context& ctx, const Renderer& renderer, const SceneDesc& scene,
                                   const std::string& sceneFile, int frames, const FrameRun& run, double setupMs,
                                   size_t meshTets, size_t meshBytes) {
  const FrameStats& stats = run.stats;
  nlohmann::ordered_json j;
  j["device"] = ctx.summary.name;
  j["device_type"] = ctx.summary.type;
  j["scene"] = sceneFile;
  j["width"] = scene.image.width;
  j["height"] = scene.image.height;
  j["frames"] = frames;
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
  j["interleaved_volumes"] = stats.interleavedVolumes;
  j["interleaved_slices"] = stats.interleavedSlices;
  j["tets_per_s"] = run.frameMs > 0 ? double(stats.tets) / run.frameMs * 1e3 : 0.0;
  if (stats.lodErrorMeasured)  // the last frame's terrain LOD against the full-resolution map
    j["terrain_error_px"] = {{"max", stats.lodErrorMaxPixels}, {"mean", stats.lodErrorMeanPixels}};
  j["mesh_tets"] = meshTets;
  j["bytes_per_tet"] = meshTets ? double(renderer.volumeGpuBytes()) / double(meshTets) : 0.0;
  j["cpu_mesh_bytes_per_tet"] = meshTets ? double(meshBytes) / double(meshTets) : 0.0;
  j["volume_gpu_bytes"] = renderer.volumeGpuBytes();
  // The volumes' shadow maps (optics/volume_shadow.h): how many, their bytes and their build (CPU, once).
  j["volume_shadow_maps"] = renderer.volumeShadows().maps.size();
  j["volume_shadow_bytes"] = renderer.volumeShadows().bytes();
  j["volume_shadow_ms"] = renderer.volumeShadowMs();
  // The sky maps (the volumes' occlusion of the sky): how many, their bytes on the CPU (the device holds
  // the surfaces' visibility grid: device_bytes_by_name "sky visibility") and their build (CPU, once).
  j["sky_shadow_maps"] = renderer.skyShadows().mapCount();
  j["sky_shadow_bytes"] = renderer.skyShadows().bytes();
  j["sky_shadow_ms"] = renderer.skyShadowMs();
  if (!renderer.skyVisibility().empty())  // the surfaces' grid: points a side and their spacing (metres)
    j["sky_visibility_grid"] = {{"size", renderer.skyVisibility().size},
                                {"spacing", {renderer.skyVisibility().spacing.x, renderer.skyVisibility().spacing.y}}};
  // The accurate lighting's random walks (quality.walks; on quality.walk_device, before the first frame
  // and, with a phase, again as the eye moves): paths a point, points, real collisions, time and runs,
  // over the lit clouds.
  if (scene.quality.walks > 0) {
    WalkStats walks;
    for (size_t i = 0; i < renderer.volumeCount(); ++i) {
      const WalkStats w = renderer.volume(i).walkStats();
      walks.points += w.points, walks.collisions += w.collisions, walks.ms += w.ms, walks.runs += w.runs;
      walks.truncated += w.truncated;
    }
    j["lighting_walks"] = {{"paths", scene.quality.walks}, {"device", enumName(scene.quality.walkDevice)},
                           {"points", walks.points}, {"collisions", walks.collisions},
                           {"ms", walks.ms}, {"runs", walks.runs}, {"truncated", walks.truncated}};
  }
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
  return j;
}

// One image (or stats file) of a run: the frame it shows and the files it goes to ("" : none).
struct RenderJob {
  int frame = 0;      // the animation frame: its camera and (without `step`) its series files
  int step = -1;      // a series step (the series' own images), or -1
  std::string image;  // written after this frame; "" : not written (the frame only times)
  std::string stats;
};

// What a run renders and writes (docs/cli.md, "Animations"):
// - a scene with a time series and no animation options: one image per step, named by the series'
//   frame numbers (a frame field required);
// - else the frames of the animation (--frame-range, or 0 .. --frames - 1, or the camera path's
//   length at --fps, or the one frame 0): each written when -o has a frame field, all into a video for
//   .mp4 / .webm, else only the last.
struct RenderPlan {
  std::vector<RenderJob> jobs;
  bool video = false;
  bool single = false;   // one image, -o as given (no frame field): the last job's
  std::string runStats;  // one stats file for the whole run ("" : per job, or none)
};

RenderPlan planRender(const RenderOptions& o, const SceneDesc& scene) {
  RenderPlan plan;
  const int steps = seriesSteps(scene);
  const bool hasPath = !scene.cameraPath.keys.empty();
  const bool animated = o.frames > 0 || !o.frameRange.empty() || hasPath;
  plan.video = isVideoName(o.output);
  if (steps > 0 && !animated && !plan.video) {
    // A time series: one image (and stats file) per step, named by the {frame} field.
    const std::optional<std::string> image = framePattern(o.output);
    if (!image)
      fail("-o {}: the scene is a time series of {} steps; put a frame field in the output name, e.g. "
           "storm_{{frame:02}}.png (or storm_##.png, storm_%02d.png)", o.output, steps);
    const std::optional<std::string> stats = o.statsFile.empty() ? std::nullopt : framePattern(o.statsFile);
    if (!o.statsFile.empty() && !stats)
      fail("--stats {}: the scene is a time series of {} steps; put a frame field in the stats name too, e.g. "
           "storm_{{frame:02}}.json", o.statsFile, steps);
    for (int step = 0; step < steps; ++step) {
      const int frame = seriesFrame(scene, step);
      const std::string at = fmt::format(" (series frame {})", frame);
      plan.jobs.push_back({0, step, formatFrame(*image, frame, "-o" + at), stats ? formatFrame(*stats, frame, "--stats" + at) : ""});
    }
    return plan;
  }
  // The animation's frames: --frames, else the path's length when every frame is written (a pattern,
  // a video), else the one frame 0 (a still of the path's start).
  int length = o.frames;
  const bool everyFrame = plan.video || framePattern(o.output).has_value();
  if (length == 0)
    length = hasPath && (everyFrame || !o.frameRange.empty())
                 ? int(std::floor(std::max(0.0, pathDuration(scene.cameraPath)) * o.fps + 1e-9)) + 1
                 : 1;
  constexpr int kMaxFrames = 1000000;
  if (length > kMaxFrames)
    fail("camera.path: {} s at --fps {} is {} frames (at most {})", pathDuration(scene.cameraPath), o.fps, length, kMaxFrames);
  std::vector<int> frames;
  if (o.frameRange.empty()) {
    for (int f = 0; f < length; ++f) frames.push_back(f);
  } else {
    const FrameRange r = parseFrameRange(o.frameRange, "--frame-range");
    if ((o.frames > 0 || hasPath) && r.last >= length)
      fail("--frame-range {}: frame {} is beyond the animation, whose frames are 0..{} ({})", o.frameRange, r.last,
           length - 1, o.frames > 0 ? "--frames" : fmt::format("camera.path at --fps {}", o.fps));
    if ((int64_t(r.last) - r.first) / r.step >= kMaxFrames)
      fail("--frame-range {}: more than {} frames", o.frameRange, kMaxFrames);
    for (int f = r.first; f <= r.last; f += r.step) frames.push_back(f);
  }
  const std::optional<std::string> image = plan.video ? std::nullopt : framePattern(o.output);
  const std::optional<std::string> stats = o.statsFile.empty() ? std::nullopt : framePattern(o.statsFile);
  if (stats && !image && !plan.video)
    fail("--stats {}: has a frame field, but -o {} has none (one image is written: give it one stats file)", o.statsFile,
         o.output);
  if (!stats) plan.runStats = o.statsFile;
  plan.single = !image && !plan.video;
  for (size_t i = 0; i < frames.size(); ++i) {
    RenderJob job{frames[i], -1, "", ""};
    const std::string at = fmt::format(" (frame {})", frames[i]);
    if (image) job.image = formatFrame(*image, frames[i], "-o" + at);
    else if (i + 1 == frames.size() && !plan.video) job.image = o.output;
    if (stats) job.stats = formatFrame(*stats, frames[i], "--stats" + at);
    plan.jobs.push_back(job);
  }
  return plan;
}

// --layers: the names asked for, in the order of kLayerNames ("all": every one). Checked against the
// output (EXR only) and the scene (max-intensity fog is no compositing operation) before any work.
constexpr const char* kLayerNames[] = {"beauty", "volumes", "fog", "haze", "surfaces", "depth", "transmittance"};

std::set<std::string> parseLayers(const RenderOptions& o, const SceneDesc& scene) {
  std::set<std::string> out;
  if (o.layers.empty()) return out;
  std::stringstream list(o.layers);
  for (std::string name; std::getline(list, name, ',');) {
    if (name == "all") {
      out.insert(std::begin(kLayerNames), std::end(kLayerNames));
      continue;
    }
    if (std::find_if(std::begin(kLayerNames), std::end(kLayerNames), [&](const char* n) { return name == n; }) ==
        std::end(kLayerNames))
      fail("--layers {}: unknown layer '{}' (layers: {}, or all)", o.layers, name, fmt::join(kLayerNames, ", "));
    out.insert(name);
  }
  if (out.empty()) fail("--layers: name at least one layer ({}, or all)", fmt::join(kLayerNames, ", "));
  if (lowerExtension(o.output) != ".exr")
    fail("--layers {}: render layers are written as one multi-layer EXR a frame; -o {} is not .exr", o.layers, o.output);
  if (scene.fog.enabled) {
    std::vector<const FogLayerDesc*> layers;
    if (scene.fog.hasGround()) layers.push_back(&scene.fog);
    for (const FogLayerDesc& l : scene.fog.layers) layers.push_back(&l);
    for (const FogLayerDesc* l : layers)
      if (l->method == FogMethod::Mip)
        fail("--layers: fog layer '{}' uses method \"mip\" (the maximum of the fog and what is behind it), which is "
             "not composited over what is behind it and so is no layer; use a pcp method or preintegrated",
             l->name.empty() ? "ground" : l->name);
  }
  return out;
}

// OpenEXR's camera (left-handed: x right, y up, z along the view) and NDC ((0, 0) the top left corner
// of the image, (1, 1) the bottom right; z / w = 1), as Imath's row-vector matrices, row-major.
std::pair<std::array<float, 16>, std::array<float, 16>> exrCameraMatrices(const Camera& c) {
  glm::dmat4 cameraFromWorld(1.0);  // column-vector form, glm's [column][row]
  const glm::dvec3 axes[3] = {c.right, c.up, c.forward};
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) cameraFromWorld[k][r] = axes[r][k];
    cameraFromWorld[3][r] = -glm::dot(axes[r], c.eye);
  }
  const double tanX = c.tanHalfFovY * c.aspect, tanY = c.tanHalfFovY;
  glm::dmat4 ndcFromCamera(0.0);
  ndcFromCamera[0][0] = 0.5 / tanX;
  ndcFromCamera[2][0] = 0.5;
  ndcFromCamera[1][1] = -0.5 / tanY;
  ndcFromCamera[2][1] = 0.5;
  ndcFromCamera[2][2] = 1.0;
  ndcFromCamera[2][3] = 1.0;
  auto rowVector = [](const glm::dmat4& m) {  // Imath: p' = p M, so M is the transpose
    std::array<float, 16> a;
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) a[size_t(r * 4 + k)] = float(m[r][k]);
    return a;
  };
  return {rowVector(cameraFromWorld), rowVector(ndcFromCamera * cameraFromWorld)};
}

// The frame and its layers as one EXR's channels: the beauty unprefixed (R, G, B, A), the others as
// compositors name them (volumes.R ...; haze.AR, .AG, .AB its opacity per channel, haze.A their mean;
// depth.Z, depth.media; transmittance.R ...). The README has the formula that recombines them.
ExrLayers layerChannels(const ImageRGBA& beauty, const Renderer::Layers& l, const std::set<std::string>& names,
                        const Camera& camera, const std::string& sceneFile) {
  ExrLayers exr;
  exr.width = beauty.width;
  exr.height = beauty.height;
  const size_t n = size_t(beauty.width) * size_t(beauty.height);
  auto channel = [&](const std::string& name, const ImageRGBA& from, int c) {
    std::vector<float>& v = exr.channels[name];
    v.resize(n);
    for (size_t i = 0; i < n; ++i) v[i] = from.pixels[i * 4 + size_t(c)];
  };
  auto rgba = [&](const std::string& prefix, const ImageRGBA& from) {
    for (int c = 0; c < 4; ++c) channel(prefix + "RGBA"[c], from, c);
  };
  if (names.count("beauty")) rgba("", beauty);
  if (names.count("volumes")) rgba("volumes.", l.volumes);
  if (names.count("fog")) rgba("fog.", l.fog);
  if (names.count("haze")) {
    for (int c = 0; c < 3; ++c) channel(std::string("haze.") + "RGB"[c], l.hazeScatter, c);
    channel("haze.A", l.hazeAlpha, 3);
    for (int c = 0; c < 3; ++c) channel(std::string("haze.A") + "RGB"[c], l.hazeAlpha, c);
  }
  if (names.count("surfaces")) rgba("surfaces.", l.surfaces);
  if (names.count("depth")) {
    channel("depth.Z", l.distance, 0);
    channel("depth.media", l.mediaDistance, 0);
  }
  if (names.count("transmittance"))
    for (int c = 0; c < 3; ++c) channel(std::string("transmittance.") + "RGB"[c], l.transmittance, c);
  std::tie(exr.worldToCamera, exr.worldToNDC) = exrCameraMatrices(camera);
  exr.strings["software"] = std::string("nebel ") + kVersion;
  exr.strings["nebelScene"] = sceneFile;
  exr.strings["comments"] = fmt::format("nebel {} render layers of {}", kVersion, sceneFile);
  return exr;
}

// The volume files a job's scene reads: a series' step changes them, and with them the renderer.
std::vector<std::string> volumeFiles(const SceneDesc& scene) {
  std::vector<std::string> files;
  for (const VolumeDesc& v : scene.volumes) files.push_back(v.file.string());
  return files;
}

void renderPlan(const RenderOptions& o, const SceneDesc& scene, const RenderPlan& plan, Clock::time_point setupStart) {
  const int width = scene.image.width, height = scene.image.height;
  const std::set<std::string> layers = parseLayers(o, scene);
  if (!layers.empty() && plan.video) fail("--layers: -o {} is a video; layers are written as EXR frames", o.output);
  auto sceneOf = [&](const RenderJob& job) {
    if (job.step >= 0) return sceneAtStep(scene, job.step);
    return seriesSteps(scene) > 0 ? sceneAtFrame(scene, job.frame, o.fps) : scene;
  };
  // Every frame's camera first: a path that passes through its look_at fails before any work.
  std::vector<CameraDesc> cameras;
  for (const RenderJob& job : plan.jobs) {
    cameras.push_back(cameraAtFrame(scene, job.frame, o.fps, o.orbitDeg));
    try {
      Camera::fromDesc(cameras.back(), width, height);
    } catch (const UserError& e) {
      fail("{}: frame {} (t = {:g} s): {}", o.scene, job.frame, job.frame / o.fps, e.what());
    }
  }
  std::string ffmpeg = plan.video ? findFfmpeg("-o " + o.output) : "";
  // Every output checked against the others and the inputs before the first frame. Frame files are
  // each written whole when their frame is done (an animation stopped half way keeps its finished
  // frames); the video, a single image and the run's stats file are renamed into place at the end.
  std::vector<NamedPath> outputs;
  for (const RenderJob& job : plan.jobs) {
    const std::string at = job.step >= 0 ? fmt::format(" (series frame {})", seriesFrame(scene, job.step))
                           : plan.single ? std::string()
                                         : fmt::format(" (frame {})", job.frame);
    if (!job.image.empty()) outputs.push_back({"-o" + at, job.image});
    if (!job.stats.empty()) outputs.push_back({"--stats" + at, job.stats});
  }
  if (plan.video) outputs.push_back({"-o", o.output});
  if (!plan.runStats.empty()) outputs.push_back({"--stats", plan.runStats});
  std::vector<NamedPath> inputs = sceneInputs(scene);
  checkOutputs(outputs, inputs);
  // Staged now (each folder proven writable before any work), renamed at the end: the video, the run's
  // stats, a single image, and a series' images (a series' steps land together, as one result).
  OutputStage atEnd;
  const std::string videoPath = plan.video ? atEnd.stage({"-o", o.output}).string() : "";
  const std::string runStatsPath = plan.runStats.empty() ? "" : atEnd.stage({"--stats", plan.runStats}).string();
  std::vector<std::string> stagedImage(plan.jobs.size()), stagedStats(plan.jobs.size());
  for (size_t i = 0; i < plan.jobs.size(); ++i) {
    const RenderJob& job = plan.jobs[i];
    if (job.step < 0 && !plan.single) continue;
    if (!job.image.empty()) stagedImage[i] = atEnd.stage({"-o", job.image}).string();
    if (!job.stats.empty()) stagedStats[i] = atEnd.stage({"--stats", job.stats}).string();
  }
  if (!plan.single && !plan.jobs.empty() && plan.jobs[0].step < 0) {  // an animation's frame files
    OutputStage probe;
    if (!plan.jobs[0].image.empty()) probe.stage({"-o", plan.jobs[0].image});
    if (!plan.jobs[0].stats.empty()) probe.stage({"--stats", plan.jobs[0].stats});
  }

  // The terrain's maps and LODs once (no option changes them), before the device: a bad map fails
  // without one.
  std::shared_ptr<const TerrainData> terrain;
  if (scene.terrain.enabled) terrain = std::make_shared<const TerrainData>(loadTerrain(scene));
  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  vk::Context ctx(co);
  Renderer::checkFitsDevice(ctx, scene, width, height);

  std::unique_ptr<VideoEncoder> encoder;
  if (plan.video)
    encoder = std::make_unique<VideoEncoder>(ffmpeg, videoPath, lowerExtension(o.output).substr(1), "-o " + o.output,
                                             width, height, o.fps);
  const DisplaySettings display{scene.image.exposureEv, scene.image.tonemap};
  std::unique_ptr<Renderer> renderer;
  std::vector<std::string> rendererFiles;
  size_t meshTets = 0, meshBytes = 0;
  double setupMs = 0.0;
  FrameTimes runTimes;  // over the whole run
  // Several frames (an animation, a series): a line a frame, or one rewritten line on a terminal.
  Progress progress("nebel", !plan.jobs.empty() && plan.jobs[0].step >= 0 ? "step" : "frame", int64_t(plan.jobs.size()),
                    !o.common.quiet);
  for (size_t i = 0; i < plan.jobs.size(); ++i) {
    const RenderJob& job = plan.jobs[i];
    const SceneDesc jobScene = sceneOf(job);
    if (!renderer || volumeFiles(jobScene) != rendererFiles) {  // the first job, or a new series step
      Clock::time_point t0 = i == 0 ? setupStart : Clock::now();
      renderer.reset();
      std::vector<LatticeMesh> meshes = loadMeshes(jobScene, o.common.verbose);
      meshTets = meshBytes = 0;
      for (const LatticeMesh& m : meshes) {
        meshTets += m.tetCount();
        meshBytes += m.cells.size() * sizeof(LatticeCell) + m.values.size() * (sizeof(float) + sizeof(glm::ivec3));
      }
      renderer = std::make_unique<Renderer>(ctx, jobScene, width, height, meshes, terrain);
      rendererFiles = volumeFiles(jobScene);
      setupMs = msSince(t0);
      if (!o.common.quiet && i == 0)
        for (const std::string& notice : renderer->notices()) std::fprintf(stderr, "nebel: %s\n", notice.c_str());
    }
    // The next frame's camera, when the same renderer draws it: its terrain LOD starts now.
    const bool last = i + 1 == plan.jobs.size();
    const CameraDesc* next = !last && plan.jobs[i + 1].step == job.step ? &cameras[i + 1] : nullptr;
    FrameStats stats;
    Clock::time_point t0 = Clock::now();
    const bool measureLod = !job.stats.empty() || (last && !plan.runStats.empty());
    renderer->renderFrame(cameras[i], stats, measureLod, next);
    const double frameMs = msSince(t0);
    runTimes.add(stats, frameMs);
    const std::string what = job.step >= 0 ? fmt::format("{} (series frame {})", o.scene, seriesFrame(scene, job.step))
                                           : fmt::format("{} (frame {})", o.scene, job.frame);
    if (!job.image.empty() || encoder) {
      ImageRGBA image = readFinite(*renderer, what);
      if (encoder) encoder->addFrame(toDisplayBytes(image, display));
      if (!job.image.empty()) {
        auto write = [&](const std::filesystem::path& path) {
          if (layers.empty()) return writeImage(path, image, display);
          const Renderer::Layers l = renderer->renderLayers();
          for (const ImageRGBA* layer :
               {&l.surfaces, &l.hazeScatter, &l.hazeAlpha, &l.fog, &l.volumes, &l.distance, &l.mediaDistance, &l.transmittance})
            checkFinite(*layer, what + " (render layers)");
          writeExrLayers(path, layerChannels(image, l, layers, Camera::fromDesc(cameras[i], width, height), o.scene));
        };
        if (stagedImage[i].empty()) {
          OutputStage frameStage;  // written whole, then renamed into place
          write(frameStage.stage({"-o", job.image}));
          frameStage.commit();
        } else {
          write(stagedImage[i]);
        }
      }
    }
    if (!job.stats.empty()) {
      FrameTimes one;
      one.add(stats, frameMs);
      const std::string text =
          renderStats(ctx, *renderer, jobScene, o.scene, 1, one.run(), setupMs, meshTets, meshBytes).dump(2) + "\n";
      if (stagedStats[i].empty()) {
        OutputStage frameStage;
        writeTextAtomic(frameStage.stage({"--stats", job.stats}), text);
        frameStage.commit();
      } else {
        writeTextAtomic(stagedStats[i], text);
      }
    }
    if (ctx.validationMessageCount() > 0)
      fail("{} Vulkan validation message(s) while rendering {}", ctx.validationMessageCount(), what);
    progress.advance();
  }
  const FrameRun run = runTimes.run();
  if (encoder) encoder->finish();
  if (!runStatsPath.empty())
    writeTextAtomic(runStatsPath, renderStats(ctx, *renderer, sceneOf(plan.jobs.back()), o.scene, int(plan.jobs.size()), run,
                                              setupMs, meshTets, meshBytes).dump(2) + "\n");
  atEnd.commit();
  if (o.common.verbose) {
    std::fprintf(stderr, "nebel: set-up %.1f ms, %.2f ms a frame over %zu frame(s)\n", setupMs, run.frameMs, plan.jobs.size());
    for (const auto& [name, ms] : run.passMs) std::fprintf(stderr, "nebel:   %-16s %8.3f ms GPU\n", name.c_str(), ms);
  }
}

}  // namespace

int runRender(const RenderOptions& o) {
  if (!isVideoName(o.output)) checkOutputName(o.output);
  if (!std::isfinite(o.orbitDeg) || std::abs(o.orbitDeg) > 360.0)
    fail("--orbit {}: must be a number of degrees in [-360, 360]", o.orbitDeg);
  if (!(std::isfinite(o.fps) && o.fps > 0.0 && o.fps <= 1000.0)) fail("--fps {}: must be in (0, 1000]", o.fps);
  Clock::time_point setupStart = Clock::now();
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  renderPlan(o, scene, planRender(o, scene), setupStart);
  return 0;
}

int runReference(const ReferenceOptions& o) {
  checkOutputName(o.output);
  const std::optional<ReferenceTerrainLod> lod = parseEnum<ReferenceTerrainLod>(o.terrainLod);
  if (!lod) fail("--terrain-lod {}: must be {}", o.terrainLod, enumNameList<ReferenceTerrainLod>());
  const ReferenceTerrainLod terrainLod = *lod;
  SceneDesc scene = loadSceneFor(o.scene, o.overrides, o.width, o.height);
  const NamedPath output{"-o", o.output};
  checkOutputs({output}, sceneInputs(scene));
  OutputStage stage;
  const std::filesystem::path staged = stage.stage(output);
  std::vector<LatticeMesh> meshes = loadMeshes(scene, o.common.verbose);
  Clock::time_point t0 = Clock::now();
  ImageRGBA image = [&] {  // the progress line cleared before the messages after it
    Progress progress("nebel reference", "row", scene.image.height, !o.common.quiet, Progress::Lines::EachTenth);
    return renderReference(scene, meshes, &progress, terrainLod);
  }();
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
    for (double step : {0.25, 0.5, 1.0, 2.0})
      if (step != scene.quality.brickStep)
        out.push_back({fmt::format("brick_step={}", step), {bricks, fmt::format("quality.brick_step={}", step)}});
    // The depth slices of overlapping volumes (a row only where there are two to overlap).
    if (scene.volumes.size() > 1)
      for (int n : {1, 4, 8, 16, 32, 64})
        if (n != scene.quality.overlapSlices)
          out.push_back({fmt::format("overlap_slices={}", n), {fmt::format("quality.overlap_slices={}", n)}});
    // The volumes' shadow maps (a row only where the scene has them): columns a side, and off.
    if (sceneHasVolumeShadows(scene)) {
      for (int n : {0, 64, 128, 512})
        if (n != scene.quality.shadowMap)
          out.push_back({fmt::format("shadow_map={}", n), {fmt::format("quality.shadow_map={}", n)}});
      for (int n : {8, 64})
        if (n != scene.quality.shadowSlices)
          out.push_back({fmt::format("shadow_slices={}", n), {fmt::format("quality.shadow_slices={}", n)}});
    }
    // The sky's occlusion maps (a row only where the scene has them): columns a side, and off.
    if (sceneHasSkyShadows(scene))
      for (int n : {0, 16, 256})
        if (n != scene.quality.skyMap)
          out.push_back({fmt::format("sky_map={}", n), {fmt::format("quality.sky_map={}", n)}});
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

// Whether the CPU oracle models the scene: all of it but a `mip` fog layer (ReferenceRenderer refuses
// those: a maximum is no integral along the ray).
bool oracleModels(const SceneDesc& scene) {
  if (!scene.fog.enabled) return true;
  if (scene.fog.hasGround() && scene.fog.method == FogMethod::Mip) return false;
  return std::none_of(scene.fog.layers.begin(), scene.fog.layers.end(),
                      [](const FogLayerDesc& l) { return l.method == FogMethod::Mip; });
}

// A CSV field: quoted (quotes doubled) when it holds a comma, quote or newline.
std::string csvField(const std::string& v) {
  if (v.find_first_of(",\"\n") == std::string::npos) return v;
  std::string q = "\"";
  for (char c : v) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

std::vector<BenchRow> benchSweep(vk::Context& ctx, const std::function<SceneDesc(const std::vector<std::string>&)>& sceneWith,
                                 const std::vector<LatticeMesh>& meshes, int frames, bool quiet, const std::string& what) {
  SceneDesc base = sceneWith({});
  std::vector<BenchSetting> settings = benchSettings(base);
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
    renderFrames(renderer, scene.camera, 1);
    r.run = renderFrames(renderer, scene.camera, frames);
    r.image = readFinite(renderer, what);
    return r;
  };

  // The reference: every volume exact at full resolution in the exact order. The CPU oracle (`nebel
  // reference`, the full-resolution terrain and its fog) wherever it models the scene, once: no
  // setting changes what it draws (a terrain `res` row is judged against the height field itself).
  // A scene it refuses (a `mip` fog layer: no integral along the ray) gets the GPU image at those
  // settings instead, once per field (the scene's, or a finer terrain's for the `res` rows).
  const bool cpuReference = oracleModels(base);
  std::vector<std::string> exactOverrides =
      joined(eachVolume(base, choose("method", VolumeMethod::Exact)),
             {"quality.lod_error=0", choose("quality.sort_key", SortKey::Exact), "quality.overlap_slices=256"});
  std::map<std::vector<std::string>, std::pair<ImageRGBA, double>> references;  // field -> (image, max radiance)
  auto referenceFor = [&](const std::vector<std::string>& rowField) -> const std::pair<ImageRGBA, double>& {
    const std::vector<std::string> field = cpuReference ? std::vector<std::string>{} : rowField;
    auto it = references.find(field);
    if (it != references.end()) return it->second;
    SceneDesc refScene = sceneWith(joined(field, exactOverrides));
    Clock::time_point t0 = Clock::now();
    ImageRGBA image = [&] {
      if (!cpuReference) return renderSetting(refScene).image;
      Progress progress("nebel bench: reference", "row", refScene.image.height, !quiet, Progress::Lines::EachTenth);
      return renderReference(refScene, meshes, &progress);
    }();
    double maxRadiance = 0.0;
    for (size_t p = 0; p < image.pixels.size(); ++p)
      if (p % 4 != 3) maxRadiance = std::max(maxRadiance, double(image.pixels[p]));
    if (!quiet)
      std::fprintf(stderr, "nebel bench: reference (%s%s%s) in %.0f ms\n", cpuReference ? "cpu" : "gpu, exact",
                   field.empty() ? "" : ", ", fmt::format("{}", fmt::join(field, ", ")).c_str(), msSince(t0));
    return references.emplace(field, std::make_pair(std::move(image), maxRadiance)).first->second;
  };

  std::vector<BenchRow> rows;
  Progress progress("nebel bench", "setting", int64_t(settings.size()), false);  // for its status: a line a setting below
  for (size_t i = 0; i < settings.size(); ++i) {
    const BenchSetting& b = settings[i];
    const auto& [reference, refMax] = referenceFor(b.field);
    Rendered r = renderSetting(sceneWith(b.overrides));
    // Linear radiance (RGB): max and 99th percentile over pixels of the largest channel error, rms over channels.
    ImageDiff e = compareImages(r.image, reference);
    BenchRow row;
    row.setting = b.name;
    row.overrides = b.overrides;
    row.frameMs = r.run.frameMs;
    row.setupMs = r.setupMs;
    row.tets = r.run.stats.tets;
    row.prisms = r.run.stats.prisms;
    row.triangles = r.run.stats.triangles;
    row.maxErr = e.maxAbs;
    row.rmse = e.rms;
    row.p99Err = e.p99;
    row.refMax = refMax;
    row.reference = cpuReference ? std::string("cpu")
                                 : std::string("gpu-exact") + (b.field.empty() ? "" : ";") +
                                       fmt::format("{}", fmt::join(b.field, ";"));
    rows.push_back(row);
    if (!quiet)
      std::fprintf(stderr, "nebel bench: [%s] %-22s %9.2f ms  %9llu tets  %7llu prisms  max %.3g  rms %.3g  p99 %.3g\n",
                   progress.status(int64_t(i + 1), false).c_str(), b.name.c_str(), r.run.frameMs,
                   (unsigned long long)r.run.stats.tets, (unsigned long long)r.run.stats.prisms, e.maxAbs, e.rms, e.p99);
  }
  return rows;
}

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
  // No setting changes the volumes' data, so the meshes are loaded once.
  std::vector<LatticeMesh> meshes = loadMeshes(base, o.common.verbose);

  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  vk::Context ctx(co);
  const std::vector<BenchRow> rows = benchSweep(ctx, sceneWith, meshes, o.frames, o.common.quiet, o.scene);
  std::string csv = "setting,overrides,frame_ms,setup_ms,tets,prisms,triangles,max_err,rmse,p99_err,ref_max,reference\n";
  for (const BenchRow& r : rows)
    csv += fmt::format("{},{},{:.4f},{:.1f},{},{},{},{:.6g},{:.6g},{:.6g},{:.6g},{}\n", csvField(r.setting),
                       csvField(fmt::format("{}", fmt::join(r.overrides, ";"))), r.frameMs, r.setupMs, r.tets, r.prisms,
                       r.triangles, r.maxErr, r.rmse, r.p99Err, r.refMax, csvField(r.reference));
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
  if (ext == ".tif" || ext == ".tiff") {
    const GeoTiffInfo g = readGeoTiffInfo(path);
    std::printf("%s: GeoTIFF, %dx%d, %s", file.c_str(), g.width, g.height, g.crs.empty() ? "no CRS" : g.crs.c_str());
    if (g.georeferenced) {
      std::printf(", pixels %g x %g %s", g.pixelX, g.pixelY, g.geographic ? "degrees" : "CRS units");
      if (!g.geographic)
        std::printf(": as a terrain %.6g x %.6g m", (g.width - 1) * g.pixelX * g.linearUnitMetres,
                    (g.height - 1) * g.pixelY * g.linearUnitMetres);
    }
    std::printf("\n");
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
  fail("{}: unknown file type '{}' (nebel info reads .json, .exr, .png, .vdb, .tif)", file, ext);
}

int runDevices() {
  auto devices = vk::Context::listDevices();
  for (size_t i = 0; i < devices.size(); ++i)
    std::printf("%zu: %s (%s, %s) Vulkan %u.%u\n", i, devices[i].name.c_str(), devices[i].type.c_str(),
                devices[i].driver.c_str(), VK_API_VERSION_MAJOR(devices[i].apiVersion), VK_API_VERSION_MINOR(devices[i].apiVersion));
  return 0;
}

}  // namespace nebel
