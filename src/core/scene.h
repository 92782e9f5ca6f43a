// The scene description: plain structs parsed from a JSON scene file (docs/scene-format.md), with
// command-line overrides applied. Parsing, description and construction are separate steps: nothing
// here loads data files or touches the device.
#pragma once

#include "core/enum_table.h"
#include "core/transfer.h"

#include <glm/glm.hpp>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nebel {

enum class Tonemap { None, Aces, Reinhard };
constexpr EnumName<Tonemap> kTonemapNames[] = {
    {Tonemap::Aces, "aces"}, {Tonemap::Reinhard, "reinhard"}, {Tonemap::None, "none"}};
constexpr auto enumTable(Tonemap) { return std::span(kTonemapNames); }

struct ImageDesc {
  int width = 512;
  int height = 384;
  glm::vec3 background{0.0f};  // linear radiance behind everything
  float exposureEv = 0.0f;     // PNG only: radiance x 2^ev before the tone map
  Tonemap tonemap = Tonemap::Aces;
};

// How a focal length meets the image (Blender's sensor fit): "auto" the sensor spans the image's longer
// side, "horizontal" its width, "vertical" its height.
enum class SensorFit { Auto, Horizontal, Vertical };
constexpr EnumName<SensorFit> kSensorFitNames[] = {
    {SensorFit::Auto, "auto"}, {SensorFit::Horizontal, "horizontal"}, {SensorFit::Vertical, "vertical"}};
constexpr auto enumTable(SensorFit) { return std::span(kSensorFitNames); }

struct CameraDesc {
  glm::dvec3 position{0.0, 2.0, 10.0};  // metres, world
  glm::dvec3 lookAt{0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  double fovYDeg = 45.0;  // vertical field of view (what the renderers read; resolveFov sets it)
  double nearMetres = 0.1;  // planar distance along the view axis
  double farMetres = 100000.0;
  // The field of view as the scene gave it, when not as fov_y_deg (0: not given): the horizontal one,
  // or a focal length over a sensor width (both mm). They depend on the image's aspect, so resolveFov
  // turns them into fovYDeg once the image size is final.
  double fovXDeg = 0.0;
  double focalLengthMm = 0.0;
  double sensorWidthMm = 36.0;
  SensorFit sensorFit = SensorFit::Auto;
};

// Sets camera.fovYDeg from fov_x_deg or focal_length_mm for an image of width x height (no-op when the
// scene gave fov_y_deg). UserError naming the key when the result leaves (0, 180) degrees.
void resolveFov(CameraDesc& camera, int width, int height);

// camera.path: keyframes the camera passes through at their times (seconds); a key's `up` and
// `fovYDeg` default to the camera's (fovYDeg 0: the camera's, as resolved for the image).
enum class PathInterpolation { Linear, CatmullRom };
constexpr EnumName<PathInterpolation> kPathInterpolationNames[] = {
    {PathInterpolation::Linear, "linear"}, {PathInterpolation::CatmullRom, "catmull_rom"}};
constexpr auto enumTable(PathInterpolation) { return std::span(kPathInterpolationNames); }
struct CameraKeyDesc {
  double time = 0.0;
  glm::dvec3 position{0.0}, lookAt{0.0}, up{0.0, 1.0, 0.0};
  double fovYDeg = 0.0;  // 0: the camera's
};
struct CameraPathDesc {
  std::vector<CameraKeyDesc> keys;  // times strictly increasing; empty: no path
  PathInterpolation interpolation = PathInterpolation::CatmullRom;
};

// Sky gradient behind the scene, by the elevation of the view ray; absent: the background colour.
struct SkyDesc {
  bool enabled = false;
  glm::vec3 zenith{0.25f, 0.45f, 0.85f};
  glm::vec3 horizon{0.75f, 0.82f, 0.92f};
};

// An opaque, infinite ground plane y = height, Lambertian.
struct GroundDesc {
  bool enabled = false;
  double heightMetres = 0.0;
  glm::vec3 albedo{0.3f, 0.3f, 0.3f};
  double checkerMetres = 0.0;  // side of a checker pattern (albedo x 0.6 on odd squares); 0 = off
};

struct SunDesc {
  bool enabled = false;
  glm::vec3 direction{0.0f, 1.0f, 0.0f};  // unit, towards the sun
  glm::vec3 color{1.0f};
  // The radiance a white Lambertian surface facing the sun reflects, per unit colour: the irradiance E
  // over pi ("intensity"; "irradiance" gives E itself, as Mitsuba's and Blender's suns take it).
  float intensity = 3.0f;
};

enum class VolumeMethod { Preintegrated, Exact, Pcp };
constexpr EnumName<VolumeMethod> kVolumeMethodNames[] = {
    {VolumeMethod::Preintegrated, "preintegrated"}, {VolumeMethod::Exact, "exact"}, {VolumeMethod::Pcp, "pcp"}};
constexpr auto enumTable(VolumeMethod) { return std::span(kVolumeMethodNames); }

// How a volume's values become light: "emissive" (the transfer functions e(s), rho(s)) or "cloud"
// (emission albedo x g x rho(f), absorption rho(f) = cloudExtinction x f, with g the sun-lit
// radiance the `radiance` pass computes per vertex; docs/lighting.md).
enum class VolumeOptics { Emissive, Cloud };
constexpr EnumName<VolumeOptics> kVolumeOpticsNames[] = {
    {VolumeOptics::Emissive, "emissive"}, {VolumeOptics::Cloud, "cloud"}};
constexpr auto enumTable(VolumeOptics) { return std::span(kVolumeOpticsNames); }

// The cloud generator's shapes (src/volume/cloudgen.h has their extents and noise).
enum class CloudType { Cumulus, Stratus, Cirrus, Cumulonimbus };
constexpr EnumName<CloudType> kCloudTypeNames[] = {
    {CloudType::Cumulus, "cumulus"}, {CloudType::Stratus, "stratus"}, {CloudType::Cirrus, "cirrus"},
    {CloudType::Cumulonimbus, "cumulonimbus"}};
constexpr auto enumTable(CloudType) { return std::span(kCloudTypeNames); }

// A cloud generated by nebel instead of read from a file (the same generator as `nebel mkcloud`).
struct ProceduralCloudDesc {
  bool enabled = false;
  CloudType type = CloudType::Cumulus;
  uint64_t seed = 1;
  int size = 64;  // voxels along the longest axis
};

// A volume's scalars s (transfer-function knot positions, density_scale x voxel values) within
// [-kMaxVolumeScalar, kMaxVolumeScalar]: the GPU path's float arithmetic adds and subtracts two of them
// (2e38 < FLT_MAX, 3.4e38) and interpolates between them with room left for rounding. A knot beyond
// it is an error of the scene, a value beyond it one of the volume's loader.
inline constexpr double kMaxVolumeScalar = 1e38;
// The largest extinction per metre: an emissive volume's absorption values, a cloud's absorption and
// its absorption x its largest density (checked once the volume is loaded): the float path squares it
// (optics.glsl's equal-depth cuts), 1e18, and multiplies it by segments of up to ~1e11 m.
inline constexpr double kMaxExtinctionPerMetre = 1e9;

// A volume's voxels held in memory, not in a file (nebel's Python module: Volume.from_numpy; a scene
// volume's "array" names one): values x fastest (value(i, j, k) = values[i + dims.x (j + dims.y k)]),
// voxel (i, j, k) at fileFromIndex x (i, j, k) in the volume's own frame.
struct ArrayVolume {
  glm::ivec3 dims{0};
  std::vector<float> values;
  glm::dmat4 fileFromIndex{1.0};
};
using ArrayVolumes = std::map<std::string, std::shared_ptr<const ArrayVolume>>;

// A cloud's phase function (docs/lighting.md "Phase functions"): isotropic, Henyey-Greenstein of
// eccentricity gForward, or the two-lobe mix weight x HG(gForward) + (1 - weight) x HG(gBack).
enum class PhaseType { Isotropic, HenyeyGreenstein, TwoLobe };
constexpr EnumName<PhaseType> kPhaseTypeNames[] = {{PhaseType::Isotropic, "isotropic"},
                                                   {PhaseType::HenyeyGreenstein, "henyey_greenstein"},
                                                   {PhaseType::TwoLobe, "two_lobe"}};
constexpr auto enumTable(PhaseType) { return std::span(kPhaseTypeNames); }
struct PhaseDesc {
  PhaseType type = PhaseType::Isotropic;
  double gForward = 0.0, gBack = 0.0, weight = 1.0;
  bool isotropic() const { return type == PhaseType::Isotropic; }
};

struct VolumeDesc {
  std::filesystem::path file;  // absolute (resolved against the scene file's folder); empty when procedural
  std::shared_ptr<const ArrayVolume> array;  // "array": voxels in memory (parseScene's `arrays`)
  std::string arrayName;
  ProceduralCloudDesc procedural;
  std::string grid = "density";
  TransferRGB emission;        // e(s): RGB radiance per metre
  TransferScalar absorption;   // rho(s): extinction per metre
  VolumeMethod method = VolumeMethod::Preintegrated;
  VolumeOptics optics = VolumeOptics::Emissive;
  double cloudExtinction = 0.1;  // cloud: rho(f) = this x f per metre ("absorption": a number)
  glm::vec3 albedo{1.0f};        // cloud: single-scattering albedo
  PhaseDesc phase;               // cloud: its phase function
  // "series": {"first", "last"}: a time series, one file per step; `file` then holds the pattern with
  // a {frame} field in fmt syntax (e.g. "Storm.pvm-t{frame:02}"), formatted with frame = first..last.
  bool series = false;
  int seriesFirst = 0, seriesLast = 0;
  double seriesFps = 0.0;  // "series.fps": steps per second of an animation (0: one step per frame)
  // "transform" x "up_axis" x "units": world from the file's world space ("units": metres per file
  // unit; "up_axis": "z" turns a Z-up file (Blender, Houdini, Unreal) into nebel's Y-up world).
  glm::dmat4 worldFromFile{1.0};
  double densityScale = 1.0;      // s = densityScale x voxel value
  int refine = 1;                 // "refine": the lattice this many times finer (refineLatticeMesh)
};

// The terrain's extents in metres: terrain.size, and its maps' vertical extents (|value x height_scale|,
// |thickness x thickness_scale|, checked as the maps are read): within them the float positions of the
// terrain, its fog and the camera-relative GPU path stay finite and resolve the terrain.
inline constexpr double kMaxTerrainExtentMetres = 1e7;

// Terrain from a height map (docs/scene-format.md): elevation = value / maxval x heightScale metres;
// the map spans sizeMetres in x and z, centred at the origin; column index along +x, row 0 on the -z edge.
struct TerrainDesc {
  bool enabled = false;
  std::filesystem::path heightMap;
  glm::dvec2 sizeMetres{1000.0, 1000.0};
  double heightScale = 100.0;
  bool sizeGiven = false, heightScaleGiven = false;  // a GeoTIFF map implies them (terrain/geotiff.h)
  std::filesystem::path texture;  // optional colour texture (PPM/PNG); empty: albedo
  glm::vec3 albedo{0.35f, 0.33f, 0.3f};
  double lodRes = 10000.0;   // Röttger's resolution constant `res` (larger: finer)
  double lodMinRes = 9.0;    // minimum resolution (libMini's minres)
  bool procedural = false;   // "procedural": {"seed", "resolution"}: fBm terrain generated by nebel
  uint32_t seed = 1;
  int proceduralResolution = 513;
  bool island = false;       // "procedural.shape": "island" (a volcanic island) or "hills" (the default)
  bool shadows = true;       // the terrain shadows itself from the sun (terrain/sun_horizon.h)
};

// Pcp: the boundary of the layer's prisms (caps and border walls) adds signed depths, then a resolve
// (with haze: as PcpPrisms); PcpPrisms: one pass, each prism's back face intersects the ray with its 5
// planes; PcpMultipass: the seed's scheme in float (every face's signed depth, then a resolve).
enum class FogMethod { Pcp, PcpPrisms, PcpMultipass, Mip, Preintegrated };
constexpr EnumName<FogMethod> kFogMethodNames[] = {
    {FogMethod::Pcp, "pcp"}, {FogMethod::PcpPrisms, "pcp_prisms"},
    {FogMethod::PcpMultipass, "pcp_multipass"}, {FogMethod::Mip, "mip"},
    {FogMethod::Preintegrated, "preintegrated"}};
constexpr auto enumTable(FogMethod) { return std::span(kFogMethodNames); }

// One layer of fog (PCP prisms): thickness value / maxval x thicknessScale metres above its base lifted
// by displaceMetres. The ground fog (FogDesc itself) lies on the terrain and shares its LOD mesh; the
// extra layers in FogDesc::layers have a base of their own (the terrain's height field or another map,
// never drawn as a surface) and their own Röttger LOD (the terrain's `res` x lodResFactor, the fog map's
// roughness merged in).
struct FogLayerDesc {
  std::filesystem::path thicknessMap;
  double thicknessScale = 38.25;
  double displaceMetres = 0.0;
  glm::vec3 emission{0.0075f, 0.0075f, 0.01f};  // radiance per metre
  float absorption = 0.0f;                        // per metre (preintegrated only)
  FogMethod method = FogMethod::Pcp;
  bool procedural = false;  // "procedural": {"seed"}: fog pooled in the base's valleys
  uint32_t seed = 1;
  // Extra layers only ("layers": [...]); the ground fog's base is the terrain mesh itself.
  std::string name;               // for stats and messages; default "layer N"
  bool baseIsTerrain = true;      // "base": "terrain"; else {"height_map", "height_scale"}
  std::filesystem::path baseHeightMap;
  double baseHeightScale = 100.0;  // base elevation = value / maxval x this (metres)
  double lodResFactor = 1.0;       // the layer's LOD resolution = terrain.lodRes x this
};

// Ground fog on the terrain (the FogLayerDesc part; present when thicknessMap or procedural is set)
// plus any extra layers. `enabled` switches all of it.
struct FogDesc : FogLayerDesc {
  bool enabled = false;
  std::vector<FogLayerDesc> layers;
  bool hasGround() const { return enabled && (procedural || !thicknessMap.empty()); }
};

// Haze: aerial perspective on the terrain (and its fog) from Rayleigh scattering in an exponential
// atmosphere: extinction = scattering = density x rayleigh x exp(-(y - seaLevel) / scaleHeight) per
// metre, closed form along each eye-to-surface segment (docs/scene-format.md).
struct HazeDesc {
  bool enabled = false;
  double density = 1.0;                              // multiplies `rayleigh`
  double scaleHeightMetres = 8000.0;
  glm::dvec3 rayleigh{5.802e-6, 13.558e-6, 33.1e-6};  // per metre at sea level (clear air, 680/550/440 nm)
  double seaLevelMetres = 0.0;                       // the height where the coefficients are `rayleigh`
};

// What the volume passes sort and rasterise: one Shirley-Tuchman fan per tet (the seed's method), one
// silhouette per lattice cell whose fragments integrate through the cell's 6 tets, or one silhouette
// per brick of cells whose fragments walk the ray through its cells (src/render/brick_source.h).
enum class VolumePrimitive { Tets, Cells, Bricks };
constexpr EnumName<VolumePrimitive> kVolumePrimitiveNames[] = {
    {VolumePrimitive::Tets, "tets"}, {VolumePrimitive::Cells, "cells"}, {VolumePrimitive::Bricks, "bricks"}};
constexpr auto enumTable(VolumePrimitive) { return std::span(kVolumePrimitiveNames); }

// The pre-integration table's texels: RGBA32F (float) or RGBA16F (half: half the memory and texture
// bandwidth, ~1e-3 relative rounding of radiance and optical depth).
enum class PreintPrecision { Float, Half };
constexpr EnumName<PreintPrecision> kPreintPrecisionNames[] = {
    {PreintPrecision::Float, "float"}, {PreintPrecision::Half, "half"}};
constexpr auto enumTable(PreintPrecision) { return std::span(kPreintPrecisionNames); }

// Where the accurate lighting's random walks run (quality.walk_device; optics/walks.h): a compute pass
// (glsl/walks.comp, render/walk_pass.h) or the CPU's threads in double precision, the very numbers
// `nebel reference` computes (bit-comparable images, reproducible on any GPU).
enum class WalkDevice { Gpu, Cpu };
constexpr EnumName<WalkDevice> kWalkDeviceNames[] = {{WalkDevice::Gpu, "gpu"}, {WalkDevice::Cpu, "cpu"}};
constexpr auto enumTable(WalkDevice) { return std::span(kWalkDeviceNames); }
// The table's l axis (optics/preint.h): log1p (linear below 0.5 / rho_max, logarithmic above; Kraus et
// al. 2004) or linear over [0, lMax].
enum class PreintLAxis { Log1p, Linear };
constexpr EnumName<PreintLAxis> kPreintLAxisNames[] = {
    {PreintLAxis::Log1p, "log1p"}, {PreintLAxis::Linear, "linear"}};
constexpr auto enumTable(PreintLAxis) { return std::span(kPreintLAxisNames); }
// The volume passes' visibility order: the lattice's exact key (glsl/volume_cull.comp, kuhn.h) or the
// eye distance of each tet's centroid (VTK's approximate order).
enum class SortKey { Exact, Centroid };
constexpr EnumName<SortKey> kSortKeyNames[] = {{SortKey::Exact, "exact"}, {SortKey::Centroid, "centroid"}};
constexpr auto enumTable(SortKey) { return std::span(kSortKeyNames); }

struct QualityDesc {
  glm::ivec3 preintTable{128, 128, 64};  // (Sf, Sb, l) resolution of the pre-integration table
  PreintPrecision preintPrecision = PreintPrecision::Float;
  PreintLAxis preintLAxis = PreintLAxis::Log1p;
  SortKey sortKey = SortKey::Exact;
  VolumePrimitive primitive = VolumePrimitive::Bricks;
  // Volumes' level of detail: the screen-space error in pixels the tetrahedral hierarchy may make
  // (src/volume/tet_hierarchy.h); 0 = the full-resolution lattice mesh (GPU-sorted). Above 0 the
  // volume draws the hierarchy's view-dependent cut, one fan per tet, in its BSP order.
  double lodErrorPixels = 0.0;
  // Primitive bricks: cells a brick along each axis, and its level of detail: a brick is drawn at the
  // coarsest level of the field's mip chain whose interpolation error (relative to the volume's largest
  // value) times its cells' projected size is at most this many pixels (0: the full resolution
  // everywhere; src/render/brick_source.h).
  int brickSize = 32;
  double brickLodPixels = 0.0;
  // Primitive bricks: 0 walks every Kuhn piece of every cell (exact); above 0 the ray is sampled every
  // this many cells of the brick's level, the field linear between samples (glsl/volume_raster.glsl
  // marchBrick): fewer pieces, exact where the field is linear along the ray.
  double brickStep = 0.0;
  // Volumes (and preintegrated fog layers) whose boxes intersect where a ray meets both are drawn
  // interleaved, once per depth slice of their overlap, in alternating order (src/render/renderer.cpp
  // overlappingMedia): the slices across it.
  int overlapSlices = 32;
  // The volumes' shadow (optics/volume_shadow.h): each lit volume's sun-space map of optical depth,
  // shadowMap x shadowMap columns and shadowSlices planes along the sun; 0 = no volume casts a shadow.
  int shadowMap = 256;
  int shadowSlices = 32;
  // The sky's occlusion by the volumes (optics/volume_shadow.h SkyShadows): each lit volume's maps of
  // optical depth along the lighting's K sky directions, skyMap x skyMap columns (shadowSlices planes);
  // 0 = the volumes do not occlude the sky (`ambient` reaches the terrain, ground and clouds unoccluded).
  int skyMap = 64;
  // Clouds' multiple scattering (docs/lighting.md): 0 = the octaves (fast); above 0 = this many random
  // walks from every lattice point of a lit cloud, before the first frame (optics/walks.h), on walkDevice.
  int walks = 0;
  WalkDevice walkDevice = WalkDevice::Gpu;
};

struct SceneDesc {
  std::filesystem::path file;  // the scene file ("" for scenes built in code)
  ImageDesc image;
  CameraDesc camera;
  CameraPathDesc cameraPath;  // "camera.path"
  SkyDesc sky;
  GroundDesc ground;
  SunDesc sun;
  glm::vec3 ambient{0.1f};  // sky irradiance on surfaces (radiance units), independent of the sky gradient
  std::vector<VolumeDesc> volumes;
  TerrainDesc terrain;
  FogDesc fog;
  HazeDesc haze;
  QualityDesc quality;
};

// Steps of the scene's time series (the longest series volume; 0: no volume is a series), and the scene
// at step i in [0, steps): each series volume's file formatted with frame = first + min(i, its length - 1).
int seriesSteps(const SceneDesc& scene);
SceneDesc sceneAtStep(const SceneDesc& scene, int step);
// The frame number of step i of the first series volume (for output names).
int seriesFrame(const SceneDesc& scene, int step);
// `pattern` with {frame} formatted (fmt syntax); UserError naming `what` if the pattern is malformed,
// asks for a field wider than 64 characters, or is (or gives a name) longer than 4096 characters.
std::string formatFrame(const std::string& pattern, int frame, const std::string& what);

// The scale factors (singular values, ascending) of an affine map's linear part: how far one metre
// along some direction reaches after the map, at least and at most.
glm::dvec3 scaleFactors(const glm::dmat4& affine);
// The largest scene file read (docs/scene-format.md): JSON scenes are kilobytes.
inline constexpr size_t kMaxSceneFileBytes = size_t(16) << 20;

// Reads and validates a scene file; `overrides` are "key.path=value" strings (value: JSON, or a bare
// string). Throws UserError naming file:line:column or the key and the problem; a file that is not a
// regular file (after links), or is larger than kMaxSceneFileBytes, is refused before parsing.
SceneDesc loadScene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});

// Same, from JSON text (`name` is used in messages; relative paths resolve against `baseDir`).
// `arrays`: the in-memory volumes a volume's "array" key may name (none from a scene file).
SceneDesc parseScene(const std::string& text, const std::string& name, const std::filesystem::path& baseDir,
                     const std::vector<std::string>& overrides = {}, const ArrayVolumes* arrays = nullptr);

}  // namespace nebel
