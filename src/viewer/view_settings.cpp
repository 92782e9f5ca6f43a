// The viewer's settings and presets, and the scene and `--set` keys they give (see view_settings.h).
#include "viewer/view_settings.h"

#include "core/enum_names.h"

namespace nebel {
namespace {

// The presets (L): draft = coarser terrain LOD and table and the bricks' march at a sample a cell
// (quality.brick_step 1: 3-6x the frame rate on smooth clouds, docs/benchmarks.md), fine = finer and the
// exact walk; "scene" = the file's values.
struct QualityPreset {
  double lodFactor;
  glm::ivec3 table;
  double brickStep;
};
QualityPreset preset(Quality q) {
  if (q == Quality::Draft) return {0.25, {32, 32, 16}, 1.0};
  return {4.0, {192, 192, 96}, 0.0};  // 57 MB of RGBA32F table (the default 128 x 128 x 64 is 16 MB)
}

std::string jsonText(const nlohmann::json& j) { return j.dump(); }  // shortest round-trip doubles

nlohmann::json vec3Json(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

}  // namespace

const char* qualityName(Quality q) { return q == Quality::Draft ? "draft" : q == Quality::Fine ? "fine" : "scene"; }
// The scene file's name of the method (core/enum_names.h: its names are string literals, so null-terminated).
const char* methodName(VolumeMethod m) { return enumName(m).data(); }

VolumeMethod nextMethod(VolumeMethod m) {
  return m == VolumeMethod::Pcp ? VolumeMethod::Preintegrated
         : m == VolumeMethod::Preintegrated ? VolumeMethod::Exact
                                            : VolumeMethod::Pcp;
}

Quality nextQuality(Quality q) {
  return q == Quality::Scene ? Quality::Draft : q == Quality::Draft ? Quality::Fine : Quality::Scene;
}

SceneDesc effectiveScene(const SceneDesc& base, const ViewSettings& s, int width, int height) {
  SceneDesc e = base;
  e.image.width = width;
  e.image.height = height;
  if (!s.terrain) e.terrain.enabled = false;
  if (!s.fog || !e.terrain.enabled) e.fog.enabled = false;
  if (!s.clouds) e.volumes.clear();
  if (s.method >= 0)
    for (VolumeDesc& v : e.volumes) v.method = VolumeMethod(s.method);
  if (s.quality != Quality::Scene) {
    QualityPreset p = preset(s.quality);
    e.terrain.lodRes = base.terrain.lodRes * p.lodFactor;
    e.quality.preintTable = p.table;
    e.quality.brickStep = p.brickStep;
  }
  return e;
}

std::vector<std::string> settingAssignments(const SceneDesc& base, const ViewSettings& s, bool& complete) {
  std::vector<std::string> out;
  complete = true;
  if (!s.clouds && !base.volumes.empty()) out.push_back("volumes=[]");
  if (s.clouds && s.method >= 0)
    for (size_t i = 0; i < base.volumes.size(); ++i)
      out.push_back("volumes." + std::to_string(i) + ".method=" + methodName(VolumeMethod(s.method)));
  if (s.quality != Quality::Scene) {
    QualityPreset p = preset(s.quality);
    if (base.terrain.enabled) out.push_back("terrain.lod.res=" + jsonText(base.terrain.lodRes * p.lodFactor));
    out.push_back("quality.preint_table=" + jsonText({p.table.x, p.table.y, p.table.z}));
    out.push_back("quality.brick_step=" + jsonText(p.brickStep));
  }
  if ((!s.terrain && base.terrain.enabled) || (!s.fog && base.fog.enabled)) complete = false;  // no key removes them
  return out;
}

std::vector<std::string> cameraAssignments(const CameraDesc& c) {
  return {"camera.position=" + jsonText(vec3Json(c.position)), "camera.look_at=" + jsonText(vec3Json(c.lookAt)),
          "camera.up=" + jsonText(vec3Json(c.up)), "camera.fov_y_deg=" + jsonText(c.fovYDeg),
          "camera.near=" + jsonText(c.nearMetres), "camera.far=" + jsonText(c.farMetres)};
}

nlohmann::ordered_json cameraJson(const CameraDesc& c) {
  return {{"position", vec3Json(c.position)}, {"look_at", vec3Json(c.lookAt)}, {"up", vec3Json(c.up)},
          {"fov_y_deg", c.fovYDeg}, {"near", c.nearMetres}, {"far", c.farMetres}};
}

bool sameCamera(const CameraDesc& a, const CameraDesc& b) {
  return a.position == b.position && a.lookAt == b.lookAt && a.up == b.up && a.fovYDeg == b.fovYDeg &&
         a.nearMetres == b.nearMetres && a.farMetres == b.farMetres;
}

}  // namespace nebel
