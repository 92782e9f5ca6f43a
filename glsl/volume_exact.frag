#version 460
// Volume fragments, method exact (see volume_raster.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#define NEBEL_RASTER 1
#include "volume_raster.glsl"
