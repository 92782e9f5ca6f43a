// `nebel view`: a GLFW window with an sRGB Vulkan swapchain on the same Renderer as `nebel render`.
// The viewer adds presentation (a present pass applying PNG output's display mapping) and input
// (orbit, pan, zoom, fly, toggles), nothing else; see docs/architecture.md.
#pragma once

#include "app/commands.h"

#include <string>
#include <vector>

namespace nebel {

struct ViewOptions {
  CommonOptions common;
  std::string scene;
  int width = 0;   // initial window size; 0 = the scene's image size
  int height = 0;
  int frames = 0;  // > 0: render this many frames, then exit (automated runs)
  std::string screenshot;  // the last frame, .png or .exr, written like `nebel render -o`
  std::string cameraOut;   // the final camera and settings as JSON, with the --set keys that reproduce them
  std::string pathOut;     // K writes the camera path here (default: beside the scene, <stem>.path.json)
  std::vector<std::string> overrides;  // --set key.path=value, as for render
  bool noOverlay = false;
  // Hidden, for tests: synthetic input per frame (viewer/script.h), from the command line or a file,
  // and the last frame's swapchain image (before the overlay) as PNG.
  std::string events;
  std::string scriptFile;
  std::string presentOut;
};

int runView(const ViewOptions& options);

}  // namespace nebel
