// Animations: which frames a run renders, each frame's camera and series step from its time, and the
// output name patterns users bring from other tools. Every frame is a function of its number alone
// (never of the frames before it), so a part of an animation renders the same files as the whole.
#pragma once

#include "core/scene.h"

#include <optional>
#include <string>
#include <vector>

namespace nebel {

// --frame-range FIRST:LAST[:STEP]: frames FIRST, FIRST + STEP, ... up to LAST inclusive.
struct FrameRange {
  int first = 0, last = 0, step = 1;
};
// Parses "3:5", "0:99:4"; UserError naming `what` and the text on anything else.
FrameRange parseFrameRange(const std::string& text, const std::string& what);

// An output name's frame field: fmt's "{frame}" / "{frame:04}", Blender's "####" (the last run of #,
// as many digits) and printf's "%04d" / "%d" (ffmpeg, Nuke). Returns the name as an fmt pattern for
// formatFrame (other braces escaped), or nullopt when the name has no frame field.
std::optional<std::string> framePattern(const std::string& name);

// The camera of the animation at `seconds`: camera.path interpolated (before the first key the first,
// after the last the last), or the scene's camera without a path; then turned by orbitDeg x frame
// about look_at (--orbit). near, far and the field of view's default come from scene.camera.
CameraDesc cameraAtFrame(const SceneDesc& scene, int frame, double fps, double orbitDeg);

// The camera on `path` at `seconds` (`base` without keys; a key without fov_y_deg takes base's; near
// and far are base's). cameraAtFrame is this at frame / fps, then the orbit.
CameraDesc cameraOnPath(const CameraDesc& base, const CameraPathDesc& path, double seconds);

// The path's last key time in seconds (0 without a path).
double pathDuration(const CameraPathDesc& path);

// The scene at an animation frame: each series volume at step floor(seconds x its series.fps), or one
// step a frame without series.fps, held at its last step. A scene without series is returned as is.
SceneDesc sceneAtFrame(const SceneDesc& scene, int frame, double fps);

}  // namespace nebel
