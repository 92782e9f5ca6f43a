// `nebel view`: set-up, the main loop, loads, rebuilds and resizes, and the frame (see viewer_app.h).
//
// One code path with `nebel render`: a Renderer renders each frame into its RGBA32F linear target
// (renderFrame, exactly as render does), then the present pass maps that target into the sRGB swapchain
// image with PNG output's display mapping. Screenshots are the target's readback written by writeImage,
// so they are byte for byte what `nebel render -o` writes for the same camera, size and settings.
#include "viewer/viewer_app.h"

#include "app/outputs.h"

#include "core/animation.h"
#include "core/error.h"
#include "core/image_io.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace nebel {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

Script readScript(const ViewOptions& o) {
  std::string text = o.events;
  if (o.scriptFile.empty()) return parseScript(text, "--events");
  std::ifstream in(o.scriptFile);
  if (!in) fail("{}: cannot open script", o.scriptFile);
  std::stringstream ss;
  ss << in.rdbuf();
  text += "\n" + ss.str();
  return parseScript(text, o.scriptFile);
}

}  // namespace

Viewer::Viewer(const ViewOptions& o) : o_(o) {
  if (!o.screenshot.empty()) {
    std::string ext = lowerExtension(o.screenshot);
    if (ext != ".png" && ext != ".exr") fail("--screenshot {}: unknown image format '{}' (use .exr or .png)", o.screenshot, ext);
  }
  if (!o.presentOut.empty() && lowerExtension(o.presentOut) != ".png")
    fail("--present-out {}: must be a .png file", o.presentOut);
  script_.script = readScript(o);
  script_.automated = o.frames > 0 || !script_.script.empty();
  // The window's size: --width/--height, else the scene's image size (read here once, cheaply, so an
  // unreadable scene is an error before any window opens).
  SceneDesc first = loadScene(o.scene, o.overrides);
  const fs::path scenePath(o.scene);
  pathOut_ = !o.pathOut.empty() ? o.pathOut
                                : (scenePath.parent_path() / (scenePath.stem().string() + ".path.json")).string();
  checkViewOutputs(o.screenshot, o.cameraOut, o.presentOut, pathOut_, first);  // no output onto an input
  int w = o.width ? o.width : first.image.width;
  int h = o.height ? o.height : first.image.height;
  sceneName_ = fs::path(o.scene).filename().string();
  stamp_ = stampOf(o.scene);

  glfw_ = std::make_unique<GlfwSession>();
  if (!glfwVulkanSupported()) fail("cannot open a window: GLFW finds no Vulkan loader with surface support");
  window_ = std::make_unique<Window>(w, h, ("nebel view - " + sceneName_ + " - loading").c_str());
  GLFWwindow* win = window_->handle;
  installCallbacks();
  glfwGetFramebufferSize(win, &win_.fbW, &win_.fbH);
  win_.lastGoodW = std::max(win_.fbW, 1);
  win_.lastGoodH = std::max(win_.fbH, 1);

  vk::ContextOptions co;
  co.device = o.common.device;
  co.verbose = o.common.verbose;
  uint32_t n = 0;
  const char** exts = glfwGetRequiredInstanceExtensions(&n);
  if (!exts) fail("cannot open a window: {}", lastGlfwError().empty() ? "no Vulkan surface extensions" : lastGlfwError());
  co.instanceExtensions.assign(exts, exts + n);
  co.needSwapchain = true;
  co.canPresent = [](VkInstance inst, VkPhysicalDevice pd, uint32_t family) {
    return glfwGetPhysicalDevicePresentationSupport(inst, pd, family) == GLFW_TRUE;
  };
  ctx_ = std::make_unique<vk::Context>(co);
  VkSurfaceKHR surface = VK_NULL_HANDLE;
  VkResult sr = glfwCreateWindowSurface(ctx_->instance, win, nullptr, &surface);
  if (sr != VK_SUCCESS) fail("cannot create the window's Vulkan surface: {} {}", vk::resultName(sr), lastGlfwError());
  swapchain_ = std::make_unique<vk::Swapchain>(*ctx_, surface);
  if (!swapchain_->recreate(uint32_t(win_.fbW), uint32_t(win_.fbH))) win_.needRecreate = true;

  present_ = std::make_unique<PresentPass>(*ctx_, *swapchain_);
  submitter_ = std::make_unique<vk::Submitter>(*ctx_, true);
  if (Overlay::available() && !o.noOverlay) overlay_ = std::make_unique<Overlay>(*ctx_, win, *swapchain_);
  loader_ = std::make_unique<Loader>(*ctx_);
}

// GLFW's callbacks into the handlers; the panel, when it wants the input, keeps it (a button release
// always goes through, so no drag is left stuck).
void Viewer::installCallbacks() {
  GLFWwindow* win = window_->handle;
  glfwSetWindowUserPointer(win, this);
  glfwSetKeyCallback(win, [](GLFWwindow* wnd, int key, int, int action, int mods) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
    if (!v->overlay_ || !v->overlay_->wantsKeyboard()) v->onKey(key, action, mods);
  });
  glfwSetMouseButtonCallback(win, [](GLFWwindow* wnd, int button, int action, int mods) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
    if (action == GLFW_RELEASE || !v->overlay_ || !v->overlay_->wantsMouse()) v->onMouseButton(button, action, mods);
  });
  glfwSetCursorPosCallback(win, [](GLFWwindow* wnd, double x, double y) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onCursor(x, y);
  });
  glfwSetScrollCallback(win, [](GLFWwindow* wnd, double dx, double dy) {
    auto* v = static_cast<Viewer*>(glfwGetWindowUserPointer(wnd));
    if (!v->overlay_ || !v->overlay_->wantsMouse()) v->onScroll(dx, dy);
  });
  glfwSetFramebufferSizeCallback(win, [](GLFWwindow* wnd, int fw, int fh) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onFramebufferSize(fw, fh);
  });
  glfwSetWindowIconifyCallback(win, [](GLFWwindow* wnd, int iconified) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(wnd))->onIconify(iconified == GLFW_TRUE);
  });
}

void Viewer::startLoad() {
  BuildJob job;
  job.parse = true;
  job.file = o_.scene;
  job.overrides = o_.overrides;
  job.settings = settings_;
  job.width = win_.lastGoodW;
  job.height = win_.lastGoodH;
  requested_ = {settings_, win_.lastGoodW, win_.lastGoodH};
  stamp_ = stampOf(o_.scene);
  loader_->start(std::move(job));
}

void Viewer::collectBuild() {
  std::optional<BuildResult> r = loader_->take();
  if (!r) return;
  if (!r->error.empty()) {
    error_ = r->error;
    std::fprintf(stderr, "nebel: %s%s\n", r->error.c_str(), renderer_ ? " (showing the last good scene)" : "");
    if (!renderer_ && !data_ && script_.automated) fail("{}", r->error);  // an automated run cannot wait for a fix
    return;
  }
  if (r->parsed) {
    bool first = !data_;
    if (first) path_ = r->data->desc.cameraPath;
    if (first || !sameCamera(data_->desc.camera, r->data->desc.camera)) {
      camera_.cam = r->data->desc.camera;  // a new camera in the file wins; else the view stays
      home_ = r->data->desc.camera;
    }
    if (!first && !o_.common.quiet) std::fprintf(stderr, "nebel: reloaded %s (%.0f ms)\n", o_.scene.c_str(), r->ms);
    data_ = r->data;
  }
  error_.clear();
  renderer_.reset();  // waits for the device; frees the old scene's memory before the new one is used
  renderer_ = std::move(r->renderer);
  rendererHasFrame_ = false;
  effective_ = std::move(r->effective);
  built_ = r->settings;
  if (o_.common.verbose)
    std::fprintf(stderr, "nebel: renderer %dx%d built in %.0f ms\n", r->width, r->height, r->ms);
}

// Main thread, loader idle (so the device is this thread's): new targets, the same scene on the device.
void Viewer::resizeRenderer(int width, int height) {
  Clock::time_point t0 = Clock::now();
  try {
    renderer_->resize(width, height);
  } catch (const vk::VulkanError& e) {
    error_ = e.what();
  } catch (const std::bad_alloc&) {
    error_ = "out of memory";
  }
  if (renderer_->width() != width || renderer_->height() != height) {  // it failed: the old size stays
    std::fprintf(stderr, "nebel: %s (showing the last good scene)\n", error_.c_str());
    return;
  }
  error_.clear();
  effective_.image.width = width;
  effective_.image.height = height;
  rendererHasFrame_ = false;
  if (o_.common.verbose) std::fprintf(stderr, "nebel: renderer resized to %dx%d in %.0f ms\n", width, height, msSince(t0));
}

void Viewer::pollSceneFile(double now) {
  if (!script_.automated && now - lastPoll_ < 0.25) return;
  lastPoll_ = now;
  FileStamp s = stampOf(o_.scene);
  if (!(s == stamp_)) reloadQueued_ = true;
  if (reloadQueued_ && !loader_->busy()) {
    reloadQueued_ = false;
    startLoad();
  }
}

void Viewer::maybeRebuild(double now) {
  if (loader_->busy() || !data_) return;
  BuildTarget want{settings_, win_.lastGoodW, win_.lastGoodH};
  if (want == requested_) return;
  bool onlySize = want.settings == requested_.settings;
  if (onlySize && !script_.automated && now - win_.sizeChangedAt < 0.25) return;  // still being resized: stretch meanwhile
  requested_ = want;
  if (renderer_ && want.settings == built_) {
    resizeRenderer(want.width, want.height);
    return;
  }
  BuildJob job;
  job.data = data_;
  job.settings = settings_;
  job.width = want.width;
  job.height = want.height;
  loader_->start(std::move(job));
}

bool Viewer::settled() const {
  if (loader_->busy() || reloadQueued_ || !renderer_) return false;
  return requested_ == BuildTarget{settings_, win_.lastGoodW, win_.lastGoodH};
}

// Acquire, record (present pass or loading screen, capture, panel), submit, present, wait.
void Viewer::drawFrame(bool scene, bool capture) {
  uint32_t index = 0;
  vk::Swapchain::Status st = swapchain_->acquire(index);
  if (st == vk::Swapchain::Status::OutOfDate) {
    win_.needRecreate = true;
    return;
  }
  if (st == vk::Swapchain::Status::Suboptimal) win_.needRecreate = true;  // this frame still goes out
  VkExtent2D extent = swapchain_->extent();
  std::unique_ptr<vk::Buffer> staging;
  capture = capture && (swapchain_->usage() & VK_IMAGE_USAGE_TRANSFER_SRC_BIT);
  if (capture)  // the presented pixels, before the panel
    staging = std::make_unique<vk::Buffer>(*ctx_, VkDeviceSize(extent.width) * extent.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                           true, "present capture");
  std::optional<PresentSource> source;
  if (scene && renderer_)
    source.emplace(PresentSource{renderer_->colorTarget(), renderer_->width(), renderer_->height(),
                                 effective_.image.exposureEv, effective_.image.tonemap});
  if (overlay_) overlay_->build(overlayLines(), help_ ? viewerHelp() : std::vector<std::string>{});

  vk::SubmitSemaphores sync;
  sync.wait = swapchain_->acquiredSemaphore();
  sync.waitStage = VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT;
  sync.signal = swapchain_->renderedSemaphore(index);
  sync.signalStage = VK_PIPELINE_STAGE_2_ALL_COMMANDS_BIT;
  submitter_->submit(
      [&](VkCommandBuffer cmd) {
        present_->record(cmd, *swapchain_, index, source ? &*source : nullptr, glfwGetTime());
        if (capture) recordCapture(cmd, *swapchain_, index, *staging);
        if (overlay_) {
          overlay_->record(cmd, *swapchain_, index);  // ends in PRESENT_SRC_KHR
        } else {
          vk::imageBarrier(cmd, swapchain_->image(index), VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                           VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_PIPELINE_STAGE_2_COLOR_ATTACHMENT_OUTPUT_BIT,
                           VK_ACCESS_2_COLOR_ATTACHMENT_WRITE_BIT, VK_PIPELINE_STAGE_2_NONE, 0);
        }
      },
      sync);
  vk::Swapchain::Status ps = swapchain_->present(index);
  if (ps != vk::Swapchain::Status::Ok) win_.needRecreate = true;
  submitter_->wait();  // one frame in flight

  if (capture) {
    captured_ = capturedRgb(*swapchain_, *staging);
    capturedW_ = extent.width;
    capturedH_ = extent.height;
  }
}

void Viewer::renderScene(double dt) {
  glm::dvec3 fly(0.0);
  const std::set<int>& down = input_.keysDown;
  if (down.count(GLFW_KEY_W)) fly.x += 1.0;
  if (down.count(GLFW_KEY_S)) fly.x -= 1.0;
  if (down.count(GLFW_KEY_D)) fly.y += 1.0;
  if (down.count(GLFW_KEY_A)) fly.y -= 1.0;
  if (down.count(GLFW_KEY_E)) fly.z += 1.0;
  if (down.count(GLFW_KEY_Q)) fly.z -= 1.0;
  camera_.fly(fly, dt, down.count(GLFW_KEY_LEFT_SHIFT) || down.count(GLFW_KEY_RIGHT_SHIFT));
  if (playing_) {
    camera_.cam = cameraOnPath(camera_.cam, path_, playTime_);
    ++playFrame_;
    playTime_ = script_.automated ? playFrame_ / 24.0 : playTime_ + dt;  // automated: nebel render's frame times
    if (playTime_ > pathDuration(path_)) playing_ = false;  // the last frame shows the last key
  }
  const double now = glfwGetTime();
  if (camera_.cam.position != lastEye_) lastEye_ = camera_.cam.position, eyeMovedAt_ = now;
  renderer_->setLightingFollowsEye(script_.automated || now - eyeMovedAt_ >= kWalksRestSeconds);
  Clock::time_point t0 = Clock::now();
  try {
    renderer_->renderFrame(camera_.cam, stats_);
  } catch (const UserError& e) {  // a camera the controller should never make; keep the last good one
    std::fprintf(stderr, "nebel: %s (camera reset)\n", e.what());
    camera_.cam = home_;
    renderer_->renderFrame(camera_.cam, stats_);
  }
  double ms = msSince(t0);
  frameMs_ = frameMs_ == 0.0 ? ms : 0.9 * frameMs_ + 0.1 * ms;
}

// Scripted minimise over: restore (GLFW reports the framebuffer again), or close while minimised.
void Viewer::restoreAfterMinimise() {
  if (script_.closeAfterMinimise) {
    glfwSetWindowShouldClose(window_->handle, GLFW_TRUE);
    return;
  }
  glfwRestoreWindow(window_->handle);
  int w, h;
  glfwGetFramebufferSize(window_->handle, &w, &h);
  onIconify(false);
  onFramebufferSize(w, h);
}

int Viewer::run() {
  startLoad();
  double last = glfwGetTime();
  while (!glfwWindowShouldClose(window_->handle)) {
    glfwPollEvents();
    double now = glfwGetTime();
    collectBuild();
    pollSceneFile(now);
    maybeRebuild(now);
    if (loader_->phase() == Loader::Phase::WaitGpu) loader_->grantGpu();
    if (loader_->phase() == Loader::Phase::Gpu) {  // the worker owns the device: events and title only
      updateTitle(now);
      glfwWaitEventsTimeout(0.02);
      last = glfwGetTime();
      continue;
    }
    if (script_.minimisedFor > 0) {  // scripted minimise: idle like a minimised window, then restore or close
      glfwWaitEventsTimeout(0.02);
      if (--script_.minimisedFor == 0) restoreAfterMinimise();
      last = glfwGetTime();
      continue;
    }
    if (win_.iconified || win_.fbW <= 0 || win_.fbH <= 0) {  // minimised: never a swapchain of zero extent; wait
      updateTitle(now);
      glfwWaitEventsTimeout(script_.automated ? 0.02 : 0.25);
      last = glfwGetTime();
      continue;
    }
    if (win_.needRecreate || !swapchain_->valid()) {
      int w, h;
      glfwGetFramebufferSize(window_->handle, &w, &h);
      if (!swapchain_->recreate(uint32_t(std::max(w, 0)), uint32_t(std::max(h, 0)))) {
        glfwWaitEventsTimeout(0.05);
        continue;
      }
      win_.needRecreate = false;
    }
    updateTitle(now);
    if (!renderer_ || (script_.automated && !settled())) {
      // Loading (or, in automated runs, waiting for a load or rebuild): the loading screen, or the last
      // frame again; nothing counts as a frame.
      drawFrame(rendererHasFrame_, false);
      if (!renderer_ || loader_->busy()) glfwWaitEventsTimeout(0.03);
      continue;
    }
    if (!applyScript()) continue;  // this frame's synthetic input ran: settle what it started first
    double dt = std::min(now - last, 0.1);
    last = now;
    renderScene(dt);
    rendererHasFrame_ = true;
    bool lastFrame = o_.frames > 0 && frame_ + 1 >= o_.frames;
    drawFrame(true, lastFrame && !o_.presentOut.empty());
    ++frame_;
    if (shotRequested_) writeShot();
    if (lastFrame) break;
  }
  finish();
  return 0;
}

int runView(const ViewOptions& options) {
  Viewer viewer(options);
  return viewer.run();
}

}  // namespace nebel
