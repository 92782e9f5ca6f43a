#version 460
// Volume fragments, method preint, one fragment per lattice cell (see volume_raster.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#define NEBEL_RASTER 0
#define NEBEL_PRIMITIVE 1
#include "volume_raster.glsl"
