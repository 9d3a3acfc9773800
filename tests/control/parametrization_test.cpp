#include "dloplan/control/parametrization.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dloplan/control/schedule.hpp"
#include "support/numdiff.hpp"

namespace dloplan {
namespace {

// A smooth cost of θ with a dense Hessian: f(θ) = Σ sin(θ_i) + ½ θᵀ A θ.
struct SmoothCost {
  Eigen::MatrixXd a;
  explicit SmoothCost(int n) {
    const Eigen::MatrixXd m = Eigen::MatrixXd::Random(n, n);
    a = m.transpose() * m;
  }
  [[nodiscard]] double value(const Eigen::VectorXd& theta) const {
    return theta.array().sin().sum() + 0.5 * theta.dot(a * theta);
  }
  [[nodiscard]] Eigen::VectorXd gradient(const Eigen::VectorXd& theta) const {
    return theta.array().cos().matrix() + a * theta;
  }
  [[nodiscard]] Eigen::MatrixXd hessian(const Eigen::VectorXd& theta) const {
    const Eigen::VectorXd minus_sin = -theta.array().sin().matrix();
    return Eigen::MatrixXd(minus_sin.asDiagonal()) + a;
  }
};

// The solvers' derivatives over φ are those of φ ↦ f(B φ), for both parametrizations: the
// gradient Bᵀ g against central differences of f over φ, the Hessian Bᵀ H B against central
// differences of that gradient.
TEST(ControlParametrization, GradientAndHessianAreThoseOverPhi) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{4, 8}}};
  for (const bool from_rest : {false, true}) {
    const ControlSchedule schedule(sequence, 0.2, 3, 1e-3, 0.0, from_rest);
    const ControlParametrization& b = schedule.parametrization();
    ASSERT_EQ(b.isIdentity(), !from_rest);
    ASSERT_EQ(b.parameterCount(), schedule.parameterCount());
    const SmoothCost f(b.parameterCount());
    const Eigen::VectorXd phi = 0.3 * Eigen::VectorXd::Random(b.freeParameterCount());
    const auto over_phi = [&](const Eigen::VectorXd& p) {
      return Eigen::VectorXd::Constant(1, f.value(b.controls(p)));
    };
    const Eigen::VectorXd theta = b.controls(phi);
    const Eigen::VectorXd gradient = b.gradient(f.gradient(theta));
    ASSERT_EQ(gradient.size(), b.freeParameterCount());
    const Eigen::MatrixXd numeric = test::centralJacobian(over_phi, phi, 1e-6).transpose();
    EXPECT_LT(test::relativeError(gradient, numeric), 1e-7) << "from rest " << from_rest;
    const Eigen::MatrixXd hessian = b.hessian(f.hessian(theta));
    const auto gradient_over_phi = [&](const Eigen::VectorXd& p) {
      return b.gradient(f.gradient(b.controls(p)));
    };
    EXPECT_LT(test::relativeError(hessian, test::centralJacobian(gradient_over_phi, phi, 1e-5)), 1e-7)
        << "from rest " << from_rest;
    // A step over φ moves θ inside the subspace: its coordinates are the step's.
    EXPECT_LT((b.coordinates(theta) - phi).norm(), 1e-14 * phi.norm());
    EXPECT_LT((b.project(theta) - theta).norm(), 1e-12 * theta.norm());
  }
}

// MPPI's noise: B ε column by column, and the identity hands back its argument itself.
TEST(ControlParametrization, ControlsOfEveryColumn) {
  const GraspSequence sequence = {GraspStep{{2}}};
  for (const bool from_rest : {false, true}) {
    const ControlSchedule schedule(sequence, 0.1, 2, 1e-3, 0.0, from_rest);
    const ControlParametrization& b = schedule.parametrization();
    const Eigen::MatrixXd eps = Eigen::MatrixXd::Random(b.freeParameterCount(), 5);
    Eigen::MatrixXd scratch;
    const Eigen::MatrixXd& noise = b.controls(eps, scratch);
    ASSERT_EQ(noise.rows(), b.parameterCount());
    EXPECT_EQ(&noise == &eps, !from_rest) << "the identity copies nothing";
    for (Eigen::Index k = 0; k < eps.cols(); ++k)
      EXPECT_LT((noise.col(k) - b.controls(Eigen::VectorXd(eps.col(k)))).norm(), 1e-15) << k;
  }
  // From rest: 3H − 1 free numbers per cubic block (3 channels of one gripper here).
  const ControlSchedule rest(sequence, 0.1, 2, 1e-3, 0.0, true);
  EXPECT_EQ(rest.parametrization().freeParameterCount(), 3 * ControlParametrization::freePerBlock(2));
  EXPECT_EQ(ControlParametrization::freePerBlock(2), 5);
}

}  // namespace
}  // namespace dloplan
