// Scripted input for tests (hidden `nebel view --events "..."` or `--script FILE`): entries separated by
// ';' or new lines, an entry starting with '#' is a comment.
//   FRAME:drag left|middle|right|shift-left X0 Y0 X1 Y1   press, move in 4 steps, release (window pixels)
//   FRAME:wheel DY                                       one scroll of DY steps
//   FRAME:key NAME                                       press and release (A-Z, 0-9, esc, shift, space)
//   FRAME:hold NAME N                                    press now, release N frames later (fly keys)
//   FRAME:resize W H                                     set the window size, wait for the new framebuffer
//   FRAME:minimise N [close]                             iconify, a zero-size framebuffer for N idle loop
//                                                        iterations, then restore (or close while minimised)
//   FRAME:copy SRC DST                                   copy a file (a scene edit on disk, for reload tests)
//   FRAME:close                                          ask the window to close
// The whole script is parsed and checked before the window opens. No Vulkan, no GLFW: the viewer runs
// the actions through the handlers GLFW's callbacks use (viewer_input.cpp).
#pragma once

#include <map>
#include <string>
#include <vector>

namespace nebel {

// Key codes as GLFW numbers them (a stable ABI, so the parser needs no GLFW header; viewer_input.cpp
// checks them against GLFW's): letters and digits are their upper-case ASCII codes.
inline constexpr int kKeySpace = 32, kKeyEscape = 256, kKeyLeftShift = 340;

enum class ScriptVerb { Drag, Wheel, Key, Hold, Resize, Minimise, Copy, Close };
enum class DragButton { Left, Middle, Right, ShiftLeft };

struct ScriptAction {
  std::string origin;  // "WHERE: 'ENTRY'": the script and the entry as written, for messages
  ScriptVerb verb = ScriptVerb::Close;
  DragButton button = DragButton::Left;   // drag
  double x0 = 0.0, y0 = 0.0, x1 = 0.0, y1 = 0.0;  // drag: from, to
  double steps = 0.0;                     // wheel
  int key = 0;                            // key, hold: a GLFW key code
  int frames = 0;                         // hold: frames until the release; minimise: idle iterations (>= 1)
  bool close = false;                     // minimise N close
  int width = 0, height = 0;              // resize (>= 1)
  std::string from, to;                   // copy
};

// Frame number -> its actions, in order. Events for frame k are delivered before frame k renders.
using Script = std::map<int, std::vector<ScriptAction>>;

// A bad entry is a UserError naming `where` (the script file, or --events) and the entry.
Script parseScript(const std::string& source, const std::string& where);

// A key name (A-Z, 0-9, esc or escape, shift, space; any case) as a GLFW key code; -1 if unknown.
int keyFromName(const std::string& name);

}  // namespace nebel
