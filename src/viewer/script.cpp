// The input-script parser (see script.h): every entry checked up front, so a typo in a test script is
// an error naming the entry before any window opens, not a failure half way through the run.
#include "viewer/script.h"

#include "core/error.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace nebel {
namespace {

struct Arity {
  ScriptVerb verb;
  size_t min, max;
};

const std::map<std::string, Arity>& verbs() {
  static const std::map<std::string, Arity> table = {
      {"drag", {ScriptVerb::Drag, 5, 5}},     {"wheel", {ScriptVerb::Wheel, 1, 1}},
      {"key", {ScriptVerb::Key, 1, 1}},       {"hold", {ScriptVerb::Hold, 2, 2}},
      {"resize", {ScriptVerb::Resize, 2, 2}}, {"minimise", {ScriptVerb::Minimise, 1, 2}},
      {"copy", {ScriptVerb::Copy, 2, 2}},     {"close", {ScriptVerb::Close, 0, 0}}};
  return table;
}

std::string trimmed(std::string s) {
  s.erase(0, s.find_first_not_of(" \t\r"));
  s.erase(s.find_last_not_of(" \t\r") + 1);
  return s;
}

double number(const ScriptAction& a, const std::string& word) {
  char* end = nullptr;
  double v = std::strtod(word.c_str(), &end);
  if (end == word.c_str() || *end || !std::isfinite(v)) fail("{}: '{}' is not a number", a.origin, word);
  return v;
}

// A count or size as the viewer uses it: the number truncated towards zero (clamped first, so a huge
// one does not overflow the conversion).
int integer(const ScriptAction& a, const std::string& word) { return int(std::clamp(number(a, word), -1e9, 1e9)); }

int key(const ScriptAction& a, const std::string& word) {
  int k = keyFromName(word);
  if (k < 0) fail("{}: unknown key '{}' (A-Z, 0-9, esc, shift, space)", a.origin, word);
  return k;
}

// The verb's arguments into `a`'s fields.
void readArguments(ScriptAction& a, const std::vector<std::string>& args) {
  switch (a.verb) {
    case ScriptVerb::Drag:
      if (args[0] == "left") a.button = DragButton::Left;
      else if (args[0] == "middle") a.button = DragButton::Middle;
      else if (args[0] == "right") a.button = DragButton::Right;
      else if (args[0] == "shift-left") a.button = DragButton::ShiftLeft;
      else fail("{}: the button must be left, middle, right or shift-left", a.origin);
      a.x0 = number(a, args[1]);
      a.y0 = number(a, args[2]);
      a.x1 = number(a, args[3]);
      a.y1 = number(a, args[4]);
      break;
    case ScriptVerb::Wheel: a.steps = number(a, args[0]); break;
    case ScriptVerb::Key: a.key = key(a, args[0]); break;
    case ScriptVerb::Hold:
      a.key = key(a, args[0]);
      a.frames = std::max(1, integer(a, args[1]));
      break;
    case ScriptVerb::Resize:
      a.width = integer(a, args[0]);
      a.height = integer(a, args[1]);
      if (a.width < 1 || a.height < 1) fail("{}: the size must be at least 1x1", a.origin);
      break;
    case ScriptVerb::Minimise:
      a.frames = std::max(1, integer(a, args[0]));
      if (args.size() > 1 && args[1] != "close") fail("{}: expected 'close' after the count", a.origin);
      a.close = args.size() > 1;
      break;
    case ScriptVerb::Copy:
      a.from = args[0];
      a.to = args[1];
      break;
    case ScriptVerb::Close: break;
  }
}

}  // namespace

int keyFromName(const std::string& name) {
  std::string n = name;
  for (char& c : n) c = char(std::toupper((unsigned char)c));
  if (n.size() == 1 && ((n[0] >= 'A' && n[0] <= 'Z') || (n[0] >= '0' && n[0] <= '9'))) return n[0];
  if (n == "ESC" || n == "ESCAPE") return kKeyEscape;
  if (n == "SHIFT") return kKeyLeftShift;
  if (n == "SPACE") return kKeySpace;
  return -1;
}

Script parseScript(const std::string& source, const std::string& where) {
  Script out;
  std::vector<std::string> entries;
  std::stringstream ss(source);
  for (std::string line; std::getline(ss, line);) {
    std::stringstream ls(line);
    for (std::string part; std::getline(ls, part, ';');) entries.push_back(part);
  }
  for (const std::string& raw : entries) {
    std::string e = trimmed(raw);
    if (e.empty() || e[0] == '#') continue;
    ScriptAction a;
    a.origin = fmt::format("{}: '{}'", where, e);
    size_t colon = e.find(':');
    if (colon == std::string::npos) fail("{}: expected FRAME:ACTION", a.origin);
    char* end = nullptr;
    long frame = std::strtol(e.c_str(), &end, 10);
    if (end != e.c_str() + colon || frame < 0 || frame > INT_MAX) fail("{}: FRAME must be a number >= 0", a.origin);
    std::stringstream as(e.substr(colon + 1));
    std::string verb;
    as >> verb;
    std::vector<std::string> args;
    for (std::string w; as >> w;) args.push_back(w);
    auto it = verbs().find(verb);
    if (it == verbs().end()) fail("{}: unknown action '{}'", a.origin, verb);
    const Arity& arity = it->second;
    if (args.size() < arity.min || args.size() > arity.max)
      fail("{}: '{}' takes {} argument(s)", a.origin, verb,
           arity.min == arity.max ? std::to_string(arity.min) : fmt::format("{} or {}", arity.min, arity.max));
    a.verb = arity.verb;
    readArguments(a, args);
    out[int(frame)].push_back(std::move(a));
  }
  for (const auto& [frame, actions] : out)
    for (size_t i = 0; i + 1 < actions.size(); ++i)
      if (actions[i].verb == ScriptVerb::Minimise) fail("{}: minimise must be the last action of its frame", actions[i].origin);
  return out;
}

}  // namespace nebel
