#version 460
// Volume fragments, method pcp, one fragment per lattice cell (see volume_raster.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#define NEBEL_RASTER 2
#define NEBEL_PRIMITIVE 1
#include "volume_raster.glsl"
