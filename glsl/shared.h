// Structs shared by C++ and GLSL (std140 uniform / std430 storage layouts). C++ checks their sizes
// and offsets with static_assert in src/render/gpu_types.h. Vectors are vec4 to keep the layouts trivial.
#ifndef NEBEL_SHARED_H
#define NEBEL_SHARED_H

#ifdef __cplusplus
#include <glm/glm.hpp>
#include <cstdint>
namespace nebel::gpu {
using vec2 = glm::vec2;
using vec3 = glm::vec3;
using vec4 = glm::vec4;
using mat4 = glm::mat4;
using uvec4 = glm::uvec4;
using uint = uint32_t;
using ivec4 = glm::ivec4;
#endif

// The most volumes whose shadow the terrain and the ground receive (optics/volume_shadow.h).
#define NEBEL_MAX_SHADOW_MAPS 8

// Per-frame constants. All positions the GPU sees are camera-relative (world minus eye), so a scene far
// from the origin keeps float precision.
struct FrameUniforms {
  mat4 clipFromView;
  mat4 viewFromWorld;     // rotation only
  mat4 clipFromWorld;     // clipFromView * viewFromWorld, for camera-relative positions
  vec4 eyeWorld;          // xyz: the eye (float; procedural patterns only)
  vec4 cameraRight;       // xyz unit; w = tan(fov_y/2) * aspect
  vec4 cameraUp;          // xyz unit; w = tan(fov_y/2)
  vec4 cameraForward;     // xyz unit; w = near (planar metres)
  vec4 viewport;          // width, height, 1/width, 1/height
  vec4 depthRange;        // near, far (planar metres)
  vec4 background;        // rgb
  vec4 skyZenith;         // rgb; w = 1 when the sky gradient is on
  vec4 skyHorizon;        // rgb
  vec4 sunDirection;      // xyz unit towards the sun; w = 1 when there is a sun
  vec4 sunRadiance;       // rgb = colour x intensity
  vec4 ambient;           // rgb sky irradiance on surfaces
  vec4 ground;            // x = ground height - eye height, y = checker metres (0 = off), z = 1 when enabled
  vec4 hazeEye;           // haze (glsl/haze.glsl): rgb = extinction per metre at the eye, w = 1 / scale height (0 = off)
  vec4 layer;             // x: what the opaque pass writes (render layers, Renderer::renderLayers): NEBEL_LAYER_*
  // The media box (glsl/media_box.glsl): camera-relative bounds of every volume; mediaBoxMin.w = 1 when
  // the fog in front of the media is drawn (fog and volumes in one scene: NEBEL_VOL_FOG_SLICES).
  vec4 mediaBoxMin;
  vec4 mediaBoxMax;
  // The terrain's shadow (src/terrain/sun_horizon.h, glsl/shading.glsl sunPastTerrain): xy the
  // camera-relative x, z of the horizon grid's point (0, 0), zw 1 / its spacing; params: x the grid's
  // size S, z = 1 when on.
  vec4 terrainShadow;
  vec4 terrainShadowParams;
  // The volumes' shadow (src/optics/volume_shadow.h, glsl/shading.glsl volumeShadowDepth): x the maps
  // (0: none), y columns a side (res), z slices a map; rows 3m..3m+2: map m's coordinates
  // (column a, column b, depth t in metres) of a camera-relative point p as dot(row, vec4(p, 1)).
  vec4 volumeShadowParams;
  vec4 volumeShadowRows[3 * NEBEL_MAX_SHADOW_MAPS];
  // The sky's visibility on the surfaces (src/optics/volume_shadow.h SkyVisibilityGrid, glsl/shading.glsl
  // skyVisibility): xy the camera-relative x, z of its grid point (0, 0), zw 1 / its spacing; params:
  // x the grid's size, z = 1 when on.
  vec4 skyVisibility;
  vec4 skyVisibilityParams;
};

// FrameUniforms.layer.x: the frame (0), or one of the opaque pass's render layers.
#define NEBEL_LAYER_FRAME 0
#define NEBEL_LAYER_HAZE_ALPHA 1     // the haze's 1 - T per channel in front of the surface (0: sky, ground)
#define NEBEL_LAYER_HAZE_SCATTER 2   // the haze's in-scattered radiance S (1 - T)
#define NEBEL_LAYER_DISTANCE 3       // R: the distance of the surface from the eye (metres; the sky: NEBEL_NO_SURFACE)
#define NEBEL_LAYER_MEDIA_DEPTH 4    // the volume engine: each piece's radiance replaced by its distance x its opacity
#define NEBEL_NO_SURFACE 1e10

// Vertex of the opaque pass (ground plane now, terrain later): camera-relative position, normal, albedo.
struct OpaqueVertex {
  vec4 position;  // xyz camera-relative metres
  vec4 normal;    // xyz unit
  vec4 albedo;    // rgb; w = 1 to apply the ground checker pattern
};

// Per-volume constants of the volume passes (cull, classify, raster).
struct VolumeUniforms {
  mat4 relFromLattice;  // camera-relative world from lattice coordinates (affine)
  mat4 latticeFromRel;  // its inverse: camera-relative world to lattice coordinates
  vec4 eyeLattice;      // xyz: the eye in lattice coordinates; w: sort_key centroid: key steps per metre
  ivec4 vertexDims;     // xyz: lattice bbox in vertices
  uvec4 counts;         // x: cells, y: max visibility key, z: flags (kVolumeZeroIsEmpty, ...), w: method
  vec4 tableRange;      // pre-integration table: sMin, sMax, lMax, lScale (optics/preint.h)
  ivec4 tableSize;      // nSf, nSb, nL, axis
  vec4 tableLimits;     // x: max |d rho / ds| x one Sf texel's span (extinction change per texel, per metre);
                        // y: optics cloud: rho_max, the extinction the table was pre-integrated for;
                        // z, w: 1 / u and u, the unit of the scalars the fans carry (s / u, interpolated by
                        // the rasteriser; volume_classify.comp): a power of two, 1 up to values of 2^64
  vec4 cloud;           // optics cloud: rgb albedo, a = k (rho(f) = k x f per metre)
  vec4 phase;           // optics cloud: its phase (volume_raster.glsl phase4pi): x g_forward, y g_back,
                        // z the forward lobe's weight, w 0 isotropic, 1 Henyey-Greenstein, 2 two-lobe
};

// A segment whose optical depth changes by more than this between neighbouring Sf (or Sb) texels
// (length x tableLimits.x) is integrated exactly instead: there trilinear filtering would blend a
// transparent and an opaque texel (rho ~1e4 per metre at the default table: 3e-2 max error with
// the table alone, 5e-4 with this fallback; ordinary clouds stay far below the limit).
#define NEBEL_TABLE_MAX_TEXEL_DEPTH 0.1
// Optics cloud: a segment whose optical depth per unit length changes by more than this along it
// (k |f_back - f_front| l) is integrated exactly instead of by the rho_max trick (tests/gpu/test_cloud.cpp
// measures the trick's error against the change).
#define NEBEL_CLOUD_MAX_DEPTH_CHANGE 0.5

// counts.z flags.
#define NEBEL_ZERO_IS_EMPTY 1u  // e(0) = rho(0) = 0: tets whose four values are 0 are skipped
#define NEBEL_CELLS 2u          // primitive "cells": one sorted primitive per lattice cell, not per tet
#define NEBEL_CLOUD 4u          // optics cloud: emission albedo x g x rho(f) from the radiance buffer

// counts.w: what the volume's method asks of the passes before the raster (src/render/volume_raster.h
// VolumeMethodRow).
#define NEBEL_METHOD_UNORDERED 1u       // adds in any order (pcp): no sort keys
#define NEBEL_METHOD_EXACT_SEGMENTS 2u  // every fan carries its tet: the fragment intersects its planes

// Fan vertex mode (high bit of FanVertex.id): the fragment computes the segment exactly from the
// tet's planes (the tet crosses the near plane, or method exact).
#define NEBEL_FAN_EXACT 0x80000000u

// A mesh vertex on the GPU: xyz = world position minus the mesh origin (metres), w = scalar s.
struct VolumeVertex {
  vec4 positionValue;
};

// ---- The volume passes (src/render/volume_*.cpp, glsl/volume_*): one push-descriptor set whose
// binding numbers are the same in every pass (cull, args, classify, raster); each pipeline's layout
// declares all of them and its shader uses some.
// The fog slices (glsl/media_box.glsl) for the volumes where fog and volumes meet: target 0 the fog from
// near to the media box's entry (rgb; each fog layer by its method, NEBEL_FOG_SLICE_FRONT), then, in one
// pass of every layer's prisms (fog_pcp_slices.frag), 1 .. NEBEL_FOG_MID_SLICES the box's depth range in
// that many equal parts (rgb, a = the fog's first depth moment in the part) and the last the parts'
// second moments (one a channel).
#define NEBEL_FOG_MID_SLICES 4
#define NEBEL_FOG_SLICE_TARGETS (NEBEL_FOG_MID_SLICES + 2)
#define NEBEL_VOL_FRAME 0      // uniform FrameUniforms
#define NEBEL_VOL_UNIFORMS 1   // uniform VolumeUniforms
#define NEBEL_VOL_VERTICES 2   // lattice source: VolumeVertex per mesh vertex
#define NEBEL_VOL_PRIMS 3      // the source's primitives, one layout per source (NEBEL_TET_SOURCE):
                               // lattice cells (NEBEL_CELL_STRIDE uints), LOD tets (NEBEL_LOD_STRIDE),
                               // explicit tets (NEBEL_EXPLICIT_STRIDE)
#define NEBEL_VOL_KEYS 4       // lattice source: a sort key per visible primitive
#define NEBEL_VOL_IDS 5        // lattice source: the visible primitives' ids, sorted back to front
#define NEBEL_VOL_COUNT 6      // uint: primitives this frame (written by the cull, or by the host)
#define NEBEL_VOL_FANS 7       // FanVertex (tets) or CellVertex (cells) per primitive of one chunk
#define NEBEL_VOL_DEPTH 8      // sampler2D: the opaque depth (reversed Z)
#define NEBEL_VOL_TRANSFER 9   // the transfer functions (src/optics/gpu_layout.h)
#define NEBEL_VOL_RADIANCE 10  // optics cloud: vec4 per vertex (rgb g, a = sun transmittance)
#define NEBEL_VOL_TABLE 11     // sampler3D: the pre-integration table (method preintegrated)
#define NEBEL_VOL_ARGS 12      // VolumeIndirectArgs
#define NEBEL_VOL_GRID 13      // sampler3D: bricks source, the lattice's values and their coarser levels
                               // stacked along z (src/render/brick_source.h)
#define NEBEL_VOL_RADIANCE_GRID 14  // sampler3D: bricks of a lit cloud, g at every lattice point (a copy
                                    // of the radiance buffer; a texel fetch costs lavapipe less than a load)
// NEBEL_VOL_FOG_SLICES + k, k < NEBEL_FOG_SLICE_TARGETS: sampler2D, the fog slices' targets (media_box.glsl)
#define NEBEL_VOL_FOG_SLICES 15
#define NEBEL_VOL_BINDINGS (NEBEL_VOL_FOG_SLICES + NEBEL_FOG_SLICE_TARGETS)

// Where a volume's primitives come from (NEBEL_TET_SOURCE of the classify and raster shaders).
#define NEBEL_SOURCE_LATTICE 0   // the lattice mesh: culled, keyed and sorted on the GPU every frame
#define NEBEL_SOURCE_LOD 1       // the hierarchy's cut, selected on the CPU, in its BSP order
#define NEBEL_SOURCE_EXPLICIT 2  // tets the caller lists each frame in drawing order (preintegrated fog)
#define NEBEL_SOURCE_BRICKS 3    // bricks of lattice cells, chosen and ordered on the CPU (primitive bricks)

#define NEBEL_CELL_STRIDE 9u      // lattice: 8 corner vertex indices, then x | y << 11 | z << 22
#define NEBEL_LOD_STRIDE 8u       // LOD: 4 packed lattice points, then their 4 values as float bits
#define NEBEL_EXPLICIT_STRIDE 20u // explicit: 4 vec4 (camera-relative xyz, w = s), then 4 unique vertex keys
#define NEBEL_BRICK_STRIDE 4u     // bricks: its cells [lo, hi) at its level (packed like cells), the level,
                                  // the level's first z in the grid image
#define NEBEL_VOLUME_LOCAL_SIZE 64  // local_size_x of the cull, args and classify passes
#define NEBEL_MAX_CHUNKS 64       // a frame's primitives are classified and drawn in at most this many chunks

// Classify output, primitive "tets": 5 fan vertices a tet (a thick vertex and 4 silhouette slots).
struct FanVertex {
  vec4 clip;
  vec3 attr;  // Sf, Sb w_front / w_back, w_front / w_back (w = planar depth of entry and exit)
  uint id;    // tet id | NEBEL_FAN_EXACT
};
// Classify output, primitive "cells": 8 silhouette slots a cell.
struct CellVertex {
  vec4 clip;
  vec4 valuesLo;   // the cell's corner values 0..3 (flat: the fragment needs no buffer reads)
  vec4 valuesHi;   // corners 4..7
  uint cellCoord;  // packed lattice coordinate of corner 0
  uint cellIndex;  // index into the cells buffer (optics cloud: the fragment fetches the corners' g)
  uint pad1, pad2;
};

// Classify output, primitive "bricks": 8 silhouette slots a brick.
struct BrickVertex {
  vec4 clip;
  uvec4 brick;  // the brick's record (NEBEL_BRICK_STRIDE): lo, hi, level, z offset
};

// The args pass's output: per chunk a classify dispatch and an indexed draw of its fans.
struct VolumeDispatchArgs {
  uint x, y, z, pad;
};
struct VolumeDrawArgs {  // VkDrawIndexedIndirectCommand, padded to 32 bytes
  uint indexCount, instanceCount, firstIndex;
  int vertexOffset;
  uint firstInstance, pad0, pad1, pad2;
};
struct VolumeIndirectArgs {
  VolumeDispatchArgs dispatches[NEBEL_MAX_CHUNKS];
  VolumeDrawArgs draws[NEBEL_MAX_CHUNKS];
};

// Push constants of the args and classify passes.
struct VolumeArgsPush {
  uint chunkTets;  // primitives a chunk
  uint chunkCount;
  uint indicesPerPrimitive;  // 12 (a tet's fan) or 18 (a cell's)
};
struct VolumeClassifyPush {
  uint chunkFirst;  // the chunk's first primitive in drawing order
  uint chunkTets;
};
// The raster pass's push block: the planar depth range [x, y] its segments are clipped to. The whole
// ray (0, NEBEL_NO_CLIP) but where volumes overlap: there each is drawn once per depth slice of the
// overlap (src/render/renderer.cpp volumePasses), so that they interleave.
struct VolumeRasterPush {
  vec2 depthClip;
};
#define NEBEL_NO_CLIP 1e30

// ---- The fog passes (src/render/terrain_renderer.cpp, glsl/fog*): bindings, the prisms' records, push blocks.
#define NEBEL_FOG_FRAME 0         // uniform FrameUniforms
#define NEBEL_FOG_DEPTH 1         // sampler2D: the opaque depth (the resolve: the signed-depth target)
#define NEBEL_FOG_PRISMS 2        // method pcp_prisms: FogPrism per prism
#define NEBEL_PRISM_VERTICES 24u  // a prism's vertices: 8 triangles (bottom, top, 2 per wall) x 3
// A prism's bounding planes (src/terrain/fog_prisms.h): bottom, top, then the walls over the triangle's
// edges (0 1), (1 2), (2 0); each (n, -n.p) with unit n outward, inside where dot(n, x) + w <= 0.
struct FogPrism {
  vec4 planes[5];
};
struct FogPush {
  vec4 emission;  // rgb radiance per metre
};
// The depth range a fog pass draws: the fog shaders' specialization constant 0.
#define NEBEL_FOG_SLICE_ALL 0    // [near, the opaque surface]: the frame's fog
#define NEBEL_FOG_SLICE_FRONT 1  // [near, where the ray enters the media box]: the fog slices' first

// ---- nebel view's present pass (src/viewer/present_pass.cpp, glsl/present.frag).
struct PresentPush {
  vec2 targetSize;  // the renderer's target, pixels
  vec2 outputSize;  // the swapchain image, pixels
  float scale;      // 2^exposure_ev, computed on the CPU as tonemap.cpp does (std::exp2)
  uint tonemap;     // 0 none, 1 aces, 2 reinhard (nebel::Tonemap order)
  uint encodeSrgb;  // 1: UNORM swapchain, encode here
};

// ---- The radix sort (src/render/radix_sort.*, glsl/radix_*.comp).
#define RS_WG 256u     // invocations a workgroup
#define RS_ITEMS 32u   // keys an invocation
#define RS_RADIX 16u   // 4-bit digits
// Its info buffer (written by radix_args.comp), in uints.
#define RS_INFO_COUNT 0
#define RS_INFO_BLOCKS 1
#define RS_INFO_GRID_X 2
#define RS_INFO_BLOCK_DISPATCH 4  // VkDispatchIndirectCommand: blocks as (x, y, 1)
#define RS_INFO_SCAN_DISPATCH 8   // (1, 1, 1), or (0, 1, 1) when count == 0
#define RS_INFO_UINTS 16
struct RadixArgsPush {
  uint countIndex;  // the count's index in its buffer (uints)
  uint maxCount;
};
struct RadixDigitPush {
  uint shift;  // the digit's lowest bit
  uint bits;   // its width (<= 4)
};

#ifdef __cplusplus
}  // namespace nebel::gpu
#endif
#endif
