// The viewer (private to src/viewer): window, swapchain, present pass, overlay, loader and input state,
// and the loop that ties them together. viewer.cpp: set-up, the loop, loads and frames;
// viewer_input.cpp: the input handlers and scripted actions; viewer_report.cpp: panel, title,
// screenshots and the camera JSON.
//
// Threads: scene files are read and volumes meshed on the loader's worker (the window keeps presenting
// a loading screen, or the last good scene); the worker then builds the Renderer while the main thread
// leaves Vulkan alone (it only pumps window events). Toggles, method and quality changes rebuild the
// Renderer from the kept SceneDesc and meshes the same way; a new window size only resizes its targets.
// In scripted and --frames runs the viewer waits for every load and rebuild before the next frame, so
// the result does not depend on timing.
#pragma once

#include "render/renderer.h"
#include "viewer/camera_control.h"
#include "viewer/overlay.h"
#include "viewer/present_pass.h"
#include "viewer/scene_loader.h"
#include "viewer/script.h"
#include "viewer/view_settings.h"
#include "viewer/viewer.h"
#include "viewer/window.h"
#include "vk/context.h"
#include "vk/submit.h"
#include "vk/swapchain.h"

#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace nebel {

// K's keys are this far apart in time (edit the written file's times to retime the path).
inline constexpr double kPathKeySpacingSeconds = 2.0;

// The keys, as H shows them.
const std::vector<std::string>& viewerHelp();

class Viewer {
 public:
  explicit Viewer(const ViewOptions& o);
  // Members go in reverse order: the worker is joined first, the context and window last.
  ~Viewer() = default;

  int run();

  // Input handlers: GLFW's callbacks and the script both end here (viewer_input.cpp).
  void onKey(int key, int action, int mods);
  void onMouseButton(int button, int action, int mods);
  void onCursor(double x, double y);
  void onScroll(double dx, double dy);
  void onFramebufferSize(int w, int h);
  void onIconify(bool iconified);

 private:
  void installCallbacks();
  void startLoad();
  void collectBuild();
  void resizeRenderer(int width, int height);
  void pollSceneFile(double now);
  void maybeRebuild(double now);
  bool settled() const;
  bool applyScript();
  void runAction(const ScriptAction& a);
  void restoreAfterMinimise();
  void drawFrame(bool scene, bool capture);
  void renderScene(double dt);
  void writeShot();
  void addPathKey();   // K: the camera as the path's next key, the scene with the path written out
  void togglePlayback();  // J: play the path from its start (or stop)
  std::vector<std::string> overlayLines() const;
  void updateTitle(double now, bool force = false);
  nlohmann::ordered_json viewJson() const;
  void finish();

  const ViewOptions& o_;
  std::unique_ptr<GlfwSession> glfw_;
  std::unique_ptr<Window> window_;
  std::unique_ptr<vk::Context> ctx_;
  std::unique_ptr<vk::Swapchain> swapchain_;
  std::unique_ptr<PresentPass> present_;
  // The present pass's command buffer (a pool of its own: the context's is the loader's while it builds).
  std::unique_ptr<vk::Submitter> submitter_;
  std::unique_ptr<Overlay> overlay_;
  std::unique_ptr<Renderer> renderer_;
  std::unique_ptr<Loader> loader_;  // after renderer_: destroyed (joined) before it and everything else

  // The scene: the last good one, its effective description and the settings it was built with.
  std::shared_ptr<const SceneData> data_;
  SceneDesc effective_;
  ViewSettings built_;     // what renderer_ was built with
  BuildTarget requested_;  // what the last load, rebuild or resize asked for (a failure is not retried)
  ViewSettings settings_;  // what the keys say now
  bool rendererHasFrame_ = false;
  bool reloadQueued_ = false;
  std::string sceneName_;
  std::string error_;
  FileStamp stamp_;
  double lastPoll_ = 0.0;

  CameraControl camera_;
  CameraDesc home_;  // R: the scene file's camera
  // The camera path: the scene file's at the first load, then K's keys; J plays it (automated runs
  // advance 1/24 s a frame, so the result does not depend on timing).
  CameraPathDesc path_;
  std::string pathOut_;
  bool playing_ = false;
  double playTime_ = 0.0;
  int playFrame_ = 0;
  FrameStats stats_;
  double frameMs_ = 0.0;  // smoothed wall time a frame
  // View-dependent random walks (quality.walks with a phase) are redone only once the eye has rested
  // this long (s): moving, the last rest's lighting stays.
  static constexpr double kWalksRestSeconds = 0.3;
  glm::dvec3 lastEye_{0.0};
  double eyeMovedAt_ = 0.0;  // glfwGetTime() of the last frame whose eye differed
  int frame_ = 0;         // frames rendered
  bool help_ = false;
  bool shotRequested_ = false;
  int shotCounter_ = 0;
  double lastTitle_ = -1.0;
  double lastPrint_ = 0.0;

  struct WindowState {
    int fbW = 0, fbH = 0;              // the framebuffer now (0 while minimised)
    int lastGoodW = 1, lastGoodH = 1;  // the last non-zero framebuffer: the size renderers are built for
    double sizeChangedAt = 0.0;
    bool iconified = false;
    bool needRecreate = false;  // the swapchain
  } win_;

  struct InputState {
    bool buttons[3] = {false, false, false};
    bool shiftDrag = false;  // a left drag that began with shift held pans
    double cursorX = 0.0, cursorY = 0.0;
    std::set<int> keysDown;
  } input_;

  struct ScriptState {
    bool automated = false;  // --frames or a script: wait for every load and rebuild
    Script script;
    int doneFor = -1;                  // the frame whose actions have run
    std::multimap<int, int> releases;  // frame -> key held by `hold`
    int minimisedFor = 0;              // scripted minimise: idle iterations left
    bool closeAfterMinimise = false;
  } script_;

  // The last frame's swapchain image (--present-out).
  std::vector<uint8_t> captured_;
  uint32_t capturedW_ = 0, capturedH_ = 0;
};

}  // namespace nebel
