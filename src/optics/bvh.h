// A bounding volume hierarchy over axis-aligned boxes in double precision, for the CPU reference's ray
// queries (terrain triangles, fog prisms). Built once by median split: each node's primitives are
// divided at the median of their box centres along the longest axis of those centres' bounds, down to
// leaves of at most kBvhLeafSize. Not the fastest tree (no SAH), but simple, balanced (depth log2 of the
// count) and exact: a query visits every primitive whose box the ray's parameter range touches.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

namespace nebel {

struct BvhBox {
  glm::dvec3 lo{std::numeric_limits<double>::infinity()}, hi{-std::numeric_limits<double>::infinity()};
  void extend(const glm::dvec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  void extend(const BvhBox& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
};

inline constexpr uint32_t kBvhLeafSize = 4;

class Bvh {
 public:
  Bvh() = default;
  // One box per primitive (index = primitive id). Boxes are widened by a relative 1e-9 so that a ray
  // grazing a primitive's extreme point is not lost to the box test's rounding; the primitive's own
  // test decides.
  explicit Bvh(const std::vector<BvhBox>& boxes);

  bool empty() const { return nodes_.empty(); }
  size_t nodeCount() const { return nodes_.size(); }

  // Calls visit(primitive, tMax) for every primitive whose box meets eye + t dir, t in [tMin, tMax]
  // (planar t, any scaling of dir). `visit` may lower tMax (a closest-hit query), which prunes what
  // follows; nearer children are visited first.
  template <typename Visit>
  void query(const glm::dvec3& o, const glm::dvec3& d, double tMin, double tMax, Visit&& visit) const;

 private:
  struct Node {
    BvhBox box;
    uint32_t first = 0;  // leaf: first index into prims_; inner: the right child (the left is this + 1)
    uint32_t count = 0;  // primitives of a leaf; 0: an inner node
  };
  uint32_t build(std::vector<std::pair<glm::dvec3, uint32_t>>& centres, size_t begin, size_t end,
                 const std::vector<BvhBox>& boxes);
  // The ray's parameter range inside the box, intersected with [t0, t1]; false when empty.
  static bool clip(const BvhBox& b, const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& inv, double& t0,
                   double& t1);

  std::vector<Node> nodes_;
  std::vector<uint32_t> prims_;
};

inline bool Bvh::clip(const BvhBox& b, const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& inv, double& t0,
                      double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < b.lo[a] || o[a] > b.hi[a]) return false;
      continue;
    }
    double u = (b.lo[a] - o[a]) * inv[a], w = (b.hi[a] - o[a]) * inv[a];
    if (u > w) std::swap(u, w);
    t0 = std::max(t0, u);
    t1 = std::min(t1, w);
    if (t0 > t1) return false;
  }
  return true;
}

template <typename Visit>
void Bvh::query(const glm::dvec3& o, const glm::dvec3& d, double tMin, double tMax, Visit&& visit) const {
  if (nodes_.empty() || !(tMax >= tMin)) return;
  const glm::dvec3 inv(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
  // (node, entry t): entries are re-checked against tMax when popped, since a hit may have lowered it.
  std::pair<uint32_t, double> stack[128];
  int top = 0;
  double a = tMin, b = tMax;
  if (!clip(nodes_[0].box, o, d, inv, a, b)) return;
  stack[top++] = {0u, a};
  while (top > 0) {
    const auto [n, entry] = stack[--top];
    if (entry > tMax) continue;
    const Node& node = nodes_[n];
    if (node.count > 0) {
      for (uint32_t k = 0; k < node.count; ++k) visit(prims_[node.first + k], tMax);
      continue;
    }
    const uint32_t left = n + 1, right = node.first;
    double la = tMin, lb = tMax, ra = tMin, rb = tMax;
    const bool hitL = clip(nodes_[left].box, o, d, inv, la, lb);
    const bool hitR = clip(nodes_[right].box, o, d, inv, ra, rb);
    // Nearer child on top of the stack.
    if (hitL && hitR) {
      if (la <= ra) {
        stack[top++] = {right, ra};
        stack[top++] = {left, la};
      } else {
        stack[top++] = {left, la};
        stack[top++] = {right, ra};
      }
    } else if (hitL) {
      stack[top++] = {left, la};
    } else if (hitR) {
      stack[top++] = {right, ra};
    }
  }
}

}  // namespace nebel
