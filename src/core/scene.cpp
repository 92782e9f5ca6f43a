// Scene files -> SceneDesc: strict key checking (unknown keys name the closest valid one), every value
// range-checked with the key's file:line:column, --set overrides applied to the JSON before reading.
#include "core/scene.h"

#include "core/enum_names.h"
#include "core/error.h"
#include "core/json_reader.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

namespace nebel {
namespace {

using nlohmann::json;

// Ranges that keep the GPU path's float arithmetic finite (docs/scene-format.md, "Ranges").
constexpr double kMaxRadiance = 1e9;      // colours, emission per metre
constexpr double kMaxCoordinate = 1e9;    // camera points, translations (metres)
constexpr double kMinScale = 1e-6, kMaxScale = 1e6;  // a transform's scale factors
constexpr double kMaxFar = 1e7;           // camera.far (metres)
constexpr double kMaxAnisotropy = 1e6;    // a transform's largest scale factor over its smallest

// A JSON value for an error message: invalid UTF-8 replaced (never throws), long values shortened.
std::string show(const json& v) {
  std::string text = v.dump(-1, ' ', false, json::error_handler_t::replace);
  return text.size() > 80 ? text.substr(0, 77) + "..." : text;
}

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// Reads one JSON object: every key must be in the allowed list; values are range-checked by the caller
// through the helpers, which report "where: key: problem".
class Reader {
 public:
  Reader(const JsonDocument& doc, const json& node, std::string pointer, std::string dotted,
         std::initializer_list<const char*> allowed)
      : doc_(doc), node_(node), pointer_(std::move(pointer)), dotted_(std::move(dotted)) {
    if (!node_.is_object()) fail("{}: {} must be an object", doc_.where(pointer_), label());
    for (const char* k : allowed) allowed_.push_back(k);
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      bool ok = false;
      for (const auto& a : allowed_) ok = ok || a == it.key();
      if (ok) continue;
      std::string best;
      size_t bestDist = std::numeric_limits<size_t>::max();
      for (const auto& a : allowed_) {
        size_t d = editDistance(it.key(), a);
        if (d < bestDist) bestDist = d, best = a;
      }
      std::string where = doc_.where(childPointer(it.key()));
      if (best.empty()) fail("{}: unknown key '{}' in {}", where, it.key(), label());
      fail("{}: unknown key '{}' in {} (did you mean '{}'?)", where, it.key(), label(), best);
    }
  }

  bool has(const char* key) const { return node_.contains(key); }
  const json& raw(const char* key) const { return node_.at(key); }
  std::string childPointer(const std::string& key) const { return pointer_ + "/" + key; }
  std::string childDotted(const std::string& key) const { return dotted_.empty() ? key : dotted_ + "." + key; }
  std::string where(const char* key) const { return doc_.where(childPointer(key)); }
  std::string whereSelf() const { return doc_.where(pointer_); }
  const JsonDocument& doc() const { return doc_; }

  [[noreturn]] void invalid(const char* key, const std::string& problem) const {
    fail("{}: {}: {}", where(key), childDotted(key), problem);
  }

  double number(const char* key, double def) const {
    if (!has(key)) return def;
    return asNumber(raw(key), key);
  }
  double numberIn(const char* key, double def, double lo, double hi, bool loOpen, bool hiOpen) const {
    double v = number(key, def);
    bool ok = (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
    if (!ok)
      invalid(key, fmt::format("must be in {}{}, {}{}, got {}", loOpen ? "(" : "[", lo, hi, hiOpen ? ")" : "]", v));
    return v;
  }
  int integer(const char* key, int def, int lo, int hi) const {
    if (!has(key)) return def;
    const json& v = raw(key);
    if (!v.is_number_integer() && !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
      invalid(key, fmt::format("must be an integer, got {}", show(v)));
    double d = v.get<double>();
    if (d < lo || d > hi) invalid(key, fmt::format("must be in [{}, {}], got {}", lo, hi, show(v)));
    return int(d);
  }
  bool boolean(const char* key, bool def) const {
    if (!has(key)) return def;
    if (!raw(key).is_boolean()) invalid(key, fmt::format("must be true or false, got {}", show(raw(key))));
    return raw(key).get<bool>();
  }
  std::string string(const char* key, const std::string& def) const {
    if (!has(key)) return def;
    if (!raw(key).is_string()) invalid(key, fmt::format("must be a string, got {}", show(raw(key))));
    return raw(key).get<std::string>();
  }
  // A string naming a value of E (core/enum_names.h); the message lists the valid names.
  template <NamedEnum E>
  E choice(const char* key, E def) const {
    if (!has(key)) return def;
    std::optional<E> value = parseEnum<E>(string(key, ""));
    if (!value) invalid(key, fmt::format("must be {}, got {}", enumNameList<E>(), show(raw(key))));
    return *value;
  }
  template <int N>
  glm::vec<N, double> vector(const char* key, glm::vec<N, double> def) const {
    if (!has(key)) return def;
    return asVector<N>(raw(key), key);
  }
  template <int N>
  glm::vec<N, double> asVector(const json& v, const char* key) const {
    if (!v.is_array() || v.size() != size_t(N)) invalid(key, fmt::format("must be an array of {} numbers, got {}", N, show(v)));
    glm::vec<N, double> out;
    for (int i = 0; i < N; ++i) out[i] = asNumber(v[size_t(i)], key);
    return out;
  }
  // Radiance and albedo colours: the float GPU path sums them along paths and over layers.
  glm::vec3 color(const char* key, glm::vec3 def) const {
    glm::dvec3 c = vector<3>(key, glm::dvec3(def));
    for (int i = 0; i < 3; ++i)
      if (c[i] < 0.0 || c[i] > kMaxRadiance)
        invalid(key, fmt::format("components must be in [0, {:g}], got [{}, {}, {}]", kMaxRadiance, c.x, c.y, c.z));
    return glm::vec3(c);
  }
  // A point in the world (metres): within kMaxCoordinate of the origin on each axis.
  glm::dvec3 point(const char* key, glm::dvec3 def) const {
    glm::dvec3 p = vector<3>(key, def);
    for (int i = 0; i < 3; ++i)
      if (std::abs(p[i]) > kMaxCoordinate)
        invalid(key, fmt::format("coordinates must be in [-{0:g}, {0:g}] metres, got [{1}, {2}, {3}]", kMaxCoordinate, p.x, p.y, p.z));
    return p;
  }
  // A file name: resolved against the scene's folder; a NUL byte would silently cut it short.
  std::filesystem::path file(const char* key, const std::filesystem::path& baseDir) const {
    std::string name = string(key, "");
    if (name.find('\0') != std::string::npos) invalid(key, "must not contain a NUL character");
    if (name.empty()) invalid(key, "must not be empty");
    return std::filesystem::path(name).is_absolute() ? std::filesystem::path(name) : baseDir / name;
  }
  double asNumber(const json& v, const char* key) const {
    if (!v.is_number()) invalid(key, fmt::format("must be a number, got {}", show(v)));
    double d = v.get<double>();
    if (!std::isfinite(d)) invalid(key, "must be finite");
    return d;
  }
  std::string label() const { return dotted_.empty() ? "the scene" : "'" + dotted_ + "'"; }

 private:
  const JsonDocument& doc_;
  const json& node_;
  std::string pointer_;
  std::string dotted_;
  std::vector<std::string> allowed_;
};

Reader child(const Reader& parent, const char* key, std::initializer_list<const char*> allowed) {
  return Reader(parent.doc(), parent.raw(key), parent.childPointer(key), parent.childDotted(key), allowed);
}

void readImage(const Reader& r, ImageDesc& img) {
  img.width = r.integer("width", img.width, 1, 16384);
  img.height = r.integer("height", img.height, 1, 16384);
  img.background = r.color("background", img.background);
  img.exposureEv = float(r.numberIn("exposure_ev", img.exposureEv, -30, 30, false, false));
  img.tonemap = r.choice("tonemap", img.tonemap);
}

// A look-at frame: look_at away from position, up not along the view.
void checkLookAt(const Reader& r, const glm::dvec3& position, const glm::dvec3& lookAt, const glm::dvec3& up) {
  glm::dvec3 view = lookAt - position;
  if (glm::length(view) < 1e-12 * std::max(1.0, glm::length(position)))
    r.invalid("look_at", "must differ from camera.position");
  if (glm::length(up) == 0.0) r.invalid("up", "must not be the zero vector");
  double s = glm::length(glm::cross(glm::normalize(view), glm::normalize(up)));
  if (s < 1e-6) r.invalid("up", "must not be parallel to the view direction (look_at - position)");
}

void readCameraPath(const Reader& camera, const CameraDesc& cam, CameraPathDesc& path) {
  Reader r = child(camera, "path", {"keys", "interpolation"});
  path.interpolation = r.choice("interpolation", path.interpolation);
  if (!r.has("keys") || !r.raw("keys").is_array() || r.raw("keys").empty())
    fail("{}: {} needs \"keys\": a non-empty array of {{\"time\", \"position\", \"look_at\"}} objects",
         r.whereSelf(), r.label());
  const json& keys = r.raw("keys");
  constexpr size_t kMaxKeys = 100000;
  if (keys.size() > kMaxKeys) r.invalid("keys", fmt::format("at most {} keys, got {}", kMaxKeys, keys.size()));
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string idx = std::to_string(i);
    Reader k(r.doc(), keys[i], r.childPointer("keys") + "/" + idx, r.childDotted("keys") + "." + idx,
             {"time", "position", "look_at", "up", "fov_y_deg"});
    for (const char* need : {"time", "position", "look_at"})
      if (!k.has(need)) fail("{}: {} needs \"{}\"", k.whereSelf(), k.label(), need);
    CameraKeyDesc key;
    key.time = k.numberIn("time", 0.0, -1e7, 1e7, false, false);
    if (!path.keys.empty() && !(key.time > path.keys.back().time))
      k.invalid("time", fmt::format("key times must increase strictly, got {} after {}", key.time, path.keys.back().time));
    key.position = k.point("position", glm::dvec3(0.0));
    key.lookAt = k.point("look_at", glm::dvec3(0.0));
    key.up = k.vector<3>("up", cam.up);
    if (k.has("fov_y_deg")) key.fovYDeg = k.numberIn("fov_y_deg", 45.0, 0.0, 180.0, true, true);
    checkLookAt(k, key.position, key.lookAt, key.up);
    path.keys.push_back(key);
  }
}

void readCamera(const Reader& r, CameraDesc& cam, CameraPathDesc& path) {
  cam.position = r.point("position", cam.position);
  cam.lookAt = r.point("look_at", cam.lookAt);
  cam.up = r.vector<3>("up", cam.up);
  // One way to give the field of view: fov_y_deg (the default's), fov_x_deg, or a focal length.
  const int given = int(r.has("fov_y_deg")) + int(r.has("fov_x_deg")) + int(r.has("focal_length_mm"));
  if (given > 1)
    fail("{}: 'camera' takes one of \"fov_y_deg\", \"fov_x_deg\" and \"focal_length_mm\", got {}", r.whereSelf(),
         given);
  cam.fovYDeg = r.numberIn("fov_y_deg", cam.fovYDeg, 0.0, 180.0, true, true);
  cam.fovXDeg = r.numberIn("fov_x_deg", 0.0, 0.0, 180.0, r.has("fov_x_deg"), true);
  cam.focalLengthMm = r.numberIn("focal_length_mm", 0.0, 0.0, 1e6, r.has("focal_length_mm"), false);
  for (const char* key : {"sensor_width_mm", "sensor_fit"})
    if (r.has(key) && !r.has("focal_length_mm")) r.invalid(key, "applies with \"focal_length_mm\"");
  cam.sensorWidthMm = r.numberIn("sensor_width_mm", cam.sensorWidthMm, 0.0, 1e6, true, false);
  cam.sensorFit = r.choice("sensor_fit", cam.sensorFit);
  // Reversed-Z depth in float (core/camera.cpp) keeps volumes and ground apart up to this far.
  cam.nearMetres = r.numberIn("near", cam.nearMetres, 0.0, kMaxFar, true, false);
  cam.farMetres = r.numberIn("far", cam.farMetres, 0.0, kMaxFar, true, false);
  if (cam.nearMetres >= cam.farMetres)
    r.invalid("near", fmt::format("must be less than camera.far ({}), got {}", cam.farMetres, cam.nearMetres));
  checkLookAt(r, cam.position, cam.lookAt, cam.up);
  if (r.has("path")) readCameraPath(r, cam, path);
}

template <typename Value, typename ReadValue>
PiecewiseLinear<Value> readTransfer(const Reader& r, const char* key, ReadValue readValue) {
  PiecewiseLinear<Value> tf;
  const json& v = r.raw(key);
  if (!v.is_array() || v.empty()) r.invalid(key, "must be a non-empty array of [s, value] pairs");
  for (const json& knot : v) {
    if (!knot.is_array() || knot.size() != 2) r.invalid(key, fmt::format("each knot must be [s, value], got {}", show(knot)));
    const double position = r.asNumber(knot[0], key);
    // float(1e39) is +Inf: the reference aborted on it, the GPU rendered nothing.
    if (std::abs(position) > kMaxVolumeScalar)
      r.invalid(key, fmt::format("knot positions must be in [-{0:g}, {0:g}], got {1}", kMaxVolumeScalar, position));
    float s = float(position);
    if (!tf.knots.empty() && !(s > tf.knots.back()))
      r.invalid(key, fmt::format("knot positions must increase strictly, got {} after {}", s, tf.knots.back()));
    tf.knots.push_back(s);
    tf.values.push_back(readValue(knot[1]));
  }
  return tf;
}

// A matrix transform's scale factors (singular values) within the scale range and of bounded
// anisotropy, and its translation within the coordinate range: a transform beyond them either
// overflows the float GPU path or leaves the reference a singular matrix.
void checkWellConditioned(const Reader& parent, const char* key, const glm::dmat4& m) {
  for (int row = 0; row < 3; ++row)
    if (std::abs(m[3][row]) > kMaxCoordinate)
      parent.invalid(key, fmt::format("the translation must be within [-{0:g}, {0:g}] metres", kMaxCoordinate));
  for (int c = 0; c < 3; ++c)
    for (int row = 0; row < 3; ++row)
      if (std::abs(m[c][row]) > 2.0 * kMaxScale)
        parent.invalid(key, fmt::format("its scale factors must be in [{:g}, {:g}]; an entry is {}", kMinScale, kMaxScale, m[c][row]));
  glm::dvec3 sv = scaleFactors(m);
  if (!(sv.x >= kMinScale && sv.z <= kMaxScale))
    parent.invalid(key, fmt::format("its scale factors (singular values) must be in [{:g}, {:g}], got {:.3g} {:.3g} {:.3g}",
                                    kMinScale, kMaxScale, sv.x, sv.y, sv.z));
  if (sv.z > kMaxAnisotropy * sv.x)
    parent.invalid(key, fmt::format("its largest scale factor may be at most {:g} times the smallest, got {:.3g} and {:.3g}",
                                    kMaxAnisotropy, sv.z, sv.x));
}

glm::dmat4 readTransform(const Reader& parent, const char* key) {
  const json& v = parent.raw(key);
  if (v.is_array()) {  // 4 rows of 4 numbers, as written (row-major)
    if (v.size() != 4) parent.invalid(key, "must be 4 rows of 4 numbers or an object {scale, rotate, translate}");
    glm::dmat4 m(1.0);
    for (int row = 0; row < 4; ++row) {
      glm::dvec4 rv = parent.asVector<4>(v[size_t(row)], key);
      for (int col = 0; col < 4; ++col) m[col][row] = rv[col];
    }
    if (m[0][3] != 0 || m[1][3] != 0 || m[2][3] != 0 || m[3][3] != 1)
      parent.invalid(key, "must be affine (last row 0 0 0 1)");
    checkWellConditioned(parent, key, m);
    return m;
  }
  Reader t = child(parent, key, {"scale", "rotate_axis", "rotate_deg", "translate"});
  glm::dvec3 scale(1.0);
  if (t.has("scale")) {
    if (t.raw("scale").is_number()) scale = glm::dvec3(t.number("scale", 1.0));
    else scale = t.vector<3>("scale", scale);
  }
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(scale[i]) >= kMinScale && std::abs(scale[i]) <= kMaxScale))
      t.invalid("scale", fmt::format("components must be in [{:g}, {:g}] in magnitude, got [{}, {}, {}]", kMinScale, kMaxScale,
                                     scale.x, scale.y, scale.z));
  if (std::max({std::abs(scale.x), std::abs(scale.y), std::abs(scale.z)}) >
      kMaxAnisotropy * std::min({std::abs(scale.x), std::abs(scale.y), std::abs(scale.z)}))
    t.invalid("scale", fmt::format("the largest component may be at most {:g} times the smallest, got [{}, {}, {}]",
                                   kMaxAnisotropy, scale.x, scale.y, scale.z));
  glm::dvec3 axis = t.vector<3>("rotate_axis", glm::dvec3(1, 0, 0));
  if (glm::length(axis) == 0) t.invalid("rotate_axis", "must not be the zero vector");
  double deg = t.number("rotate_deg", 0.0);
  glm::dvec3 translate = t.point("translate", glm::dvec3(0.0));
  // world = translate x rotate x scale x file
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), translate);
  m = glm::rotate(m, glm::radians(deg), glm::normalize(axis));
  return glm::scale(m, scale);
}

void readVolume(const Reader& r, const std::filesystem::path& baseDir, VolumeDesc& vol, const ArrayVolumes* arrays) {
  if (int(r.has("file")) + int(r.has("procedural")) + int(r.has("array")) != 1)
    fail("{}: {} needs exactly one of \"file\" and \"procedural\"{}", r.whereSelf(), r.label(),
         arrays ? " (or \"array\")" : "");
  if (r.has("file")) vol.file = r.file("file", baseDir);
  if (r.has("array")) {
    vol.arrayName = r.string("array", "");
    auto it = arrays ? arrays->find(vol.arrayName) : ArrayVolumes::const_iterator();
    if (!arrays || it == arrays->end())
      r.invalid("array", fmt::format("no in-memory volume named {} (they come from nebel's Python module, "
                                     "Scene.add_volume)", show(r.raw("array"))));
    vol.array = it->second;
  }
  if (r.has("procedural")) {
    Reader p = child(r, "procedural", {"type", "seed", "size"});
    vol.procedural.enabled = true;
    vol.procedural.type = p.choice("type", vol.procedural.type);
    vol.procedural.seed = uint64_t(p.integer("seed", 1, 0, 2147483647));
    vol.procedural.size = p.integer("size", 64, 8, 1024);
  }
  vol.grid = r.string("grid", vol.grid);
  vol.optics = r.choice("optics", vol.optics);
  // rho is the medium's extinction ("extinction"; "absorption" is its older name, as in an emission-
  // absorption medium, where the two are the same).
  if (r.has("extinction") && r.has("absorption"))
    r.invalid("absorption", "give one of \"extinction\" and \"absorption\" (its older name), not both");
  const char* rhoKey = r.has("absorption") ? "absorption" : "extinction";
  if (vol.optics == VolumeOptics::Cloud) {
    // Cloud: the emission comes from the lighting; rho(f) is linear in f.
    if (r.has("emission"))
      r.invalid("emission", "a volume with \"optics\": \"cloud\" takes its emission from the sun and sky (see \"albedo\")");
    if (r.has(rhoKey) && !r.raw(rhoKey).is_number())
      r.invalid(rhoKey, "with \"optics\": \"cloud\" must be a number: extinction per metre per unit density");
    vol.cloudExtinction = r.numberIn(rhoKey, vol.cloudExtinction, 0.0, kMaxExtinctionPerMetre, true, true);
    glm::dvec3 a = r.vector<3>("albedo", glm::dvec3(1.0));
    if (a.x < 0 || a.y < 0 || a.z < 0 || a.x > 1 || a.y > 1 || a.z > 1) r.invalid("albedo", "components must be in [0, 1]");
    vol.albedo = glm::vec3(a);
    if (r.has("phase")) {
      const json& ph = r.raw("phase");
      if (ph.is_string()) {
        vol.phase.type = r.choice("phase", vol.phase.type);
        if (vol.phase.type != PhaseType::Isotropic)
          r.invalid("phase", "\"henyey_greenstein\" and \"two_lobe\" take an object: {\"type\": ..., \"g\" or \"g_forward\", \"g_back\", \"weight\"}");
      } else {
        Reader p = child(r, "phase", {"type", "g", "g_forward", "g_back", "weight"});
        vol.phase.type = p.choice("type", PhaseType::Isotropic);
        // |g| < 1: HG's peak (1 + g) / (1 - g)^2 grows without bound at 1 (0.99 gives 19900).
        auto eccentricity = [&](const char* key, double def) { return p.numberIn(key, def, -0.99, 0.99, false, false); };
        if (vol.phase.type == PhaseType::HenyeyGreenstein) {
          for (const char* k : {"g_forward", "g_back", "weight"})
            if (p.has(k)) p.invalid(k, "belongs to \"two_lobe\" (\"henyey_greenstein\" takes \"g\")");
          vol.phase.gForward = eccentricity("g", 0.0);
        } else if (vol.phase.type == PhaseType::TwoLobe) {
          if (p.has("g")) p.invalid("g", "\"two_lobe\" takes \"g_forward\", \"g_back\" and \"weight\"");
          vol.phase.gForward = eccentricity("g_forward", 0.8);
          vol.phase.gBack = eccentricity("g_back", -0.3);
          vol.phase.weight = p.numberIn("weight", 0.7, 0.0, 1.0, false, false);
        } else {
          for (const char* k : {"g", "g_forward", "g_back", "weight"})
            if (p.has(k)) p.invalid(k, "the isotropic phase takes no parameter");
        }
      }
    }
    // No transfer functions: the renderers integrate albedo x g x rho(f) and rho(f) themselves.
    vol.emission.knots = {0.0f};
    vol.emission.values = {glm::vec3(0.0f)};
    vol.absorption.knots = {0.0f};
    vol.absorption.values = {0.0f};
  } else {
    if (r.has("albedo")) r.invalid("albedo", "only applies to \"optics\": \"cloud\"");
    if (r.has("phase")) r.invalid("phase", "only applies to \"optics\": \"cloud\"");
    if (r.has("emission")) {
      vol.emission = readTransfer<glm::vec3>(r, "emission", [&](const json& c) {
        glm::dvec3 v = r.asVector<3>(c, "emission");
        for (int i = 0; i < 3; ++i)
          if (v[i] < 0 || v[i] > kMaxRadiance)
            r.invalid("emission", fmt::format("values must be in [0, {:g}] per metre, got [{}, {}, {}]", kMaxRadiance, v.x, v.y, v.z));
        return glm::vec3(v);
      });
    } else {
      vol.emission.knots = {0.0f};
      vol.emission.values = {glm::vec3(0.0f)};
    }
    if (r.has(rhoKey)) {
      vol.absorption = readTransfer<float>(r, rhoKey, [&](const json& c) {
        double v = r.asNumber(c, rhoKey);
        if (v < 0 || v > kMaxExtinctionPerMetre)
          r.invalid(rhoKey, fmt::format("values must be in [0, {:g}] per metre, got {}", kMaxExtinctionPerMetre, v));
        return float(v);
      });
    } else {
      vol.absorption.knots = {0.0f};
      vol.absorption.values = {0.0f};
    }
  }
  // The default is the fastest method within the pixel budgets on the shipped scenes (nebel bench,
  // docs/scene-format.md): a lit cloud's 3 table lookups a piece cost more than its closed form and
  // miss the budget on the cumulus; an emissive volume's table beats the exact knot walk.
  vol.method = r.choice("method", vol.optics == VolumeOptics::Cloud ? VolumeMethod::Exact : vol.method);
  if (r.has("series")) {
    Reader t = child(r, "series", {"first", "last", "fps"});
    vol.series = true;
    vol.seriesFirst = t.integer("first", 0, 0, 100000000);
    vol.seriesLast = t.integer("last", vol.seriesFirst, vol.seriesFirst, vol.seriesFirst + 99999);
    if (t.has("fps")) vol.seriesFps = t.numberIn("fps", 0.0, 0.0, 1e4, true, false);
    std::string pattern = vol.file.string();
    if (vol.file.empty() || pattern.find("{frame") == std::string::npos)
      r.invalid("series", "needs a \"file\" with a {frame} field, e.g. \"Storm.pvm-t{frame:02}\"");
    try {
      (void)formatFrame(pattern, vol.seriesFirst, "pattern");
    } catch (const UserError& e) {
      r.invalid("file", std::string(e.what()).substr(std::string("pattern: ").size()));
    }
  }
  // world = transform x up_axis x units x file
  glm::dmat4 fileToMetres(1.0);
  if (r.has("units")) {
    const double units = r.numberIn("units", 1.0, kMinScale, kMaxScale, false, false);
    fileToMetres = glm::scale(glm::dmat4(1.0), glm::dvec3(units));
  }
  const std::string upAxis = r.string("up_axis", "y");
  if (upAxis == "z") {  // (x, y, z) -> (x, z, -y): a rotation by -90 degrees about x
    glm::dmat4 zUp(0.0);
    zUp[0][0] = 1.0, zUp[1][2] = -1.0, zUp[2][1] = 1.0, zUp[3][3] = 1.0;  // columns: x -> x, y -> -z, z -> y
    fileToMetres = zUp * fileToMetres;
  } else if (upAxis != "y") {
    r.invalid("up_axis", fmt::format("must be \"y\" (nebel's) or \"z\" (Blender, Houdini, Unreal), got {}", show(r.raw("up_axis"))));
  }
  vol.worldFromFile = r.has("transform") ? readTransform(r, "transform") * fileToMetres : fileToMetres;
  if (r.has("units") && r.has("transform")) checkWellConditioned(r, "units", vol.worldFromFile);
  vol.densityScale = r.numberIn("density_scale", 1.0, 0.0, 1e12, false, false);
  vol.refine = int(r.integer("refine", 1, 1, 8));
}

// The keys a fog layer shares with the ground fog. `extra`: an entry of "fog.layers" (its base may be
// other than the terrain).
void readFogLayer(const Reader& r, const std::filesystem::path& baseDir, FogLayerDesc& f, bool extra) {
  if (r.has("thickness_map") == r.has("procedural"))
    fail("{}: {} needs exactly one of \"thickness_map\" and \"procedural\"{}", r.whereSelf(), r.label(),
         extra ? "" : " (or only \"layers\")");
  if (r.has("thickness_map")) f.thicknessMap = r.file("thickness_map", baseDir);
  if (r.has("procedural")) {
    Reader p = child(r, "procedural", {"seed"});
    f.procedural = true;
    f.seed = uint32_t(p.integer("seed", 1, 0, 2147483647));
  }
  f.thicknessScale = r.numberIn("thickness_scale", f.thicknessScale, 0.0, 1e6, false, false);
  f.displaceMetres = r.numberIn("displace", f.displaceMetres, -1e6, 1e6, false, false);
  f.emission = r.color("emission", f.emission);
  f.absorption = float(r.numberIn("absorption", f.absorption, 0.0, 1e9, false, false));
  f.method = r.choice("method", f.method);
}

void readQuality(const Reader& r, QualityDesc& q) {
  q.lodErrorPixels = r.numberIn("lod_error", 0.0, 0.0, 1e6, false, false);
  q.primitive = r.choice("primitive", q.primitive);
  q.brickSize = int(r.integer("brick_size", q.brickSize, 2, 64));
  q.brickLodPixels = r.numberIn("brick_lod", q.brickLodPixels, 0.0, 1e6, false, false);
  q.brickStep = r.numberIn("brick_step", q.brickStep, 0.0, 64.0, false, false);
  if (q.brickStep > 0.0 && q.brickStep < 0.125)
    r.invalid("brick_step", fmt::format("must be 0 (the exact walk) or at least 0.125 cells, got {}", q.brickStep));
  q.overlapSlices = int(r.integer("overlap_slices", q.overlapSlices, 1, 256));
  q.shadowMap = int(r.integer("shadow_map", q.shadowMap, 0, 4096));
  if (q.shadowMap == 1) r.invalid("shadow_map", "must be 0 (no volume shadows) or at least 2 columns a side");
  q.shadowSlices = int(r.integer("shadow_slices", q.shadowSlices, 2, 256));
  q.skyMap = int(r.integer("sky_map", q.skyMap, 0, 4096));
  if (q.skyMap == 1) r.invalid("sky_map", "must be 0 (the volumes do not occlude the sky) or at least 2 columns a side");
  q.walks = int(r.integer("walks", q.walks, 0, 65536));
  q.walkDevice = r.choice("walk_device", q.walkDevice);
  if (r.has("preint_table")) {
    glm::dvec3 t = r.vector<3>("preint_table", glm::dvec3(q.preintTable));
    for (int i = 0; i < 3; ++i)
      if (t[i] < 2 || t[i] > 1024 || std::floor(t[i]) != t[i])
        r.invalid("preint_table", "each resolution must be an integer in [2, 1024]");
    q.preintTable = glm::ivec3(t);
  }
  q.preintPrecision = r.choice("preint_precision", q.preintPrecision);
  q.preintLAxis = r.choice("preint_l_axis", q.preintLAxis);
  q.sortKey = r.choice("sort_key", q.sortKey);
}

}  // namespace

void resolveFov(CameraDesc& camera, int width, int height) {
  if (camera.fovXDeg <= 0.0 && camera.focalLengthMm <= 0.0) return;
  const double aspect = double(std::max(width, 1)) / double(std::max(height, 1));
  double tanX = 0.0, tanY = 0.0;  // tangents of the half angles; one of them set
  std::string key = "camera.fov_x_deg";
  if (camera.fovXDeg > 0.0) {
    tanX = std::tan(glm::radians(camera.fovXDeg) * 0.5);
  } else {
    key = "camera.focal_length_mm";
    const double half = camera.sensorWidthMm / (2.0 * camera.focalLengthMm);
    const bool horizontal = camera.sensorFit == SensorFit::Horizontal ||
                            (camera.sensorFit == SensorFit::Auto && width >= height);
    (horizontal ? tanX : tanY) = half;
  }
  if (tanX > 0.0) tanY = tanX / aspect;
  camera.fovYDeg = glm::degrees(2.0 * std::atan(tanY));
  if (!(camera.fovYDeg > 1e-6 && camera.fovYDeg < 180.0 - 1e-6))
    fail("{}: gives a vertical field of view of {} degrees for a {}x{} image, outside (0, 180)", key, camera.fovYDeg,
         width, height);
}

glm::dvec3 scaleFactors(const glm::dmat4& affine) {
  // Cyclic Jacobi on the symmetric A = L^T L (L the linear part): its eigenvalues are the squared
  // singular values. 3x3 converges to double precision in a few sweeps.
  glm::dmat3 l(affine);
  glm::dmat3 a = glm::transpose(l) * l;
  for (int sweep = 0; sweep < 32; ++sweep) {
    double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (!(off > 1e-30 * (a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2]))) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        double c = 1.0 / std::sqrt(t * t + 1.0), sn = t * c;
        glm::dmat3 j(1.0);
        j[p][p] = c, j[q][q] = c, j[q][p] = sn, j[p][q] = -sn;  // column-major: j[col][row]
        a = glm::transpose(j) * a * j;
      }
  }
  double e[3] = {a[0][0], a[1][1], a[2][2]};
  std::sort(e, e + 3);
  return glm::dvec3(std::sqrt(std::max(e[0], 0.0)), std::sqrt(std::max(e[1], 0.0)), std::sqrt(std::max(e[2], 0.0)));
}

namespace {

// A pattern or name for an error message: a hostile one (a gigabyte of width) stays readable.
std::string shownPattern(const std::string& p) { return p.size() > 120 ? p.substr(0, 117) + "..." : p; }

// Every replacement field's numbers (width, precision, fill count) at most kMaxFrameWidth: fmt would
// otherwise build a string of any width asked for (`{frame:>1000000000}`: a gigabyte per name).
constexpr size_t kMaxFrameWidth = 64;

void checkFramePattern(const std::string& pattern, const std::string& what) {
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '{') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '{') {  // an escaped brace
      ++i;
      continue;
    }
    const size_t close = pattern.find('}', i);
    if (close == std::string::npos) break;  // fmt reports the malformed pattern
    const std::string field = pattern.substr(i, close - i);
    for (size_t k = 0; k < field.size();) {
      if (field[k] < '0' || field[k] > '9') {
        ++k;
        continue;
      }
      size_t end = k;
      while (end < field.size() && field[end] >= '0' && field[end] <= '9') ++end;
      if (end - k > 2 || std::stoul(field.substr(k, end - k)) > kMaxFrameWidth)
        fail("{}: {{frame}} pattern '{}': a field width or precision of at most {} characters", what,
             shownPattern(pattern), kMaxFrameWidth);
      k = end;
    }
    i = close;
  }
}

}  // namespace

std::string formatFrame(const std::string& pattern, int frame, const std::string& what) {
  // A path longer than PATH_MAX cannot be opened or created anyway.
  constexpr size_t kMaxPath = 4096;
  if (pattern.size() > kMaxPath)
    fail("{}: {{frame}} pattern of {} characters (at most {})", what, pattern.size(), kMaxPath);
  checkFramePattern(pattern, what);
  std::string out;
  try {
    out = fmt::format(fmt::runtime(pattern), fmt::arg("frame", frame));
  } catch (const fmt::format_error& e) {
    fail("{}: bad {{frame}} pattern '{}' ({})", what, shownPattern(pattern), e.what());
  }
  if (out.size() > kMaxPath)
    fail("{}: {{frame}} pattern '{}' gives a name of {} characters (at most {})", what, shownPattern(pattern),
         out.size(), kMaxPath);
  return out;
}

int seriesSteps(const SceneDesc& scene) {
  int steps = 0;
  for (const VolumeDesc& v : scene.volumes)
    if (v.series) steps = std::max(steps, v.seriesLast - v.seriesFirst + 1);
  return steps;
}

int seriesFrame(const SceneDesc& scene, int step) {
  // The longest series (the first of equals) numbers the steps: a shorter one holds its last file, and
  // its frame numbers would repeat.
  const VolumeDesc* longest = nullptr;
  for (const VolumeDesc& v : scene.volumes)
    if (v.series && (!longest || v.seriesLast - v.seriesFirst > longest->seriesLast - longest->seriesFirst)) longest = &v;
  if (!longest) return step;
  return longest->seriesFirst + std::min(step, longest->seriesLast - longest->seriesFirst);
}

SceneDesc sceneAtStep(const SceneDesc& scene, int step) {
  SceneDesc s = scene;
  for (VolumeDesc& v : s.volumes) {
    if (!v.series) continue;
    v.file = formatFrame(v.file.string(), v.seriesFirst + std::min(step, v.seriesLast - v.seriesFirst), "series");
    v.series = false;
  }
  return s;
}

namespace {

// Applies "a.b.0.c=value" to the document. The value is JSON where it parses as JSON, else a string.
void applyOverride(JsonDocument& doc, const std::string& fullAssignment) {
  // Messages quote the option, shortened: a value may be megabytes long.
  const std::string assignment = fullAssignment.size() > 120 ? fullAssignment.substr(0, 117) + "..." : fullAssignment;
  size_t eq = fullAssignment.find('=');
  if (eq == std::string::npos || eq == 0) fail("--set {}: expected key.path=value", assignment);
  std::string path = fullAssignment.substr(0, eq);
  std::string text = fullAssignment.substr(eq + 1);
  // The value is JSON if it parses as such (with the scene files' limits), else a bare string.
  json value;
  try {
    value = parseJson(text, "--set " + assignment).root;
  } catch (const UserError&) {
    value = text;
  }
  try {
    (void)value.dump();
  } catch (const json::type_error&) {
    fail("--set {}: not valid UTF-8", show(json(assignment)));  // show() replaces the bad bytes
  }
  json* node = &doc.root;
  std::string pointer;
  std::vector<std::string> created;  // keys this option adds: an error there blames the option
  std::stringstream ss(path);
  std::string part;
  std::vector<std::string> parts;
  while (std::getline(ss, part, '.')) parts.push_back(part);
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string& p = parts[i];
    if (p.empty()) fail("--set {}: empty key in '{}'", assignment, path);
    pointer += "/" + p;
    if (node->is_array()) {
      char* end = nullptr;
      unsigned long index = std::strtoul(p.c_str(), &end, 10);
      if (*end != 0 || index >= node->size())
        fail("--set {}: '{}' is not an index of the array ({} elements)", assignment, p, node->size());
      node = &(*node)[index];
    } else {
      if (node->is_null()) *node = json::object();
      if (!node->is_object()) fail("--set {}: '{}' is not an object", assignment, pointer);
      if (!node->contains(p)) created.push_back(pointer);
      node = &(*node)[p];
    }
  }
  *node = value;
  doc.overrideLabels[pointer] = "--set " + assignment;
  for (const std::string& c : created) doc.overrideLabels[c] = "--set " + assignment;
}

}  // namespace

SceneDesc parseScene(const std::string& text, const std::string& name, const std::filesystem::path& baseDir,
                     const std::vector<std::string>& overrides, const ArrayVolumes* arrays) {
  JsonDocument doc = parseJson(text, name);
  for (const auto& o : overrides) applyOverride(doc, o);
  SceneDesc scene;
  Reader root(doc, doc.root, "", "",
              {"image", "camera", "sky", "ground", "sun", "ambient", "volumes", "terrain", "fog", "haze", "quality", "comment"});
  if (root.has("image")) readImage(child(root, "image", {"width", "height", "background", "exposure_ev", "tonemap"}), scene.image);
  if (root.has("camera"))
    readCamera(child(root, "camera",
                     {"position", "look_at", "up", "fov_y_deg", "fov_x_deg", "focal_length_mm", "sensor_width_mm",
                      "sensor_fit", "near", "far", "path"}),
               scene.camera, scene.cameraPath);
  else
    readCamera(Reader(doc, json::object(), "/camera", "camera", {}), scene.camera, scene.cameraPath);
  resolveFov(scene.camera, scene.image.width, scene.image.height);
  if (root.has("sky")) {
    Reader r = child(root, "sky", {"zenith", "horizon"});
    scene.sky.enabled = true;
    scene.sky.zenith = r.color("zenith", scene.sky.zenith);
    scene.sky.horizon = r.color("horizon", scene.sky.horizon);
  }
  if (root.has("ground")) {
    Reader r = child(root, "ground", {"height", "albedo", "checker"});
    scene.ground.enabled = true;
    scene.ground.heightMetres = r.numberIn("height", 0.0, -1e9, 1e9, false, false);
    scene.ground.albedo = r.color("albedo", scene.ground.albedo);
    for (int i = 0; i < 3; ++i)
      if (scene.ground.albedo[i] > 1.0f) r.invalid("albedo", "components must be in [0, 1]");
    scene.ground.checkerMetres = r.numberIn("checker", 0.0, 0.0, 1e9, false, false);
  }
  if (root.has("sun")) {
    Reader r = child(root, "sun", {"direction", "color", "intensity", "irradiance"});
    scene.sun.enabled = true;
    glm::dvec3 d = r.vector<3>("direction", glm::dvec3(scene.sun.direction));
    if (glm::length(d) == 0.0) r.invalid("direction", "must not be the zero vector");
    scene.sun.direction = glm::vec3(glm::normalize(d));
    scene.sun.color = r.color("color", scene.sun.color);
    if (r.has("intensity") && r.has("irradiance"))
      r.invalid("irradiance", "give one of \"intensity\" (E / pi) and \"irradiance\" (E), not both");
    scene.sun.intensity = float(r.numberIn("intensity", scene.sun.intensity, 0.0, 1e9, false, false));
    // E on a surface facing the sun; a white Lambertian surface reflects radiance E / pi.
    if (r.has("irradiance"))
      scene.sun.intensity = float(r.numberIn("irradiance", 0.0, 0.0, 1e9, false, false) / std::numbers::pi);
  }
  if (root.has("ambient")) scene.ambient = root.color("ambient", scene.ambient);
  if (root.has("volumes")) {
    const json& vols = root.raw("volumes");
    if (!vols.is_array()) root.invalid("volumes", "must be an array of volume objects");
    for (size_t i = 0; i < vols.size(); ++i) {
      std::string idx = std::to_string(i);
      Reader r(doc, vols[i], "/volumes/" + idx, "volumes." + idx,
               {"file", "procedural", "array", "grid", "optics", "emission", "extinction", "absorption", "albedo", "phase", "method",
                "series", "transform", "up_axis", "units", "density_scale", "refine"});
      VolumeDesc v;
      readVolume(r, baseDir, v, arrays);
      scene.volumes.push_back(std::move(v));
    }
  }
  if (root.has("terrain")) {
    Reader r = child(root, "terrain", {"height_map", "procedural", "size", "height_scale", "texture", "albedo", "lod", "shadows"});
    TerrainDesc& t = scene.terrain;
    t.enabled = true;
    if (r.has("height_map") == r.has("procedural"))
      fail("{}: 'terrain' needs exactly one of \"height_map\" and \"procedural\"", r.whereSelf());
    if (r.has("height_map")) t.heightMap = r.file("height_map", baseDir);
    if (r.has("procedural")) {
      Reader p = child(r, "procedural", {"seed", "resolution", "shape"});
      t.procedural = true;
      t.seed = uint32_t(p.integer("seed", 1, 0, 2147483647));
      t.proceduralResolution = p.integer("resolution", 513, 17, 8193);
      if (p.has("shape")) {
        const std::string shape = p.string("shape", "hills");
        if (shape != "hills" && shape != "island") p.invalid("shape", fmt::format("must be \"hills\" or \"island\", got \"{}\"", shape));
        t.island = shape == "island";
      }
    }
    glm::dvec2 size = r.vector<2>("size", t.sizeMetres);
    if (!(size.x > 0 && size.y > 0 && size.x <= kMaxTerrainExtentMetres && size.y <= kMaxTerrainExtentMetres))
      r.invalid("size", fmt::format("both extents must be in (0, {:g}] metres, got [{}, {}]", kMaxTerrainExtentMetres, size.x, size.y));
    t.sizeMetres = size;
    t.sizeGiven = r.has("size");
    t.heightScale = r.numberIn("height_scale", t.heightScale, 0.0, 1e6, false, false);
    t.heightScaleGiven = r.has("height_scale");
    if (r.has("texture")) t.texture = r.file("texture", baseDir);
    t.albedo = r.color("albedo", t.albedo);
    t.shadows = r.boolean("shadows", t.shadows);
    if (r.has("lod")) {
      Reader l = child(r, "lod", {"res", "min_res"});
      t.lodRes = l.numberIn("res", t.lodRes, 0.0, 1e12, true, false);
      t.lodMinRes = l.numberIn("min_res", t.lodMinRes, 1.0, 1e6, false, false);
    }
  }
  if (root.has("fog")) {
    Reader r = child(root, "fog",
                     {"thickness_map", "procedural", "thickness_scale", "displace", "emission", "absorption", "method", "layers"});
    FogDesc& f = scene.fog;
    f.enabled = true;
    if (!scene.terrain.enabled) fail("{}: 'fog' lies on a terrain: the scene needs a \"terrain\"", r.whereSelf());
    bool hasLayers = r.has("layers");
    if (hasLayers) {
      const json& layers = r.raw("layers");
      if (!layers.is_array()) r.invalid("layers", "must be an array of fog layer objects");
      for (size_t i = 0; i < layers.size(); ++i) {
        std::string idx = std::to_string(i);
        Reader l(doc, layers[i], r.childPointer("layers") + "/" + idx, r.childDotted("layers") + "." + idx,
                 {"name", "base", "thickness_map", "procedural", "thickness_scale", "displace", "emission", "absorption",
                  "method", "lod"});
        FogLayerDesc layer;
        readFogLayer(l, baseDir, layer, /*extra=*/true);
        layer.name = l.string("name", "layer " + idx);
        if (l.has("base")) {
          const json& b = l.raw("base");
          if (b.is_string()) {
            if (b.get<std::string>() != "terrain")
              l.invalid("base", fmt::format("must be \"terrain\" or {{\"height_map\", \"height_scale\"}}, got {}", show(b)));
          } else {
            Reader br = child(l, "base", {"height_map", "height_scale"});
            if (!br.has("height_map")) fail("{}: {} needs a \"height_map\" (or use \"base\": \"terrain\")", br.whereSelf(), br.label());
            layer.baseIsTerrain = false;
            layer.baseHeightMap = br.file("height_map", baseDir);
            layer.baseHeightScale = br.numberIn("height_scale", layer.baseHeightScale, 0.0, 1e6, false, false);
          }
        }
        if (l.has("lod")) {
          Reader lr = child(l, "lod", {"res_factor"});
          layer.lodResFactor = lr.numberIn("res_factor", layer.lodResFactor, 0.0, 1e6, true, false);
        }
        f.layers.push_back(std::move(layer));
      }
    }
    // The ground fog: needs its thickness map, unless the fog is only its layers.
    if (r.has("thickness_map") || r.has("procedural") || !hasLayers) {
      readFogLayer(r, baseDir, f, /*extra=*/false);
    } else {
      for (const char* key : {"thickness_scale", "displace", "emission", "absorption", "method"})
        if (r.has(key))
          r.invalid(key, "applies to the ground fog, which needs \"thickness_map\" or \"procedural\" (this fog has only \"layers\")");
    }
  }
  if (root.has("haze")) {
    Reader r = child(root, "haze", {"density", "scale_height", "rayleigh", "sea_level"});
    HazeDesc& h = scene.haze;
    h.enabled = true;
    h.density = r.numberIn("density", h.density, 0.0, 1e9, false, false);
    h.scaleHeightMetres = r.numberIn("scale_height", h.scaleHeightMetres, 1.0, 1e9, false, false);
    glm::dvec3 b = r.vector<3>("rayleigh", h.rayleigh);
    for (int i = 0; i < 3; ++i)
      if (!(b[i] >= 0.0 && b[i] <= 1.0))
        r.invalid("rayleigh", fmt::format("components must be in [0, 1] per metre, got [{}, {}, {}]", b.x, b.y, b.z));
    h.rayleigh = b;
    h.seaLevelMetres = r.numberIn("sea_level", h.seaLevelMetres, -1e6, 1e6, false, false);
  }
  if (root.has("quality"))
    readQuality(child(root, "quality",
                      {"preint_table", "primitive", "lod_error", "preint_precision", "preint_l_axis", "sort_key", "brick_size",
                       "brick_lod", "brick_step", "overlap_slices", "shadow_map", "shadow_slices", "sky_map", "walks", "walk_device"}),
                scene.quality);
  return scene;
}

SceneDesc loadScene(const std::filesystem::path& file, const std::vector<std::string>& overrides) {
  const std::string name = file.string();
  std::error_code ec;
  const auto status = std::filesystem::status(file, ec);  // follows links: a link to /dev/zero is a device
  if (ec || !std::filesystem::exists(status)) fail("{}: cannot open scene file: no such file", name);
  if (std::filesystem::is_directory(status)) fail("{}: is a directory, not a scene file", name);
  if (!std::filesystem::is_regular_file(status))
    fail("{}: not a regular file (a device, pipe or socket), not a scene file", name);
  std::ifstream in(file, std::ios::binary);
  if (!in) fail("{}: cannot open scene file", name);
  // Read at most one byte past the cap: a file that grows while read (or whose size lies, /proc) stops there.
  std::string text(kMaxSceneFileBytes + 1, '\0');
  in.read(text.data(), std::streamsize(text.size()));
  if (in.bad()) fail("{}: cannot read scene file", name);
  text.resize(size_t(in.gcount()));
  if (text.size() > kMaxSceneFileBytes)
    fail("{}: scene file larger than {} MiB (scenes are JSON; grids and maps belong in their own files)", name,
         kMaxSceneFileBytes >> 20);
  std::filesystem::path base = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  SceneDesc scene = parseScene(text, name, std::filesystem::absolute(base), overrides);
  scene.file = file;
  return scene;
}

}  // namespace nebel
