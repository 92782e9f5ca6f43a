// Terrain loading: the maps in the order the scene lists them (terrain, ground fog, layers, texture), so
// a scene with several bad files reports the first.
#include "terrain/terrain_data.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace nebel {
namespace {

double maxThickness(const HeightField& map, const FogLayerDesc& d) {
  float m = 0.0f;
  for (float v : map.values) m = std::max(m, v);
  return double(m) * d.thicknessScale;
}

// A map and the scene keys that name it and its scale, for messages.
struct MapKeys {
  std::string map, scale;  // "terrain.height_map", "terrain.height_scale"
};

// Reads a height or thickness map and checks it at once, naming its key and file: before anything is
// made from it (the procedural fog is generated from the terrain's map and blamed itself for a 1x1 one).
// Its metres, |value| x scale, stay within kMaxTerrainExtentMetres, as terrain.size does: an EXR holds
// any float, and heights of 3e38 x height_scale overflowed the float positions (the terrain vanished,
// exit 0). PGM and PNG values are at most 1, so only their scale (at most 1e6) bounds them.
HeightField readMap(const std::filesystem::path& file, double scale, const MapKeys& keys) {
  HeightField map = readHeightMap(file);
  // The map spans the terrain from its first to its last row and column.
  if (map.width < 2 || map.height < 2)
    fail("{}: {}: the map is {}x{} pixels; it needs at least 2x2", keys.map, file.string(), map.width, map.height);
  size_t largest = 0;
  for (size_t i = 1; i < map.values.size(); ++i)
    if (std::abs(map.values[i]) > std::abs(map.values[largest])) largest = i;
  const double metres = double(map.values[largest]) * scale;
  if (std::abs(metres) > kMaxTerrainExtentMetres)
    fail("{}: {}: value {:g} at pixel ({}, {}) x {} {:g} = {:g} m, outside [-{:g}, {:g}] m (the bound of terrain.size)",
         keys.map, file.string(), map.values[largest], largest % size_t(map.width), largest / size_t(map.width),
         keys.scale, scale, metres, kMaxTerrainExtentMetres, kMaxTerrainExtentMetres);
  return map;
}

// Procedural maps hold values in [0, 1]: within the bound at any scale the scene accepts.
HeightField thicknessOf(const FogLayerDesc& f, const HeightField& base, const MapKeys& keys) {
  return f.procedural ? proceduralFogMap(base, f.seed, std::max(base.width, base.height))
                      : readMap(f.thicknessMap, f.thicknessScale, keys);
}

}  // namespace

TerrainData loadTerrain(const SceneDesc& scene) {
  NEBEL_CHECK(scene.terrain.enabled, "loadTerrain on a scene without terrain");
  const TerrainDesc& terrain = scene.terrain;
  TerrainData data;
  data.heights = terrain.procedural ? (terrain.island ? proceduralIsland(terrain.seed, terrain.proceduralResolution)
                                                     : proceduralTerrain(terrain.seed, terrain.proceduralResolution))
                                    : readMap(terrain.heightMap, terrain.heightScale, {"terrain.height_map", "terrain.height_scale"});
  // The ground fog: its roughness merged into the terrain's own LOD, its prisms on the terrain mesh.
  const bool ground = scene.fog.hasGround();
  HeightField fogMap;
  if (ground) {
    fogMap = thicknessOf(scene.fog, data.heights, {"fog.thickness_map", "fog.thickness_scale"});
    FogLayerData g;
    g.name = "ground";
    g.thicknessMaxMetres = maxThickness(fogMap, scene.fog);
    data.fogLayers.push_back(std::move(g));
  }
  data.lod = std::make_unique<TerrainLod>(data.heights, ground ? &fogMap : nullptr, terrain, ground ? &scene.fog : nullptr);
  // Extra layers: each its own LOD over its base (the terrain's map or its own), spanning the terrain.
  if (scene.fog.enabled) {
    for (size_t i = 0; i < scene.fog.layers.size(); ++i) {
      const FogLayerDesc& d = scene.fog.layers[i];
      const std::string key = fmt::format("fog.layers.{}", i);
      FogLayerData l;
      l.name = d.name;
      TerrainDesc base = terrain;
      HeightField own;
      if (!d.baseIsTerrain) {
        own = readMap(d.baseHeightMap, d.baseHeightScale, {key + ".base.height_map", key + ".base.height_scale"});
        base.heightMap = d.baseHeightMap;
        base.heightScale = d.baseHeightScale;
        base.procedural = false;
      }
      const HeightField& baseHeights = d.baseIsTerrain ? data.heights : own;
      HeightField thickness = thicknessOf(d, baseHeights, {key + ".thickness_map", key + ".thickness_scale"});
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
