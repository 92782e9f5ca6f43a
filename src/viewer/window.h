// The GLFW session (init and terminate, with GLFW's last error kept for messages) and one window
// without a client API (Vulkan draws into it through a surface).
#pragma once

#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>

#include <string>

namespace nebel {

// GLFW's last error message ("" if none): for "cannot open a window: ..." errors.
const std::string& lastGlfwError();

struct GlfwSession {
  GlfwSession();  // UserError if GLFW cannot start (no display)
  ~GlfwSession();
  GlfwSession(const GlfwSession&) = delete;
  GlfwSession& operator=(const GlfwSession&) = delete;
};

struct Window {
  GLFWwindow* handle = nullptr;
  Window(int w, int h, const char* title);  // resizable; UserError if it cannot be created
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;
};

}  // namespace nebel
