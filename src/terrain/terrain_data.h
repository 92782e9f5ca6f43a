// The terrain's CPU description: its maps read and its LOD hierarchies built (the terrain's, with the
// ground fog's roughness merged in, and one per extra fog layer), beside the volume meshes and made the
// same way: on any thread, without the device. TerrainRenderer (src/render) draws from it; one can be
// shared by several renderers (TerrainLod::build is const; concurrent builds take turns).
#pragma once

#include "core/scene.h"
#include "terrain/heightmap.h"
#include "terrain/terrain_lod.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace nebel {

// One fog layer's maps: the ground fog (first, when the scene has one) or an extra layer (fog.layers,
// in scene order).
struct FogLayerData {
  std::string name;                  // "ground", or the layer's name
  std::unique_ptr<TerrainLod> lod;   // null: the ground fog (its prisms stand on the terrain's own mesh)
  double thicknessMaxMetres = 0.0;   // the fog map's largest thickness
};

// terrain.texture as 8-bit sRGB RGBA (alpha 255); empty (0 x 0) when the scene gives none.
struct TerrainTexture {
  uint32_t width = 0, height = 0;
  std::vector<uint8_t> rgba;
};

struct TerrainData {
  HeightField heights;              // the terrain map as read (for measuring the LOD's error)
  std::unique_ptr<TerrainLod> lod;  // the terrain's, the ground fog's roughness merged in
  std::vector<FogLayerData> fogLayers;  // empty when fog is off
  TerrainTexture texture;
};

// Reads scene.terrain's maps (or generates the procedural ones), scene.fog's and its layers' (when
// fog is on), and the texture, and builds the LODs. Throws UserError naming the file. The Renderer
// drawing it must get a scene with the same terrain and fog: the LODs depend on their maps, scales and
// sizes (not on lod.res, which is applied per frame).
TerrainData loadTerrain(const SceneDesc& scene);

}  // namespace nebel
