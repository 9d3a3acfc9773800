#pragma once

// Internal: the task's limits as outlines in world coordinates (m), for the pictures and the
// animation page alike.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "dloplan/problem/limits.hpp"

namespace dloplan::render_detail {

// The closed loops that bound an arm's reach (fill them with the even-odd rule): without a
// sector, the outer circle and, when min_reach > 0, the inner one; with a sector, one loop
// along the outer arc counter-clockwise and back along the inner arc (to the base itself when
// min_reach is 0). Arcs are polylines of at most 2° per segment.
inline std::vector<std::vector<Eigen::Vector2d>> reachOutline(const Arm& arm) {
  const auto arc = [&](double radius, double from, double to, std::vector<Eigen::Vector2d>& out) {
    const int segments = std::max(2, static_cast<int>(std::ceil(std::abs(to - from) / (M_PI / 90.0))));
    for (int i = 0; i <= segments; ++i) {
      const double a = from + (to - from) * i / segments;
      out.push_back(arm.base + radius * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
  };
  std::vector<std::vector<Eigen::Vector2d>> loops;
  if (!arm.sector) {
    loops.emplace_back();
    arc(arm.max_reach, 0.0, 2.0 * M_PI, loops.back());
    if (arm.min_reach > 0.0) {
      loops.emplace_back();
      arc(arm.min_reach, 0.0, 2.0 * M_PI, loops.back());
    }
    return loops;
  }
  double from = (*arm.sector)[0];
  double to = (*arm.sector)[1];
  while (to <= from) to += 2.0 * M_PI;  // counter-clockwise from `from`
  loops.emplace_back();
  arc(arm.max_reach, from, to, loops.back());
  if (arm.min_reach > 0.0) {
    arc(arm.min_reach, to, from, loops.back());
  } else {
    loops.back().push_back(arm.base);
  }
  return loops;
}

}  // namespace dloplan::render_detail
