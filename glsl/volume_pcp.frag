#version 460
// Volume fragments, method pcp (see volume_raster.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#define NEBEL_RASTER 2
#include "volume_raster.glsl"
