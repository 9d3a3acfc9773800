#include "dloplan/model/stability.hpp"

#include <Eigen/Eigenvalues>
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
  StretchForce().addForce(rod, state, force, &jacobians);
  BendingForce().addForce(rod, state, force, &jacobians);
  const Eigen::MatrixXd stiffness = -jacobians.dx.toDense();

  StabilityEstimate estimate;
  double lambda_max = 0.0;
  if (n <= kExactLimit) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(stiffness, Eigen::EigenvaluesOnly);
    lambda_max = solver.eigenvalues().maxCoeff();
  } else {
    lambda_max = stiffness.cwiseAbs().rowwise().sum().maxCoeff();
    estimate.exact = false;
  }
  const RodMaterial& m = rod.material();
  const double omega2 = std::max(lambda_max, 0.0) / m.mass;
  estimate.omega_max = std::sqrt(omega2);
  estimate.damping = m.friction / (m.mass * m.friction_smoothing);
  const double c = estimate.damping;
  estimate.max_dt = omega2 > 0.0 ? (-c + std::sqrt(c * c + 4.0 * omega2)) / omega2
                                 : (c > 0.0 ? 2.0 / c : std::numeric_limits<double>::infinity());
  return estimate;
}

}  // namespace dloplan
