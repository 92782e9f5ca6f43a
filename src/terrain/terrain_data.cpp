// Terrain loading: the maps in the order the scene lists them (terrain, ground fog, layers, texture), so
// a scene with several bad files reports the first.
#include "terrain/terrain_data.h"

#include "core/error.h"

#include <algorithm>

namespace nebel {
namespace {

double maxThickness(const HeightField& map, const FogLayerDesc& d) {
  float m = 0.0f;
  for (float v : map.values) m = std::max(m, v);
  return double(m) * d.thicknessScale;
}

HeightField thicknessOf(const FogLayerDesc& f, const HeightField& base) {
  return f.procedural ? proceduralFogMap(base, f.seed, std::max(base.width, base.height)) : readHeightMap(f.thicknessMap);
}

}  // namespace

TerrainData loadTerrain(const SceneDesc& scene) {
  NEBEL_CHECK(scene.terrain.enabled, "loadTerrain on a scene without terrain");
  const TerrainDesc& terrain = scene.terrain;
  TerrainData data;
  data.heights = terrain.procedural ? proceduralTerrain(terrain.seed, terrain.proceduralResolution)
                                    : readHeightMap(terrain.heightMap);
  // The ground fog: its roughness merged into the terrain's own LOD, its prisms on the terrain mesh.
  const bool ground = scene.fog.hasGround();
  HeightField fogMap;
  if (ground) {
    fogMap = thicknessOf(scene.fog, data.heights);
    FogLayerData g;
    g.name = "ground";
    g.thicknessMaxMetres = maxThickness(fogMap, scene.fog);
    data.fogLayers.push_back(std::move(g));
  }
  data.lod = std::make_unique<TerrainLod>(data.heights, ground ? &fogMap : nullptr, terrain, ground ? &scene.fog : nullptr);
  // Extra layers: each its own LOD over its base (the terrain's map or its own), spanning the terrain.
  if (scene.fog.enabled) {
    for (const FogLayerDesc& d : scene.fog.layers) {
      FogLayerData l;
      l.name = d.name;
      TerrainDesc base = terrain;
      HeightField own;
      if (!d.baseIsTerrain) {
        own = readHeightMap(d.baseHeightMap);
        base.heightMap = d.baseHeightMap;
        base.heightScale = d.baseHeightScale;
        base.procedural = false;
      }
      const HeightField& baseHeights = d.baseIsTerrain ? data.heights : own;
      HeightField thickness = thicknessOf(d, baseHeights);
      l.thicknessMaxMetres = maxThickness(thickness, d);
      l.lod = std::make_unique<TerrainLod>(baseHeights, &thickness, base, &d);
      data.fogLayers.push_back(std::move(l));
    }
  }

  if (!terrain.texture.empty()) {
    ColorImage tex = readColorImage(terrain.texture);
    TerrainTexture& t = data.texture;
    t.width = uint32_t(tex.w);
    t.height = uint32_t(tex.h);
    t.rgba.resize(size_t(tex.w) * tex.h * 4);
    for (size_t i = 0; i < size_t(tex.w) * tex.h; ++i) {
      for (int c = 0; c < 3; ++c) t.rgba[i * 4 + c] = tex.rgb[i * 3 + c];
      t.rgba[i * 4 + 3] = 255;
    }
  }
  return data;
}

}  // namespace nebel
