// What the viewer's keys change (fog, clouds, terrain, the volume method, a quality preset), the scene
// those settings give, and the `nebel render --set` assignments that reproduce a view. No Vulkan.
#pragma once

#include "core/scene.h"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace nebel {

enum class Quality { Scene, Draft, Fine };
const char* qualityName(Quality q);
const char* methodName(VolumeMethod m);

struct ViewSettings {
  bool fog = true, clouds = true, terrain = true;
  int method = -1;  // -1: each volume as the scene says; else a VolumeMethod for all
  Quality quality = Quality::Scene;
  bool operator==(const ViewSettings&) const = default;
};

// What a Renderer is (to be) built for: settings and size.
struct BuildTarget {
  ViewSettings settings;
  int width = 0, height = 0;
  bool operator==(const BuildTarget&) const = default;
};

// M cycles pcp -> preintegrated -> exact -> pcp; L cycles scene -> draft -> fine -> scene.
VolumeMethod nextMethod(VolumeMethod m);
Quality nextQuality(Quality q);

// The scene file's description with the settings applied, at width x height.
SceneDesc effectiveScene(const SceneDesc& base, const ViewSettings& s, int width, int height);

// `nebel render --set` assignments that reproduce the settings where a key can express them; complete
// is false where one cannot (fog or terrain switched off: no key removes them).
std::vector<std::string> settingAssignments(const SceneDesc& base, const ViewSettings& s, bool& complete);
std::vector<std::string> cameraAssignments(const CameraDesc& c);
// The camera as the scene file spells it ("position", "look_at", "up", "fov_y_deg", "near", "far").
nlohmann::ordered_json cameraJson(const CameraDesc& c);

bool sameCamera(const CameraDesc& a, const CameraDesc& b);

}  // namespace nebel
