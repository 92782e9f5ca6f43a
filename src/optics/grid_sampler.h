// A float trilinear sampler of a DensityGrid (lighting.h) for the inner loops of the CPU lighting: the
// lighting's marches (lighting.cpp) and random walks (walks.cpp). Internal to src/optics.
#pragma once

#include "optics/lighting.h"

#include <algorithm>
#include <cstddef>

namespace nebel {

// Trilinear sample at a point already clipped to [0, dims - 1] (float, the GPU's precision class).
struct FastSampler {
  const float* v;
  size_t sy, sz;
  int mx, my, mz;  // dims - 2 (the last cell's corner 0), at least 0
  int ox, oy, oz;  // offset to the +1 neighbour: 0 on a 1-wide axis
  explicit FastSampler(const DensityGrid& g)
      : v(g.values.data()),
        sy(size_t(g.dims.x)),
        sz(size_t(g.dims.x) * size_t(g.dims.y)),
        mx(std::max(g.dims.x - 2, 0)),
        my(std::max(g.dims.y - 2, 0)),
        mz(std::max(g.dims.z - 2, 0)),
        ox(g.dims.x > 1 ? 1 : 0),
        oy(g.dims.y > 1 ? 1 : 0),
        oz(g.dims.z > 1 ? 1 : 0) {}
  float operator()(float x, float y, float z) const {
    x = std::max(x, 0.0f);
    y = std::max(y, 0.0f);
    z = std::max(z, 0.0f);
    const int ix = std::min(int(x), mx), iy = std::min(int(y), my), iz = std::min(int(z), mz);
    const float fx = std::min(x - float(ix), 1.0f) * float(ox), fy = std::min(y - float(iy), 1.0f) * float(oy),
                fz = std::min(z - float(iz), 1.0f) * float(oz);
    const float* c = v + size_t(ix) + sy * size_t(iy) + sz * size_t(iz);
    const size_t dy = sy * size_t(oy), dz = sz * size_t(oz);
    const float c00 = c[0] + fx * (c[ox] - c[0]);
    const float c10 = c[dy] + fx * (c[dy + ox] - c[dy]);
    const float c01 = c[dz] + fx * (c[dz + ox] - c[dz]);
    const float c11 = c[dy + dz] + fx * (c[dy + dz + ox] - c[dy + dz]);
    const float c0 = c00 + fy * (c10 - c00), c1 = c01 + fy * (c11 - c01);
    return c0 + fz * (c1 - c0);
  }
};

}  // namespace nebel
