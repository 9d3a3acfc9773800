#pragma once

#include <Eigen/Core>

namespace dloplan {

// Planar polylines (2×M, column = point): what a camera gives and what a rod's shape is.

[[nodiscard]] double arcLength(const Eigen::Matrix2Xd& polyline);

// `count` points evenly spaced by arc length along the polyline, its ends included.
[[nodiscard]] Eigen::Matrix2Xd resampleByArcLength(const Eigen::Matrix2Xd& polyline, int count);

// Absolute direction of each edge (atan2), M − 1 values.
[[nodiscard]] Eigen::VectorXd edgeAngles(const Eigen::Matrix2Xd& polyline);

// The polyline that starts at `start` and whose edge e has direction angles(e) and length
// lengths(e).
[[nodiscard]] Eigen::Matrix2Xd polylineFromAngles(const Eigen::Vector2d& start, const Eigen::VectorXd& angles,
                                                  const Eigen::VectorXd& lengths);

}  // namespace dloplan
