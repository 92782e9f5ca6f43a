// Frame ranges, output patterns, and the camera and series step of a frame (core/animation.h).
#include "core/animation.h"

#include "core/camera.h"
#include "core/error.h"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace nebel {

namespace {

// A non-negative integer of at most 9 digits, the whole of `text`.
std::optional<int> parseCount(const std::string& text) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  int v = 0;
  std::from_chars(text.data(), text.data() + text.size(), v);
  return v;
}

// Escapes fmt's braces in literal text.
std::string escapeBraces(const std::string& text) {
  std::string out;
  for (char c : text) {
    out += c;
    if (c == '{' || c == '}') out += c;
  }
  return out;
}

}  // namespace

FrameRange parseFrameRange(const std::string& text, const std::string& what) {
  std::vector<std::string> parts;
  size_t start = 0;
  for (size_t colon; (colon = text.find(':', start)) != std::string::npos; start = colon + 1)
    parts.push_back(text.substr(start, colon - start));
  parts.push_back(text.substr(start));
  auto bad = [&](const std::string& why) {
    fail("{} {}: {} (FIRST:LAST or FIRST:LAST:STEP, frame numbers from 0, LAST included, e.g. 0:119 or 10:20:2)", what,
         text.size() > 60 ? text.substr(0, 57) + "..." : text, why);
  };
  if (parts.size() < 2 || parts.size() > 3) bad("expected two or three numbers separated by ':'");
  FrameRange r;
  std::optional<int> first = parseCount(parts[0]), last = parseCount(parts[1]);
  std::optional<int> step = parts.size() == 3 ? parseCount(parts[2]) : std::optional<int>(1);
  if (!first || !last || !step) bad("each part must be a whole number of at most 9 digits");
  if (*last < *first) bad("LAST must not be less than FIRST");
  if (*step < 1) bad("STEP must be at least 1");
  r.first = *first, r.last = *last, r.step = *step;
  return r;
}

std::optional<std::string> framePattern(const std::string& name) {
  if (name.find("{frame") != std::string::npos) return name;
  // Blender: the last run of '#', as many digits.
  const size_t hashEnd = name.find_last_of('#');
  if (hashEnd != std::string::npos) {
    size_t hashStart = hashEnd;
    while (hashStart > 0 && name[hashStart - 1] == '#') --hashStart;
    const size_t digits = hashEnd - hashStart + 1;
    return escapeBraces(name.substr(0, hashStart)) + fmt::format("{{frame:0{}}}", std::min<size_t>(digits, 64)) +
           escapeBraces(name.substr(hashEnd + 1));
  }
  // printf: %d or %0Nd; "%%" is a literal percent sign.
  std::string out;
  bool found = false;
  for (size_t i = 0; i < name.size(); ++i) {
    if (name[i] != '%') {
      out += escapeBraces(std::string(1, name[i]));
      continue;
    }
    if (i + 1 < name.size() && name[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < name.size() && name[j] >= '0' && name[j] <= '9') ++j;
    if (!found && j < name.size() && name[j] == 'd' && j - i - 1 <= 2) {
      const std::string width = name.substr(i + 1, j - i - 1);
      out += width.empty() ? std::string("{frame}") : fmt::format("{{frame:0{}}}", std::stoi(width));
      found = true;
      i = j;
      continue;
    }
    out += '%';
  }
  if (found) return out;
  return std::nullopt;
}

double pathDuration(const CameraPathDesc& path) { return path.keys.empty() ? 0.0 : path.keys.back().time; }

namespace {

// Cubic Hermite through the keys with Catmull-Rom tangents for uneven times (the central difference
// over the neighbours' time span; one-sided at the ends), or linear. Passes through every key.
template <typename T, typename Get>
T interpolate(const CameraPathDesc& path, size_t i, double u, Get get) {
  const auto& k = path.keys;
  const T a = get(k[i]), b = get(k[i + 1]);
  if (path.interpolation == PathInterpolation::Linear) return a + (b - a) * u;
  const double h = k[i + 1].time - k[i].time;
  auto tangent = [&](size_t j) -> T {
    const size_t lo = j == 0 ? 0 : j - 1, hi = std::min(j + 1, k.size() - 1);
    return (get(k[hi]) - get(k[lo])) / (k[hi].time - k[lo].time);
  };
  const double u2 = u * u, u3 = u2 * u;
  return a * (2 * u3 - 3 * u2 + 1) + tangent(i) * (h * (u3 - 2 * u2 + u)) + b * (-2 * u3 + 3 * u2) +
         tangent(i + 1) * (h * (u3 - u2));
}

}  // namespace

CameraDesc cameraOnPath(const CameraDesc& base, const CameraPathDesc& path, double t) {
  CameraDesc c = base;
  if (!path.keys.empty()) {
    auto fov = [&](const CameraKeyDesc& k) { return k.fovYDeg > 0.0 ? k.fovYDeg : base.fovYDeg; };
    if (path.keys.size() == 1 || t <= path.keys.front().time || t >= path.keys.back().time) {
      const CameraKeyDesc& k = t <= path.keys.front().time ? path.keys.front() : path.keys.back();
      c.position = k.position, c.lookAt = k.lookAt, c.up = k.up, c.fovYDeg = fov(k);
    } else {
      const auto next = std::upper_bound(path.keys.begin(), path.keys.end(), t,
                                         [](double v, const CameraKeyDesc& k) { return v < k.time; });
      const size_t i = size_t(next - path.keys.begin()) - 1;
      const double u = (t - path.keys[i].time) / (path.keys[i + 1].time - path.keys[i].time);
      c.position = interpolate<glm::dvec3>(path, i, u, [](const CameraKeyDesc& k) { return k.position; });
      c.lookAt = interpolate<glm::dvec3>(path, i, u, [](const CameraKeyDesc& k) { return k.lookAt; });
      c.up = interpolate<glm::dvec3>(path, i, u, [](const CameraKeyDesc& k) { return k.up; });
      // The field of view linearly: a spline could overshoot past a key's angle (and out of (0, 180)).
      c.fovYDeg = fov(path.keys[i]) + (fov(path.keys[i + 1]) - fov(path.keys[i])) * u;
    }
  }
  return c;
}

CameraDesc cameraAtFrame(const SceneDesc& scene, int frame, double fps, double orbitDeg) {
  CameraDesc c = cameraOnPath(scene.camera, scene.cameraPath, double(frame) / fps);
  if (orbitDeg != 0.0 && frame != 0) c = Camera::orbit(c, std::fmod(orbitDeg * double(frame), 360.0));
  return c;
}

SceneDesc sceneAtFrame(const SceneDesc& scene, int frame, double fps) {
  SceneDesc s = scene;
  for (VolumeDesc& v : s.volumes) {
    if (!v.series) continue;
    const double stepsPerFrame = v.seriesFps > 0.0 ? v.seriesFps / fps : 1.0;
    // A tiny tolerance: frame 25 at 25 fps with series.fps 1 is step 1, not step 0.999...
    const double step = std::floor(double(frame) * stepsPerFrame + 1e-9);
    const int last = v.seriesLast - v.seriesFirst;
    const int index = step >= double(last) ? last : std::max(0, int(step));
    v.file = formatFrame(v.file.string(), v.seriesFirst + index, "series");
    v.series = false;
  }
  return s;
}

}  // namespace nebel
