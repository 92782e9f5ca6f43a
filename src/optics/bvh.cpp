// Median-split BVH (see bvh.h).
#include "optics/bvh.h"

#include "core/error.h"

#include <cmath>

namespace nebel {

Bvh::Bvh(const std::vector<BvhBox>& boxes) {
  if (boxes.empty()) return;
  NEBEL_CHECK(boxes.size() < (size_t(1) << 31), "BVH of {} primitives", boxes.size());
  std::vector<std::pair<glm::dvec3, uint32_t>> centres(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) centres[i] = {0.5 * (boxes[i].lo + boxes[i].hi), uint32_t(i)};
  nodes_.reserve(2 * (boxes.size() / kBvhLeafSize + 1));
  prims_.reserve(boxes.size());
  build(centres, 0, centres.size(), boxes);
}

uint32_t Bvh::build(std::vector<std::pair<glm::dvec3, uint32_t>>& centres, size_t begin, size_t end,
                    const std::vector<BvhBox>& boxes) {
  const uint32_t n = uint32_t(nodes_.size());
  nodes_.emplace_back();
  BvhBox box, centreBox;
  for (size_t i = begin; i < end; ++i) {
    const BvhBox& b = boxes[centres[i].second];
    // Widened so that the box tests' rounding (relative ~1e-16 of the coordinates) cannot drop a
    // primitive that the ray touches.
    const double pad = 1e-9 * (1.0 + std::max(glm::length(b.lo), glm::length(b.hi)));
    box.extend(b.lo - pad);
    box.extend(b.hi + pad);
    centreBox.extend(centres[i].first);
  }
  nodes_[n].box = box;
  if (end - begin <= kBvhLeafSize) {
    nodes_[n].first = uint32_t(prims_.size());
    nodes_[n].count = uint32_t(end - begin);
    for (size_t i = begin; i < end; ++i) prims_.push_back(centres[i].second);
    return n;
  }
  const glm::dvec3 ext = centreBox.hi - centreBox.lo;
  const int axis = ext.x >= ext.y && ext.x >= ext.z ? 0 : (ext.y >= ext.z ? 1 : 2);
  const size_t mid = begin + (end - begin) / 2;
  std::nth_element(centres.begin() + std::ptrdiff_t(begin), centres.begin() + std::ptrdiff_t(mid),
                   centres.begin() + std::ptrdiff_t(end), [axis](const auto& p, const auto& q) {
                     return p.first[axis] < q.first[axis] || (p.first[axis] == q.first[axis] && p.second < q.second);
                   });
  build(centres, begin, mid, boxes);  // the left child is n + 1
  const uint32_t right = build(centres, mid, end, boxes);
  nodes_[n].first = right;
  nodes_[n].count = 0;
  return n;
}

}  // namespace nebel
