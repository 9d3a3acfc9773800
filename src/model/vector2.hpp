#pragma once

#include <Eigen/Core>

namespace dloplan {

// v rotated by +90° (J v, J the rotation by a quarter turn).
inline Eigen::Vector2d perp(const Eigen::Vector2d& v) {
  return {-v.y(), v.x()};
}

}  // namespace dloplan
