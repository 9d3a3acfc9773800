#include "dloplan/model/polyline.hpp"

#include <algorithm>
#include <cmath>

#include "dloplan/common/error.hpp"

namespace dloplan {

double arcLength(const Eigen::Matrix2Xd& polyline) {
  double length = 0.0;
  for (Eigen::Index i = 1; i < polyline.cols(); ++i) {
    length += (polyline.col(i) - polyline.col(i - 1)).norm();
  }
  return length;
}

Eigen::Matrix2Xd resampleByArcLength(const Eigen::Matrix2Xd& polyline, int count) {
  DLOPLAN_ASSERT(polyline.cols() >= 2 && count >= 2, "resampling needs two points or more");
  const double total = arcLength(polyline);
  DLOPLAN_ASSERT(total > 0.0, "resampling a polyline of zero length");
  Eigen::Matrix2Xd out(2, count);
  out.col(0) = polyline.col(0);
  out.col(count - 1) = polyline.col(polyline.cols() - 1);
  Eigen::Index segment = 1;
  double walked = 0.0;  // arc length at the start of `segment`
  for (int k = 1; k + 1 < count; ++k) {
    const double target = total * k / (count - 1);
    double seg_length = (polyline.col(segment) - polyline.col(segment - 1)).norm();
    while (walked + seg_length < target && segment + 1 < polyline.cols()) {
      walked += seg_length;
      ++segment;
      seg_length = (polyline.col(segment) - polyline.col(segment - 1)).norm();
    }
    const double t = seg_length > 0.0 ? std::clamp((target - walked) / seg_length, 0.0, 1.0) : 0.0;
    out.col(k) = (1.0 - t) * polyline.col(segment - 1) + t * polyline.col(segment);
  }
  return out;
}

Eigen::Matrix2Xd asPoints(const Eigen::Matrix2Xd& polyline, int count) {
  return polyline.cols() == count ? polyline : resampleByArcLength(polyline, count);
}

Eigen::VectorXd edgeAngles(const Eigen::Matrix2Xd& polyline) {
  Eigen::VectorXd angles(polyline.cols() - 1);
  for (Eigen::Index e = 0; e + 1 < polyline.cols(); ++e) {
    const Eigen::Vector2d d = polyline.col(e + 1) - polyline.col(e);
    angles(e) = std::atan2(d.y(), d.x());
  }
  return angles;
}

Eigen::Matrix2Xd polylineFromAngles(const Eigen::Vector2d& start, const Eigen::VectorXd& angles,
                                    const Eigen::VectorXd& lengths) {
  DLOPLAN_ASSERT(angles.size() == lengths.size(), "one length per edge angle");
  Eigen::Matrix2Xd out(2, angles.size() + 1);
  out.col(0) = start;
  for (Eigen::Index e = 0; e < angles.size(); ++e) {
    out.col(e + 1) = out.col(e) + lengths(e) * Eigen::Vector2d(std::cos(angles(e)), std::sin(angles(e)));
  }
  return out;
}

RigidMotion bestRigidFit(const Eigen::Matrix2Xd& points, const Eigen::Matrix2Xd& onto) {
  DLOPLAN_ASSERT(points.cols() == onto.cols() && points.cols() >= 1,
                 "a rigid fit pairs point i with point i");
  const Eigen::Vector2d from_centre = points.rowwise().mean();
  const Eigen::Vector2d onto_centre = onto.rowwise().mean();
  // In 2D the optimal angle maximizes Σ (p' · q') cos + (p' × q') sin over the centred pairs.
  double dot = 0.0;
  double cross = 0.0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector2d p = points.col(i) - from_centre;
    const Eigen::Vector2d q = onto.col(i) - onto_centre;
    dot += p.dot(q);
    cross += p.x() * q.y() - p.y() * q.x();
  }
  const double angle = std::atan2(cross, dot);
  RigidMotion motion;
  motion.rotation << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
  motion.translation = onto_centre - motion.rotation * from_centre;
  return motion;
}

}  // namespace dloplan
