#pragma once

#include <Eigen/Core>

namespace dloplan {

// Planar polylines (2×M, column = point): what a camera gives and what a rod's shape is.

[[nodiscard]] double arcLength(const Eigen::Matrix2Xd& polyline);

// `count` points evenly spaced by arc length along the polyline, its ends included.
[[nodiscard]] Eigen::Matrix2Xd resampleByArcLength(const Eigen::Matrix2Xd& polyline, int count);

// The polyline as `count` points: itself when it has that many (they are taken to be the rope's
// masses, e.g. from a tracker), else resampled by arc length.
[[nodiscard]] Eigen::Matrix2Xd asPoints(const Eigen::Matrix2Xd& polyline, int count);

// Absolute direction of each edge (atan2), M − 1 values.
[[nodiscard]] Eigen::VectorXd edgeAngles(const Eigen::Matrix2Xd& polyline);

// The polyline that starts at `start` and whose edge e has direction angles(e) and length
// lengths(e).
[[nodiscard]] Eigen::Matrix2Xd polylineFromAngles(const Eigen::Vector2d& start, const Eigen::VectorXd& angles,
                                                  const Eigen::VectorXd& lengths);

// The rigid motion (rotation R, translation t) that moves `points` closest to `onto` in the
// least-squares sense, Σ_i |R p_i + t − q_i|², point i onto point i (2D Procrustes without
// scaling or reflection).
struct RigidMotion {
  Eigen::Matrix2d rotation = Eigen::Matrix2d::Identity();
  Eigen::Vector2d translation = Eigen::Vector2d::Zero();
  [[nodiscard]] Eigen::Matrix2Xd apply(const Eigen::Matrix2Xd& points) const {
    return (rotation * points).colwise() + translation;
  }
};
[[nodiscard]] RigidMotion bestRigidFit(const Eigen::Matrix2Xd& points, const Eigen::Matrix2Xd& onto);

}  // namespace dloplan
