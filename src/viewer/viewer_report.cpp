// What the viewer tells: the panel's lines, the window title, P screenshots, the camera JSON and the
// end of a run (--screenshot, --present-out, --camera-out).
#include "viewer/viewer_app.h"

#include "core/animation.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/tonemap.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace nebel {
namespace {

// As nebel render writes it: non-finite pixels become 0.
void writeFrame(const std::string& path, ImageRGBA image, const ImageDesc& display) {
  for (float& v : image.pixels)
    if (!std::isfinite(v)) v = 0.0f;
  writeImage(path, image, DisplaySettings{display.exposureEv, display.tonemap});
}

}  // namespace

const std::vector<std::string>& viewerHelp() {
  static const std::vector<std::string> help = {
      "left drag: orbit    middle or shift+left drag: pan",
      "wheel or right drag: zoom",
      "W A S D: fly    Q E: down, up    shift: faster",
      "F: frame the scene    R: reset to the scene's camera",
      "G: fog    C: clouds    T: terrain",
      "M: method (pcp, preintegrated, exact)",
      "L: quality (scene, draft, fine)",
      "P: screenshot (PNG + EXR, as nebel render writes)",
      "K: add the camera as a path key (writes <scene>.path.json)    J: play the path",
      "H: this help    Esc: quit",
  };
  return help;
}

nlohmann::ordered_json Viewer::viewJson() const {
  nlohmann::ordered_json j;
  j["camera"] = cameraJson(camera_.cam);
  j["width"] = renderer_ ? renderer_->width() : win_.lastGoodW;
  j["height"] = renderer_ ? renderer_->height() : win_.lastGoodH;
  j["settings"] = {{"fog", built_.fog}, {"clouds", built_.clouds}, {"terrain", built_.terrain},
                   {"method", built_.method >= 0 ? methodName(VolumeMethod(built_.method)) : "scene"},
                   {"quality", qualityName(built_.quality)}};
  bool complete = true;
  std::vector<std::string> set = o_.overrides;  // the viewer's own --set first; the camera keys win over them
  for (std::string& s : cameraAssignments(camera_.cam)) set.push_back(std::move(s));
  if (data_)
    for (std::string& s : settingAssignments(data_->desc, built_, complete)) set.push_back(std::move(s));
  j["reproducible"] = complete;  // false: a toggle no --set key expresses (fog or terrain off)
  j["set"] = set;
  return j;
}

void Viewer::addPathKey() {
  CameraKeyDesc key;
  key.time = path_.keys.empty() ? 0.0 : path_.keys.back().time + kPathKeySpacingSeconds;
  key.position = camera_.cam.position;
  key.lookAt = camera_.cam.lookAt;
  key.up = camera_.cam.up;
  key.fovYDeg = camera_.cam.fovYDeg;
  path_.keys.push_back(key);
  // The scene file as it is on disk, its camera.path replaced: a scene `nebel render` animates.
  try {
    std::ifstream in(o_.scene, std::ios::binary);
    nlohmann::ordered_json scene = nlohmann::ordered_json::parse(in);
    auto vec3 = [](const glm::dvec3& v) { return nlohmann::ordered_json::array({v.x, v.y, v.z}); };
    nlohmann::ordered_json keys = nlohmann::ordered_json::array();
    for (const CameraKeyDesc& k : path_.keys) {
      nlohmann::ordered_json j;
      j["time"] = k.time;
      j["position"] = vec3(k.position);
      j["look_at"] = vec3(k.lookAt);
      j["up"] = vec3(k.up);
      j["fov_y_deg"] = k.fovYDeg > 0.0 ? k.fovYDeg : home_.fovYDeg;
      keys.push_back(j);
    }
    scene["camera"]["path"] = {{"interpolation", std::string(enumName(path_.interpolation))}, {"keys", keys}};
    writeTextAtomic(pathOut_, scene.dump(2) + "\n");
    if (!o_.common.quiet)
      std::fprintf(stderr, "nebel: camera path key %zu at %g s -> %s\n", path_.keys.size(), key.time, pathOut_.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "nebel: cannot write the camera path: %s\n", e.what());
  }
}

void Viewer::togglePlayback() {
  if (path_.keys.empty()) {
    std::fprintf(stderr, "nebel: no camera path to play (K adds the camera as a key)\n");
    return;
  }
  playing_ = !playing_;
  playTime_ = 0.0;
  playFrame_ = 0;
}

void Viewer::writeShot() {
  shotRequested_ = false;
  if (!renderer_) return;
  std::string base;
  do {
    base = fmt::format("nebel-view-{:03d}", ++shotCounter_);
  } while (std::filesystem::exists(base + ".png") || std::filesystem::exists(base + ".exr"));
  ImageRGBA image = renderer_->readback();
  writeFrame(base + ".png", image, effective_.image);
  writeFrame(base + ".exr", image, effective_.image);
  writeTextAtomic(base + ".json", viewJson().dump(2) + "\n");
  std::printf("nebel: wrote %s.png, %s.exr, %s.json\n", base.c_str(), base.c_str(), base.c_str());
  std::fflush(stdout);
}

std::vector<std::string> Viewer::overlayLines() const {
  std::vector<std::string> lines;
  if (!renderer_ || loader_->busy()) {
    std::string what = loader_->busy() ? fmt::format("loading {}: {} ({:.1f} s)", sceneName_, loader_->status(),
                                                     loader_->elapsedMs() / 1000.0)
                                       : "no scene";
    lines.push_back(what);
  }
  if (renderer_) {
    lines.push_back(fmt::format("{}  {}x{}  {:.1f} ms a frame", sceneName_, renderer_->width(), renderer_->height(), frameMs_));
    std::string passes = "GPU ms:";
    for (size_t i = 0; i < stats_.passMs.size(); ++i) {
      if (i > 0 && i % 4 == 0) {
        lines.push_back(passes);
        passes = "       ";
      }
      passes += fmt::format(" {} {:.2f}", stats_.passMs[i].first, stats_.passMs[i].second);
    }
    lines.push_back(passes);
    lines.push_back(fmt::format("tets {}  prisms {}  triangles {}", stats_.tets, stats_.prisms, stats_.triangles));
    std::string method = built_.method >= 0 ? methodName(VolumeMethod(built_.method))
                         : (!effective_.volumes.empty() ? methodName(effective_.volumes[0].method) : "-");
    lines.push_back(fmt::format("fog {} [G]  clouds {} [C]  terrain {} [T]", built_.fog ? "on" : "off",
                                built_.clouds ? "on" : "off", built_.terrain ? "on" : "off"));
    lines.push_back(fmt::format("method {} [M]  quality {} [L]", method, qualityName(built_.quality)));
    const CameraDesc& c = camera_.cam;
    lines.push_back(fmt::format("eye ({:.1f}, {:.1f}, {:.1f})", c.position.x, c.position.y, c.position.z));
    lines.push_back(fmt::format("look_at ({:.1f}, {:.1f}, {:.1f})    H: keys", c.lookAt.x, c.lookAt.y, c.lookAt.z));
  }
  if (!error_.empty()) lines.push_back("error: " + error_ + (renderer_ ? " (showing the last good scene)" : ""));
  return lines;
}

void Viewer::updateTitle(double now, bool force) {
  if (!force && now - lastTitle_ < 0.25) return;
  lastTitle_ = now;
  std::string title = "nebel view - " + sceneName_;
  if (loader_->busy())
    title += fmt::format(" - loading: {} ({:.1f} s)", loader_->status(), loader_->elapsedMs() / 1000.0);
  if (renderer_) {
    title += fmt::format(" - {}x{} {:.1f} ms", renderer_->width(), renderer_->height(), frameMs_);
    if (!overlay_) {  // no panel: the overlay's numbers go here
      for (const auto& [name, ms] : stats_.passMs) title += fmt::format(" {} {:.1f}", name, ms);
      title += fmt::format(" - {} tets {} prisms {} tris", stats_.tets, stats_.prisms, stats_.triangles);
    }
  }
  if (!error_.empty()) title += " - ERROR: " + error_.substr(0, 160);
  glfwSetWindowTitle(window_->handle, title.c_str());
  if (o_.common.verbose && !overlay_ && renderer_ && now - lastPrint_ > 2.0) {
    lastPrint_ = now;
    for (const std::string& l : overlayLines()) std::printf("%s\n", l.c_str());
    std::fflush(stdout);
  }
}

void Viewer::finish() {
  if (o_.frames > 0 && frame_ < o_.frames && !glfwWindowShouldClose(window_->handle))
    fail("{}: stopped after {} of {} frames", o_.scene, frame_, o_.frames);
  loader_.reset();  // a load still running is waited for (or stopped before its GPU phase)
  if (ctx_->validationMessageCount() > 0)
    fail("{} Vulkan validation message(s) while viewing {}", ctx_->validationMessageCount(), o_.scene);
  if (!o_.screenshot.empty()) {
    if (!renderer_ || frame_ == 0) fail("--screenshot {}: no frame was rendered", o_.screenshot);
    writeFrame(o_.screenshot, renderer_->readback(), effective_.image);
  }
  if (!o_.presentOut.empty()) {
    if (captured_.empty()) fail("--present-out {}: the last frame was not captured", o_.presentOut);
    writePng8(o_.presentOut, int(capturedW_), int(capturedH_), captured_, 3);
  }
  if (!o_.cameraOut.empty()) writeTextAtomic(o_.cameraOut, viewJson().dump(2) + "\n");
  if (o_.common.verbose)
    std::fprintf(stderr, "nebel: %d frame(s), %.2f ms a frame (smoothed), swapchain %s%s\n", frame_, frameMs_,
                 swapchain_->srgb() ? "sRGB" : "UNORM (shader-encoded sRGB)", overlay_ ? ", Dear ImGui overlay" : "");
}

}  // namespace nebel
