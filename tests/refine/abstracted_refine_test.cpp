// The refiner on the abstracted model: exact gradients and Gauss–Newton Hessians through the
// implicit Euler steps (implicit function theorem), and Gauss–Newton on them.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "dloplan/model/polyline.hpp"
#include "dloplan/refine/gauss_newton.hpp"
#include "dloplan/refine/sensitivity.hpp"
#include "support/numdiff.hpp"
#include "support/reference_hessian.hpp"

namespace dloplan {
namespace {

constexpr double kDt = 0.05;

// A curved 10-mass rope at Δt = 0.05 s: one- and two-gripper steps, two pieces, settling.
RobustProblem makeProblem(ImplicitEulerOptions options = {}, double shift = 0.03) {
  RodMaterial material;
  material.bending_stiffness = 2e-4;
  Eigen::VectorXd angles(9);
  for (int e = 0; e < 9; ++e) angles(e) = 0.15 * e;
  const Eigen::Matrix2Xd initial =
      polylineFromAngles(Eigen::Vector2d::Zero(), angles, Eigen::VectorXd::Constant(9, 0.02));
  const auto systems =
      makeEnsemble(material, initial, EnsembleOptions{3, 0.2, 4}, EnsemblePurpose::kOptimization);
  Eigen::Matrix2Xd target = initial;
  target.row(0).array() += shift;
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{2, 7}}};
  ControlSchedule schedule(sequence, 0.3, 2, kDt, 0.1);
  ObjectiveWeights weights;
  weights.acceleration = 1e-2;  // large enough to matter in the check
  return {systems, schedule, Objective(weights, target, kDt),
          ImplicitEuler::abstracted(kDt, material.friction / material.friction_smoothing, options)};
}

Eigen::VectorXd randomTheta(int size, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 0.1);
  Eigen::VectorXd theta(size);
  for (Eigen::Index i = 0; i < size; ++i) theta(i) = normal(rng);
  return theta;
}

ImplicitEulerOptions tight() {
  ImplicitEulerOptions options;
  options.tolerance = 1e-12;  // finite differences of the cost need the steps this exact
  return options;
}

TEST(AbstractedSensitivity, GaussNewtonHessianMatchesItsDefinition) {
  const RobustProblem problem = makeProblem(tight());
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 1);
  const RobustDerivatives d = computeDerivatives(problem, theta);
  ASSERT_FALSE(d.diverged);
  ASSERT_GT(d.terms.acceleration, 0.0);
  const Eigen::MatrixXd reference = test::referenceHessian(problem, theta);
  EXPECT_LT((d.hessian - reference).norm(), 1e-10 * reference.norm());
}

TEST(AbstractedSensitivity, GradientMatchesFiniteDifferencesOfTheObjective) {
  const RobustProblem problem = makeProblem(tight());
  for (const unsigned seed : {1U, 2U}) {
    const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), seed);
    const RobustDerivatives d = computeDerivatives(problem, theta);
    ASSERT_FALSE(d.diverged);
    EXPECT_NEAR(d.cost, problem.cost(theta), 1e-12 * d.cost);
    const Eigen::MatrixXd numeric = test::centralJacobian(
        [&](const Eigen::VectorXd& th) { return Eigen::VectorXd::Constant(1, problem.cost(th)); }, theta,
        1e-6);
    EXPECT_LT(test::relativeError(d.gradient.transpose(), numeric), 1e-6);
  }
}

TEST(AbstractedSensitivity, ForwardAndAdjointGradientsAgreeAndTheHessianIsPositiveDefinite) {
  const RobustProblem problem = makeProblem();
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 3);
  const RobustDerivatives d = computeDerivatives(problem, theta);
  const Eigen::VectorXd adjoint = adjointGradient(problem, theta);
  EXPECT_LT((d.gradient - adjoint).norm() / adjoint.norm(), 1e-10);
  EXPECT_EQ((d.hessian - d.hessian.transpose()).norm(), 0.0);
  const Eigen::VectorXd eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(d.hessian, Eigen::EigenvaluesOnly).eigenvalues();
  EXPECT_GT(eigenvalues.minCoeff(), -1e-12 * eigenvalues.maxCoeff());
}

TEST(AbstractedSensitivity, AStepThatDoesNotConvergeMakesTheCostInfinite) {
  ImplicitEulerOptions options;
  options.max_iterations = 1;
  const RobustProblem problem = makeProblem(options);
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 1);
  const RobustProblem::SystemResult result = problem.evaluateSystem(0, theta);
  EXPECT_TRUE(result.diverged);
  EXPECT_EQ(result.status, StepStatus::kMaxIterations);
  EXPECT_EQ(problem.cost(theta), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(computeDerivatives(problem, theta).diverged);
  Eigen::VectorXd start = theta;
  const GaussNewtonSummary summary = solveGaussNewton(problem, start, GaussNewtonOptions{});
  EXPECT_EQ(summary.termination, Termination::kDiverged);
}

TEST(AbstractedGaussNewton, LowersTheCostTenfoldFromZeroAndNeverRaisesIt) {
  const RobustProblem problem = makeProblem({}, 0.02);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-4;
  options.function_tolerance = 0.0;  // run to the gradient tolerance
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_LT(summary.final_cost, 0.1 * summary.initial_cost) << summary.briefReport();
  EXPECT_NEAR(summary.final_cost, problem.cost(theta), 1e-12 * summary.final_cost);
  double previous = summary.initial_cost;
  for (const GaussNewtonIteration& it : summary.iterations) {
    EXPECT_LE(it.cost, previous);
    previous = it.cost;
  }
}

// The cost is only piecewise smooth (a tension-only spring's stiffness jumps at its rest length),
// so Gauss–Newton ends at a kink, where no step lowers the cost although |g| is far above the
// gradient tolerance, and it does so whatever the Newton tolerance of the implicit steps
// (docs/abstracted.md): here after 28 and 29 iterations at |g| = 0.014 and 0.058.
TEST(AbstractedGaussNewton, StopsAtAKinkWithALargeGradientWhateverTheNewtonTolerance) {
  for (const int exponent : {9, 12}) {
    const double newton_tolerance = std::pow(10.0, -exponent);
    ImplicitEulerOptions implicit;
    implicit.tolerance = newton_tolerance;
    const RobustProblem problem = makeProblem(implicit, 0.02);
    Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
    GaussNewtonOptions options;
    options.gradient_tolerance = 1e-4;
    options.function_tolerance = 0.0;
    const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
    EXPECT_EQ(summary.termination, Termination::kNoProgress)
        << "Newton tolerance " << newton_tolerance << ": " << summary.briefReport();
    EXPECT_GT(summary.final_gradient_norm, 10.0 * options.gradient_tolerance)
        << "Newton tolerance " << newton_tolerance << ": " << summary.briefReport();
    EXPECT_LT(summary.iterations.size(), static_cast<std::size_t>(options.max_iterations));
    RecordProperty("newton_tolerance_1e-" + std::to_string(exponent), summary.briefReport());
  }
}

}  // namespace
}  // namespace dloplan
