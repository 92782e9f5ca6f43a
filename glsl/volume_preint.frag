#version 460
// Volume fragments, method preint (see volume_raster.glsl).
#extension GL_GOOGLE_include_directive : require
#include "shared.h"
#define NEBEL_RASTER 0
#include "volume_raster.glsl"
