#include "dloplan/model/stability.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "dloplan/model/forces.hpp"

namespace dloplan {

namespace {
constexpr int kExactLimit = 400;  // masses; a 800×800 symmetric eigen-solve takes ~0.1 s
}

StabilityEstimate estimateStability(const Rod& rod, const Eigen::Matrix2Xd& shape) {
  const int n = rod.numMasses();
  RodState state(n);
  state.x = shape;
  ForceJacobians jacobians(n);
  Eigen::Matrix2Xd force(2, n);
  force.setZero();
  // Stiffness K = −∂F/∂x from the elastic terms; damping C = −∂F/∂v at rest from friction and
  // the internal damping (both symmetric positive semidefinite there).
  StretchForce().addForce(rod, state, force, &jacobians);
  BendingForce().addForce(rod, state, force, &jacobians);
  FrictionForce().addForce(rod, state, force, &jacobians);
  BendingDampingForce().addForce(rod, state, force, &jacobians);
  StretchDampingForce().addForce(rod, state, force, &jacobians);
  StabilityEstimate estimate;
  const auto largestEigenvalue = [&](const BlockBandMatrix<2>& negated) {
    if (n <= kExactLimit) {
      const Eigen::MatrixXd matrix = -negated.toDense();
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(matrix, Eigen::EigenvaluesOnly);
      return solver.eigenvalues().maxCoeff();
    }
    // Gershgorin: the largest absolute row sum, straight from the band (O(N)).
    double bound = 0.0;
    for (int i = 0; i < n; ++i) {
      Eigen::Vector2d row_sums = Eigen::Vector2d::Zero();
      for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
        row_sums += negated(i, j).cwiseAbs().rowwise().sum();
      }
      bound = std::max(bound, row_sums.maxCoeff());
    }
    return bound;
  };
  estimate.exact = n <= kExactLimit;
  const RodMaterial& m = rod.material();
  const double omega2 = std::max(largestEigenvalue(jacobians.dx), 0.0) / m.mass;
  estimate.omega_max = std::sqrt(omega2);
  estimate.damping = std::max(largestEigenvalue(jacobians.dv), 0.0) / m.mass;
  const double c = estimate.damping;
  // (−c + sqrt(c² + 4ω²)) / ω², rationalized so that it neither cancels nor overflows.
  estimate.max_dt = omega2 > 0.0 ? 4.0 / (c + std::hypot(c, 2.0 * estimate.omega_max))
                                 : (c > 0.0 ? 2.0 / c : std::numeric_limits<double>::infinity());
  return estimate;
}

}  // namespace dloplan
