// Piecewise-linear transfer functions of a scalar s: emission e(s) (RGB radiance per metre) and
// absorption rho(s) (extinction per metre). Clamped to the end values outside the knots.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <vector>

namespace nebel {

template <typename T>
struct PiecewiseLinear {
  std::vector<float> knots;  // strictly increasing scalar values
  std::vector<T> values;     // one per knot

  bool empty() const { return knots.empty(); }

  T eval(float s) const {
    if (knots.empty()) return T(0);
    if (s <= knots.front()) return values.front();
    if (s >= knots.back()) return values.back();
    size_t i = size_t(std::upper_bound(knots.begin(), knots.end(), s) - knots.begin());  // knots[i-1] <= s < knots[i]
    float t = (s - knots[i - 1]) / (knots[i] - knots[i - 1]);
    return values[i - 1] + t * (values[i] - values[i - 1]);
  }

  T maxValue() const {
    T m = values.empty() ? T(0) : values.front();
    for (const T& v : values) m = glm::max(m, v);
    return m;
  }
  T minValue() const {
    T m = values.empty() ? T(0) : values.front();
    for (const T& v : values) m = glm::min(m, v);
    return m;
  }
};

using TransferRGB = PiecewiseLinear<glm::vec3>;
using TransferScalar = PiecewiseLinear<float>;

}  // namespace nebel
