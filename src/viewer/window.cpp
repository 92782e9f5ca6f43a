// GLFW start-up and the window (see window.h).
#include "viewer/window.h"

#include "core/error.h"

namespace nebel {
namespace {

std::string g_glfwError;
void glfwErrorCallback(int code, const char* message) {
  g_glfwError = fmt::format("{} (GLFW error {:#x})", message ? message : "", code);
}

}  // namespace

const std::string& lastGlfwError() { return g_glfwError; }

GlfwSession::GlfwSession() {
  glfwSetErrorCallback(glfwErrorCallback);
  if (!glfwInit()) fail("cannot open a window: {}", g_glfwError.empty() ? "glfwInit failed" : g_glfwError);
}

GlfwSession::~GlfwSession() { glfwTerminate(); }

Window::Window(int w, int h, const char* title) {
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
  handle = glfwCreateWindow(w, h, title, nullptr, nullptr);
  if (!handle) fail("cannot open a {}x{} window: {}", w, h, g_glfwError);
}

Window::~Window() { glfwDestroyWindow(handle); }

}  // namespace nebel
