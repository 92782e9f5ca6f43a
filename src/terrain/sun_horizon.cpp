#include "terrain/sun_horizon.h"

#include <algorithm>
#include <cmath>

namespace nebel {

glm::dvec2 SunHorizon::at(double x, double z) const {
  const glm::dvec2 none(kSunHorizonNone, 0.0);
  if (texels.empty()) return none;
  const double gi = (x - origin.x) / spacing.x, gj = (z - origin.y) / spacing.y;
  const double last = double(size - 1);
  if (!(gi >= 0.0 && gi <= last && gj >= 0.0 && gj <= last)) return none;
  const int i = std::min(int(gi), size - 2), j = std::min(int(gj), size - 2);
  const double fi = gi - i, fj = gj - j;
  auto h = [&](int a, int b) { return glm::dvec2(texels[size_t(b) * size_t(size) + size_t(a)]); };
  return (1 - fj) * ((1 - fi) * h(i, j) + fi * h(i + 1, j)) + fj * ((1 - fi) * h(i, j + 1) + fi * h(i + 1, j + 1));
}

SunHorizon sunHorizon(const TerrainLod& lod, const glm::dvec3& toSun) {
  SunHorizon out;
  const glm::dvec2 u(toSun.x, toSun.z);
  const double horizontal = glm::length(u);
  const int S = lod.gridSize();
  if (S < 2 || horizontal < 1e-9 * std::abs(toSun.y)) return out;  // overhead: no terrain shadows
  out.size = S;
  out.origin = lod.gridOrigin();
  out.spacing = lod.gridSpacing();
  const std::vector<float>& y = lod.gridHeights();
  const size_t n = size_t(S) * size_t(S);
  out.texels.resize(n);
  for (size_t k = 0; k < n; ++k) out.texels[k] = glm::vec2(toSun.y > 0.0 ? kSunHorizonNone : 1e9f, y[k]);
  if (!(toSun.y > 0.0)) return out;  // the sun at or below the horizon: nothing is lit by it
  const double tanE = toSun.y / horizontal;
  // Grid units per metre of horizontal travel towards the sun, and the sweep's axis: the one the sun's
  // direction moves along fastest, one column (or row) a step.
  const glm::dvec2 g = u / horizontal / out.spacing;
  const bool alongX = std::abs(g.x) >= std::abs(g.y);
  const double main = alongX ? g.x : g.y, cross = alongX ? g.y : g.x;
  const int step = main > 0.0 ? 1 : -1;        // towards the sun, in the main axis's index
  const double shift = cross / std::abs(main);  // the cross axis's move over one step
  const double drop = tanE / std::abs(main);    // the sun ray's rise over one step, metres
  auto index = [&](int a, int c) {  // a: main axis, c: cross axis
    return alongX ? size_t(c) * size_t(S) + size_t(a) : size_t(a) * size_t(S) + size_t(c);
  };
  // What a point of the line one step towards the sun blocks: the terrain there or its own horizon.
  auto blocks = [&](int a, int c) { return std::max(double(y[index(a, c)]), double(out.texels[index(a, c)].x)); };
  const int first = step > 0 ? S - 1 : 0;  // the line nearest the sun: nothing beyond it
  for (int a = first - step; a >= 0 && a < S; a -= step) {
    const int prev = a + step;
    for (int c = 0; c < S; ++c) {
      const double pc = c + shift;
      if (pc < 0.0 || pc > double(S - 1)) continue;  // the ray leaves the grid: nothing further blocks it
      const int c0 = std::min(int(std::floor(pc)), S - 2);
      const double f = pc - c0;
      const double b = (1.0 - f) * blocks(prev, c0) + f * blocks(prev, c0 + 1);
      out.texels[index(a, c)].x = float(std::max(b - drop, double(kSunHorizonNone)));
    }
  }
  return out;
}

}  // namespace nebel
