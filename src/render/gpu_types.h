// The C++ side of glsl/shared.h, with its std140/std430 layouts checked at compile time.
#pragma once

#include "glsl/shared.h"
#include "optics/volume_shadow.h"

#include <cstddef>

namespace nebel::gpu {

static_assert(nebel::kMaxVolumeShadowMaps == NEBEL_MAX_SHADOW_MAPS);
static_assert(sizeof(FrameUniforms) == 3 * 64 + 22 * 16 + 3 * NEBEL_MAX_SHADOW_MAPS * 16, "FrameUniforms layout must match glsl/shared.h");
static_assert(offsetof(FrameUniforms, skyVisibility) == 3 * 64 + 20 * 16 + 3 * NEBEL_MAX_SHADOW_MAPS * 16);
static_assert(offsetof(FrameUniforms, hazeEye) == 192 + 13 * 16);
static_assert(offsetof(FrameUniforms, clipFromWorld) == 128);
static_assert(offsetof(FrameUniforms, eyeWorld) == 192);
static_assert(offsetof(FrameUniforms, ground) == 192 + 12 * 16);
static_assert(sizeof(OpaqueVertex) == 48);
static_assert(sizeof(VolumeUniforms) == 2 * 64 + 8 * 16, "VolumeUniforms layout must match glsl/shared.h");
static_assert(offsetof(VolumeUniforms, eyeLattice) == 128);
// std430: a vec3 followed by a uint packs into 16 bytes; arrays of these structs have no padding.
static_assert(sizeof(FanVertex) == 32 && offsetof(FanVertex, id) == 28, "FanVertex layout must match glsl/shared.h");
static_assert(sizeof(CellVertex) == 64 && offsetof(CellVertex, cellCoord) == 48 && offsetof(CellVertex, cellIndex) == 52);
static_assert(sizeof(BrickVertex) == 32 && offsetof(BrickVertex, brick) == 16);
static_assert(sizeof(VolumeDispatchArgs) == 16 && sizeof(VolumeDrawArgs) == 32);
static_assert(offsetof(VolumeIndirectArgs, draws) == NEBEL_MAX_CHUNKS * 16);
static_assert(sizeof(VolumeArgsPush) == 12 && sizeof(VolumeClassifyPush) == 8 && sizeof(VolumeRasterPush) == 8);
static_assert(sizeof(RadixArgsPush) == 8 && sizeof(RadixDigitPush) == 8);
static_assert(sizeof(FogPrism) == 80 && sizeof(FogPush) == 16);
static_assert(sizeof(PresentPush) == 28 && offsetof(PresentPush, scale) == 16 && offsetof(PresentPush, encodeSrgb) == 24);

}  // namespace nebel::gpu
