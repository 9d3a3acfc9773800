#include "dloplan/refine/sensitivity.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>
#include <utility>

#include "dloplan/model/polyline.hpp"
#include "support/fixtures.hpp"
#include "support/numdiff.hpp"
#include "support/reference_hessian.hpp"

namespace dloplan {
namespace {

// A short robust problem with every term on: an ensemble of 3 strongly curved ropes (so the
// fold term is active), one- and two-gripper steps, several pieces, a settle phase.
RobustProblem makeProblem(double fold_weight = 100.0, double velocity_weight = 0.1,
                          double acceleration_weight = 1e-2) {
  // A heavy rope (1 kg per mass, stiff springs): the zigzag of 126° turns is stable at Δt =
  // 1e-3 only with masses of order one. Both internal damping terms are on.
  RodMaterial material;
  material.mass = 1.0;
  material.stretch_stiffness = 5e4;
  material.bending_stiffness = 2e-4;
  material.bending_damping = 2e-6;
  material.stretch_damping = 2.0;
  Eigen::VectorXd angles(11);
  for (int e = 0; e < 11; ++e) angles(e) = (e % 2 == 0 ? 0.0 : 1.0) * 2.2 + 0.05 * e;
  const Eigen::Matrix2Xd initial =
      polylineFromAngles(Eigen::Vector2d::Zero(), angles, Eigen::VectorXd::Constant(11, 0.02));
  const auto systems =
      makeEnsemble(material, initial, EnsembleOptions{3, 0.2, 4}, EnsemblePurpose::kOptimization);
  Eigen::Matrix2Xd target = initial;
  target.row(0).array() += 0.03;
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{2, 9}}, GraspStep{{5}}};
  ControlSchedule schedule(sequence, 0.02, 2, 1e-3, 0.01);
  ObjectiveWeights weights;
  weights.fold = fold_weight;
  weights.velocity = velocity_weight;
  weights.acceleration = acceleration_weight;  // 1e-2: large enough to matter in the checks
  return {systems, schedule, Objective(weights, target, 1e-3), SymplecticEuler(1e-3)};
}

Eigen::VectorXd randomTheta(int size, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 0.3);
  Eigen::VectorXd theta(size);
  for (Eigen::Index i = 0; i < size; ++i) theta(i) = normal(rng);
  return theta;
}

TEST(Sensitivity, GradientMatchesFiniteDifferencesOfTheObjective) {
  const RobustProblem problem = makeProblem();
  for (const unsigned seed : {1U, 2U}) {
    const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), seed);
    const RobustDerivatives d = computeDerivatives(problem, theta);
    ASSERT_FALSE(d.diverged);
    ASSERT_GT(d.terms.fold, 0.0) << "the fold term must be active";
    EXPECT_NEAR(d.cost, problem.cost(theta), 1e-12 * d.cost);
    const Eigen::MatrixXd numeric = test::centralJacobian(
        [&](const Eigen::VectorXd& th) { return Eigen::VectorXd::Constant(1, problem.cost(th)); }, theta,
        1e-6);
    EXPECT_LT(test::relativeError(d.gradient.transpose(), numeric), 1e-6);
  }
}

TEST(Sensitivity, ForwardAndAdjointGradientsAgree) {
  const RobustProblem problem = makeProblem();
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 3);
  const RobustDerivatives d = computeDerivatives(problem, theta);
  const Eigen::VectorXd adjoint = adjointGradient(problem, theta);
  EXPECT_LT((d.gradient - adjoint).norm() / adjoint.norm(), 1e-10);
}

TEST(Sensitivity, GaussNewtonHessianIsSymmetricPositiveSemidefinite) {
  const RobustProblem problem = makeProblem();
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 4);
  const RobustDerivatives d = computeDerivatives(problem, theta);
  EXPECT_EQ((d.hessian - d.hessian.transpose()).norm(), 0.0);
  const Eigen::VectorXd eigenvalues =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(d.hessian, Eigen::EigenvaluesOnly).eigenvalues();
  EXPECT_GT(eigenvalues.minCoeff(), -1e-12 * eigenvalues.maxCoeff());
  // The control term alone makes it positive definite.
  EXPECT_GT(eigenvalues.minCoeff(), 0.0);
}

TEST(Sensitivity, GaussNewtonHessianMatchesItsDefinition) {
  // Both running terms, each alone (the factored rows of K = c_v I + c_a DᵀD have special cases
  // at c_v = 0 and c_a = 0), and neither.
  for (const auto& [velocity, acceleration] :
       {std::pair{0.1, 1e-2}, std::pair{0.0, 1e-2}, std::pair{0.1, 0.0}, std::pair{0.0, 0.0}}) {
    const RobustProblem problem = makeProblem(100.0, velocity, acceleration);
    const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 5);
    const RobustDerivatives d = computeDerivatives(problem, theta);
    ASSERT_FALSE(d.diverged);
    ASSERT_GT(d.terms.fold, 0.0) << "the fold term must be active";
    EXPECT_EQ(d.terms.acceleration > 0.0, acceleration > 0.0);
    const Eigen::MatrixXd reference = test::referenceHessian(problem, theta);
    EXPECT_LT((d.hessian - reference).norm(), 1e-10 * reference.norm())
        << "w_v = " << velocity << ", w_a = " << acceleration;
  }
}

// The Hessian's parts: kSplit's whole is kAll's (another sum, so to rounding), its time steps'
// part and kTerminal's add up to it, and the cost and gradient are kAll's in every mode.
TEST(Sensitivity, HessianPartsAddUpToTheWholeAndLeaveTheGradientExact) {
  const RobustProblem problem = makeProblem();
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 3);
  const Execution alone;
  const RobustDerivatives all = computeDerivatives(problem, theta, alone, HessianParts::kAll);
  const RobustDerivatives split = computeDerivatives(problem, theta, alone, HessianParts::kSplit);
  const RobustDerivatives terminal = computeDerivatives(problem, theta, alone, HessianParts::kTerminal);
  ASSERT_FALSE(all.diverged);
  for (const RobustDerivatives* d : {&split, &terminal}) {
    EXPECT_EQ(d->cost, all.cost);
    EXPECT_EQ(d->gradient, all.gradient);
  }
  const double scale = all.hessian.norm();
  EXPECT_LT((split.hessian - all.hessian).norm(), 1e-13 * scale);
  EXPECT_LT((split.step_hessian + terminal.hessian - all.hessian).norm(), 1e-13 * scale);
  EXPECT_EQ(all.step_hessian.size(), 0);
  EXPECT_EQ(terminal.step_hessian.size(), 0);
  // Both parts matter: neither alone is the whole.
  EXPECT_GT((terminal.hessian - all.hessian).norm(), 1e-3 * scale);
  EXPECT_GT((split.step_hessian - all.hessian).norm(), 1e-3 * scale);
}

TEST(Sensitivity, ResultDoesNotDependOnThreads) {
  const RobustProblem problem = makeProblem();
  const Eigen::VectorXd theta = randomTheta(problem.parameterCount(), 7);
  const RobustDerivatives one = computeDerivatives(problem, theta, 1);
  const RobustDerivatives two = computeDerivatives(problem, theta, 2);
  EXPECT_EQ(one.cost, two.cost);
  EXPECT_EQ(one.gradient, two.gradient);
  EXPECT_EQ(one.hessian, two.hessian);
}

TEST(Sensitivity, DivergedRolloutIsAnInfiniteCostNotANaN) {
  const RobustProblem problem = makeProblem();
  Eigen::VectorXd theta = Eigen::VectorXd::Constant(problem.parameterCount(), 1e200);
  EXPECT_EQ(problem.cost(theta), std::numeric_limits<double>::infinity());
  const RobustDerivatives d = computeDerivatives(problem, theta);
  EXPECT_TRUE(d.diverged);
  EXPECT_EQ(d.cost, std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace dloplan
