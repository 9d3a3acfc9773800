#pragma once

// Internal: the plane geometry that the limits' terms, the arm assignment and the after-plan check
// share (src/problem/limit_*.cpp).

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace dloplan::detail {

inline Eigen::Vector2d perpendicular(const Eigen::Vector2d& v) {
  return {-v.y(), v.x()};
}

// Outward unit normal of polygon edge i (counter-clockwise) and the signed distance of p to
// its line (> 0 outside).
inline double edgeDistance(const std::vector<Eigen::Vector2d>& polygon, std::size_t i,
                           const Eigen::Vector2d& p, Eigen::Vector2d* normal) {
  const Eigen::Vector2d& a = polygon[i];
  const Eigen::Vector2d& b = polygon[(i + 1) % polygon.size()];
  const Eigen::Vector2d n = -perpendicular(b - a).normalized();  // right of a→b
  if (normal != nullptr) *normal = n;
  return n.dot(p - a);
}

// max_i of the edges' signed distances: <= 0 inside, and its edge's normal.
inline double polygonExcess(const std::vector<Eigen::Vector2d>& polygon, const Eigen::Vector2d& p,
                            Eigen::Vector2d* normal) {
  double best = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < polygon.size(); ++i) {
    Eigen::Vector2d n;
    const double d = edgeDistance(polygon, i, p, &n);
    if (d > best) {
      best = d;
      if (normal != nullptr) *normal = n;
    }
  }
  return best;
}

// The sector's middle direction and half width.
struct SectorShape {
  double middle = 0.0;
  double half = 0.0;
};
inline SectorShape sectorShape(const std::array<double, 2>& sector) {
  double width = std::remainder(sector[1] - sector[0], 2.0 * M_PI);
  if (width <= 0.0) width += 2.0 * M_PI;
  return {sector[0] + 0.5 * width, 0.5 * width};
}

// Whether segments a0–a1 and b0–b1 cross (proper intersection).
inline bool segmentsCross(const Eigen::Vector2d& a0, const Eigen::Vector2d& a1, const Eigen::Vector2d& b0,
                          const Eigen::Vector2d& b1) {
  const auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const double d1 = cross(a1 - a0, b0 - a0);
  const double d2 = cross(a1 - a0, b1 - a0);
  const double d3 = cross(b1 - b0, a0 - b0);
  const double d4 = cross(b1 - b0, a1 - b0);
  return d1 * d2 < 0.0 && d3 * d4 < 0.0;
}

}  // namespace dloplan::detail
