// The viewer's input: GLFW's callbacks and the scripted actions end in the same handlers.
#include "viewer/viewer_app.h"

#include "core/error.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>

namespace nebel {

// script.h names keys by GLFW's codes without including GLFW.
static_assert(kKeySpace == GLFW_KEY_SPACE && kKeyEscape == GLFW_KEY_ESCAPE && kKeyLeftShift == GLFW_KEY_LEFT_SHIFT);
static_assert(GLFW_KEY_A == 'A' && GLFW_KEY_Z == 'Z' && GLFW_KEY_0 == '0' && GLFW_KEY_9 == '9');

void Viewer::onKey(int key, int action, int mods) {
  if (action == GLFW_RELEASE) {
    input_.keysDown.erase(key);
    return;
  }
  if (action == GLFW_PRESS) input_.keysDown.insert(key);
  if (action != GLFW_PRESS) return;  // repeats only matter to held fly keys
  (void)mods;
  double aspect = double(std::max(win_.lastGoodW, 1)) / double(std::max(win_.lastGoodH, 1));
  switch (key) {
    case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window_->handle, GLFW_TRUE); break;
    case GLFW_KEY_H: help_ = !help_; break;
    case GLFW_KEY_P: shotRequested_ = true; break;
    case GLFW_KEY_R: camera_.cam = home_; break;
    case GLFW_KEY_F:
      if (data_ && data_->hasBounds) camera_.frame(data_->lo, data_->hi, aspect);
      break;
    case GLFW_KEY_G: settings_.fog = !settings_.fog; break;
    case GLFW_KEY_C: settings_.clouds = !settings_.clouds; break;
    case GLFW_KEY_T: settings_.terrain = !settings_.terrain; break;
    case GLFW_KEY_M: {
      // The next method after the first volume's current one.
      int current = settings_.method >= 0 ? settings_.method
                    : (data_ && !data_->desc.volumes.empty()) ? int(data_->desc.volumes[0].method)
                                                               : int(VolumeMethod::Preintegrated);
      settings_.method = int(nextMethod(VolumeMethod(current)));
      break;
    }
    case GLFW_KEY_L: settings_.quality = nextQuality(settings_.quality); break;
    case GLFW_KEY_K: addPathKey(); break;
    case GLFW_KEY_J: togglePlayback(); break;
    default: break;
  }
}

void Viewer::onMouseButton(int button, int action, int mods) {
  if (button < 0 || button > 2) return;
  input_.buttons[button] = action == GLFW_PRESS;
  if (button == GLFW_MOUSE_BUTTON_LEFT && action == GLFW_PRESS) input_.shiftDrag = (mods & GLFW_MOD_SHIFT) != 0;
}

void Viewer::onCursor(double x, double y) {
  double dx = x - input_.cursorX, dy = y - input_.cursorY;
  input_.cursorX = x;
  input_.cursorY = y;
  const bool* buttons = input_.buttons;
  bool shift = input_.shiftDrag || input_.keysDown.count(GLFW_KEY_LEFT_SHIFT) || input_.keysDown.count(GLFW_KEY_RIGHT_SHIFT);
  if (buttons[GLFW_MOUSE_BUTTON_MIDDLE] || (buttons[GLFW_MOUSE_BUTTON_LEFT] && shift)) {
    int ww = 0, wh = 0;  // cursor positions are in window coordinates (not framebuffer pixels on HiDPI)
    glfwGetWindowSize(window_->handle, &ww, &wh);
    camera_.pan(dx, dy, wh > 0 ? wh : win_.lastGoodH);
  } else if (buttons[GLFW_MOUSE_BUTTON_LEFT]) {
    camera_.orbit(dx, dy);
  } else if (buttons[GLFW_MOUSE_BUTTON_RIGHT]) {
    camera_.zoom(-dy * 0.05);
  }
}

void Viewer::onScroll(double, double dy) { camera_.zoom(dy); }

void Viewer::onFramebufferSize(int w, int h) {
  if (w != win_.fbW || h != win_.fbH) win_.needRecreate = true;
  win_.fbW = w;
  win_.fbH = h;
  if (w > 0 && h > 0) {
    win_.lastGoodW = w;
    win_.lastGoodH = h;
  }
  win_.sizeChangedAt = glfwGetTime();
}

void Viewer::onIconify(bool iconified) {
  win_.iconified = iconified;
  if (!iconified) win_.needRecreate = true;
}

// This frame's scripted input, once; false when actions ran (the loop settles what they started first).
bool Viewer::applyScript() {
  std::multimap<int, int>& releases = script_.releases;
  for (auto it = releases.find(frame_); it != releases.end() && it->first == frame_; it = releases.erase(it))
    onKey(it->second, GLFW_RELEASE, 0);
  if (script_.doneFor == frame_) return true;
  script_.doneFor = frame_;
  auto it = script_.script.find(frame_);
  if (it == script_.script.end()) return true;
  for (const ScriptAction& a : it->second) runAction(a);
  return false;
}

void Viewer::runAction(const ScriptAction& a) {
  GLFWwindow* win = window_->handle;
  switch (a.verb) {
    case ScriptVerb::Drag: {  // press, move in 4 steps, release
      int button = a.button == DragButton::Middle  ? GLFW_MOUSE_BUTTON_MIDDLE
                   : a.button == DragButton::Right ? GLFW_MOUSE_BUTTON_RIGHT
                                                   : GLFW_MOUSE_BUTTON_LEFT;
      int mods = a.button == DragButton::ShiftLeft ? GLFW_MOD_SHIFT : 0;
      onCursor(a.x0, a.y0);
      onMouseButton(button, GLFW_PRESS, mods);
      for (int s = 1; s <= 4; ++s) onCursor(a.x0 + (a.x1 - a.x0) * s / 4.0, a.y0 + (a.y1 - a.y0) * s / 4.0);
      onMouseButton(button, GLFW_RELEASE, mods);
      break;
    }
    case ScriptVerb::Wheel: onScroll(0.0, a.steps); break;
    case ScriptVerb::Key:
      onKey(a.key, GLFW_PRESS, 0);
      onKey(a.key, GLFW_RELEASE, 0);
      break;
    case ScriptVerb::Hold:
      onKey(a.key, GLFW_PRESS, 0);
      script_.releases.emplace(frame_ + a.frames, a.key);
      break;
    case ScriptVerb::Resize: {
      glfwSetWindowSize(win, a.width, a.height);
      double t0 = glfwGetTime();
      while ((win_.fbW != a.width || win_.fbH != a.height) && glfwGetTime() - t0 < 3.0) glfwWaitEventsTimeout(0.02);
      if (win_.fbW != a.width || win_.fbH != a.height)
        std::fprintf(stderr, "nebel: %s: the framebuffer is %dx%d, not %dx%d\n", a.origin.c_str(), win_.fbW, win_.fbH,
                     a.width, a.height);
      break;
    }
    case ScriptVerb::Minimise:
      glfwIconifyWindow(win);
      onIconify(true);          // what GLFW reports for a minimised window (on some systems also
      onFramebufferSize(0, 0);  // a zero-size framebuffer, which is what the viewer must survive)
      script_.minimisedFor = a.frames;
      script_.closeAfterMinimise = a.close;
      break;
    case ScriptVerb::Copy: {  // a scene edit on disk
      std::error_code ec;
      std::filesystem::copy_file(a.from, a.to, std::filesystem::copy_options::overwrite_existing, ec);
      if (ec) fail("{}: {}", a.origin, ec.message());
      reloadQueued_ = reloadQueued_ || std::filesystem::equivalent(a.to, o_.scene, ec);
      break;
    }
    case ScriptVerb::Close: glfwSetWindowShouldClose(win, GLFW_TRUE); break;
  }
}

}  // namespace nebel
