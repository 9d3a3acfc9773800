#include "dloplan/problem/objective.hpp"

#include <gtest/gtest.h>

#include "support/fixtures.hpp"
#include "support/numdiff.hpp"

namespace dloplan {
namespace {

constexpr int kMasses = 8;

// The running cost as a function of z = (x^t, v^t, v^{t−1}, u).
struct RunningFixture {
  Objective objective{ObjectiveWeights{100.0, 1.0, 0.1, 1e-4, 100.0}, Eigen::Matrix2Xd::Zero(2, kMasses),
                      1e-3};
  RodState before{kMasses};
  RodState after{kMasses};
  std::vector<GripperCommand> commands{{0, Eigen::Vector3d(0.1, -0.2, 0.7)},
                                       {4, Eigen::Vector3d(-0.3, 0.05, 1.5)}};

  RunningFixture() {
    // Strongly bent: some consecutive springs point against each other, so the fold term is on.
    after.x = test::makeShape(test::Shape::kStronglyBent, kMasses, 0.02, 3);
    after.v = test::makeVelocities(kMasses, 4);
    before.v = test::makeVelocities(kMasses, 5);
  }

  Eigen::VectorXd z() const {
    Eigen::VectorXd z(6 * kMasses + 6);
    z << test::flatten(after.x), test::flatten(after.v), test::flatten(before.v), commands[0].twist,
        commands[1].twist;
    return z;
  }

  double cost(const Eigen::VectorXd& z) const {
    RodState b = before;
    RodState a = after;
    std::vector<GripperCommand> c = commands;
    const int m = 2 * kMasses;
    a.x = test::unflatten(z.head(m));
    a.v = test::unflatten(z.segment(m, m));
    b.v = test::unflatten(z.segment(2 * m, m));
    c[0].twist = z.segment<3>(3 * m);
    c[1].twist = z.segment<3>(3 * m + 3);
    CostTerms terms;
    objective.addRunning(b, a, c, terms);
    return terms.total();
  }
};

TEST(Objective, RunningGradientAndHessianAreExact) {
  const RunningFixture fx;
  CostTerms terms;
  fx.objective.addRunning(fx.before, fx.after, fx.commands, terms);
  ASSERT_GT(terms.fold, 0.0) << "the configuration must exercise the fold term";

  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;
  fx.objective.runningDerivatives(fx.before, fx.after, fx.commands, gradient, hessian);
  const auto scalar = [&](const Eigen::VectorXd& z) {
    return Eigen::VectorXd::Constant(1, fx.cost(z));
  };
  const Eigen::MatrixXd numeric_gradient = test::centralJacobian(scalar, fx.z(), 1e-6);
  EXPECT_LT(test::relativeError(gradient.transpose(), numeric_gradient), 1e-6);

  // Hessian: central differences of the analytic gradient.
  const auto gradientAt = [&](const Eigen::VectorXd& z) {
    RunningFixture moved = fx;
    const int m = 2 * kMasses;
    moved.after.x = test::unflatten(z.head(m));
    moved.after.v = test::unflatten(z.segment(m, m));
    moved.before.v = test::unflatten(z.segment(2 * m, m));
    moved.commands[0].twist = z.segment<3>(3 * m);
    moved.commands[1].twist = z.segment<3>(3 * m + 3);
    Eigen::VectorXd g;
    Eigen::MatrixXd unused;
    moved.objective.runningDerivatives(moved.before, moved.after, moved.commands, g, unused);
    return g;
  };
  const Eigen::MatrixXd numeric_hessian = test::centralJacobian(gradientAt, fx.z(), 1e-6);
  EXPECT_LT(test::relativeError(hessian, numeric_hessian), 1e-6);
  EXPECT_LT((hessian - hessian.transpose()).norm(), 1e-12 * hessian.norm());
}

TEST(Objective, TermsHaveThePapersFormIntegratedOverTime) {
  Eigen::Matrix2Xd target = Eigen::Matrix2Xd::Zero(2, 3);
  const Objective objective(ObjectiveWeights{2.0, 3.0, 5.0, 7.0, 11.0}, target, 0.01);
  RodState before(3);
  RodState after(3);
  after.x << 0.0, 1.0, 0.0, 0.0, 0.0, 0.0;  // a full fold at mass 1: c = −1
  after.v << 1.0, 0.0, 0.0, 0.0, 0.0, 2.0;
  before.v << 0.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  const std::array<GripperCommand, 1> command{GripperCommand{0, Eigen::Vector3d(1.0, 2.0, 2.0)}};
  CostTerms terms;
  objective.addRunning(before, after, command, terms);
  EXPECT_DOUBLE_EQ(terms.velocity, 0.01 * 5.0 * 5.0);      // Δt w_v |v|²
  EXPECT_DOUBLE_EQ(terms.acceleration, 7.0 / 0.01 * 2.0);  // Δt w_a |Δv/Δt|²
  EXPECT_DOUBLE_EQ(terms.control, 0.01 * 3.0 * 9.0);       // Δt w_u |u|²
  EXPECT_DOUBLE_EQ(terms.fold, 0.01 * 11.0 * 1.0);         // Δt w_fold (−min(c,0)³)
  objective.addTerminal(after, terms);
  EXPECT_DOUBLE_EQ(terms.goal, 2.0 * 1.0);  // w_goal |x − x̃|²
}

}  // namespace
}  // namespace dloplan
