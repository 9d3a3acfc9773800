#include "dloplan/model/rod.hpp"

#include <cmath>

#include "dloplan/common/error.hpp"
#include "dloplan/model/forces.hpp"

namespace dloplan {

double curvatureBinormal(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const double cross = a.x() * b.y() - a.y() * b.x();
  return 2.0 * cross / (a.norm() * b.norm() + a.dot(b));
}

Rod::Rod(const RodMaterial& material, Eigen::VectorXd rest_lengths, Eigen::VectorXd rest_curvature)
    : material_(material),
      rest_lengths_(std::move(rest_lengths)),
      rest_curvature_(std::move(rest_curvature)) {
  DLOPLAN_ASSERT(rest_lengths_.size() >= 1, "a rod needs at least two masses");
  DLOPLAN_ASSERT(rest_curvature_.size() == rest_lengths_.size() - 1, "one rest curvature per interior node");
  DLOPLAN_ASSERT(rest_lengths_.minCoeff() > 0.0, "rest lengths must be positive");
  node_lengths_.resize(rest_curvature_.size());
  for (Eigen::Index i = 0; i < node_lengths_.size(); ++i) {
    node_lengths_(i) = rest_lengths_(i) + rest_lengths_(i + 1);
  }
}

Rod Rod::restingIn(const RodMaterial& material, const Eigen::Matrix2Xd& shape) {
  const Eigen::Index n = shape.cols();
  DLOPLAN_ASSERT(n >= 2, "a rod needs at least two masses");
  Eigen::VectorXd lengths(n - 1);
  for (Eigen::Index e = 0; e + 1 < n; ++e) lengths(e) = (shape.col(e + 1) - shape.col(e)).norm();
  Eigen::VectorXd curvature(n - 2);
  for (Eigen::Index i = 1; i + 1 < n; ++i) {
    curvature(i - 1) = curvatureBinormal(shape.col(i) - shape.col(i - 1), shape.col(i + 1) - shape.col(i));
  }
  return {material, std::move(lengths), std::move(curvature)};
}

double totalEnergy(const Rod& rod, const RodState& state) {
  const double kinetic = 0.5 * rod.material().mass * state.v.squaredNorm();
  return kinetic + StretchForce().energy(rod, state.x) + BendingForce().energy(rod, state.x);
}

}  // namespace dloplan
