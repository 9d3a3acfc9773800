#include "dloplan/refine/gauss_newton.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <vector>

#include "support/numdiff.hpp"
#include "support/problems.hpp"

namespace dloplan {
namespace {

RobustProblem makeProblem(int systems) {
  return test::dragProblem({.systems = systems, .perturbation_std = 0.1, .shift = 0.004});
}

// Forty iterations with no stop but the count: a reference path for the stops.
GaussNewtonOptions fortyIterations() {
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-14;
  options.function_tolerance = 0.0;
  options.max_iterations = 40;
  return options;
}

TEST(GaussNewton, ConvergesToTheGradientToleranceAndNeverRaisesTheCost) {
  const RobustProblem problem = makeProblem(3);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-6;
  options.function_tolerance = 0.0;
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_EQ(summary.termination, Termination::kGradientTolerance) << summary.briefReport();
  EXPECT_TRUE(summary.converged());
  EXPECT_LT(summary.final_gradient_norm, 1e-6);
  EXPECT_LT(summary.final_cost, 0.5 * summary.initial_cost);
  EXPECT_NEAR(summary.final_cost, problem.cost(theta), 1e-12 * summary.final_cost);
  double previous = summary.initial_cost;
  for (const GaussNewtonIteration& it : summary.iterations) {
    EXPECT_LE(it.cost, previous) << "iteration " << it.iteration;
    previous = it.cost;
  }
  EXPECT_FALSE(summary.iterations.empty());
  EXPECT_GT(summary.derivative_seconds, 0.0);
}

TEST(GaussNewton, StopsAtTheIterationLimitAndSaysSo) {
  const RobustProblem problem = makeProblem(2);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-14;
  options.max_iterations = 3;
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_EQ(summary.termination, Termination::kMaxIterations);
  EXPECT_EQ(summary.iterations.size(), 3U);
  EXPECT_NE(summary.briefReport().find("max_iterations"), std::string::npos);
  // The start's and those of iterations 2 and 3: none at the last iterate, which no iteration
  // starts from.
  EXPECT_EQ(summary.derivative_evaluations, 3);
  EXPECT_NEAR(summary.final_cost, problem.cost(theta), 1e-12 * summary.final_cost);
}

// Keeping the time steps' part of the Hessian for three evaluations changes the path, not where
// it ends: the same minimum to the tolerance, and the cost is never raised on the way.
TEST(GaussNewton, AKeptStepHessianReachesTheSameMinimum) {
  const RobustProblem problem = makeProblem(2);
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-6;
  options.function_tolerance = 0.0;
  Eigen::VectorXd exact_theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary exact = solveGaussNewton(problem, exact_theta, options);
  options.step_hessian_interval = 3;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary kept = solveGaussNewton(problem, theta, options);
  ASSERT_EQ(exact.termination, Termination::kGradientTolerance) << exact.briefReport();
  ASSERT_EQ(kept.termination, Termination::kGradientTolerance) << kept.briefReport();
  EXPECT_NEAR(kept.final_cost, exact.final_cost, 1e-8 * exact.final_cost);
  EXPECT_LT((theta - exact_theta).norm(), 1e-3 * exact_theta.norm());
  ASSERT_GE(kept.iterations.size(), 2U);
  EXPECT_NE(kept.iterations[1].cost, exact.iterations[1].cost) << "the kept part must change the path";
  double previous = kept.initial_cost;
  for (const GaussNewtonIteration& it : kept.iterations) {
    EXPECT_LE(it.cost, previous);
    previous = it.cost;
  }
}

// The stop on the model's expected decrease ends the solve on the same path as a solve without
// it, at the first iterate whose first trial step the model expects to gain less than the
// tolerance, without evaluating that trial; what the free solve still gains after it is small.
TEST(GaussNewton, StopsWhenTheModelExpectsLittleMore) {
  const RobustProblem problem = makeProblem(2);
  GaussNewtonOptions options = fortyIterations();
  Eigen::VectorXd free_run = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary reference = solveGaussNewton(problem, free_run, options);

  options.expected_decrease_tolerance = 1e-3;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_EQ(summary.termination, Termination::kFunctionTolerance) << summary.briefReport();
  EXPECT_NE(summary.message.find("the model expects"), std::string::npos) << summary.message;
  const std::size_t n = summary.iterations.size();
  ASSERT_GT(n, 1U);
  ASSERT_LT(n, reference.iterations.size());
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(summary.iterations[i].cost, reference.iterations[i].cost);
  EXPECT_EQ(summary.trials, [&] {
    int trials = 0;
    for (std::size_t i = 0; i < n; ++i) trials += reference.iterations[i].trials;
    return trials;
  }());
  const double left = summary.final_cost - reference.final_cost;
  EXPECT_GE(left, 0.0);
  EXPECT_LT(left, 1e-2 * summary.final_cost) << "the free solve went on to " << reference.final_cost;

  // A tolerance of the whole cost: no trial at all.
  options.expected_decrease_tolerance = 1.0;
  theta.setZero();
  const GaussNewtonSummary none = solveGaussNewton(problem, theta, options);
  EXPECT_EQ(none.termination, Termination::kFunctionTolerance);
  EXPECT_TRUE(none.iterations.empty());
  EXPECT_EQ(none.trials, 0);
  EXPECT_EQ(none.derivative_evaluations, 1);
  EXPECT_EQ(none.final_cost, none.initial_cost);
}

TEST(GaussNewton, StopsWithoutProgressWhenNoStepCanLowerTheCost) {
  const RobustProblem problem = makeProblem(2);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-14;
  options.function_tolerance = 0.0;
  options.max_iterations = 1000;
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  // At machine precision no step lowers the cost any more: a named stop, not a hang.
  EXPECT_EQ(summary.termination, Termination::kNoProgress) << summary.briefReport();
  EXPECT_LT(summary.iterations.size(), 1000U);
}

TEST(GaussNewton, StopsWhenTheCostStopsMovingOverTheWindow) {
  const RobustProblem problem = makeProblem(2);
  GaussNewtonOptions options = fortyIterations();
  Eigen::VectorXd free_run = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary reference = solveGaussNewton(problem, free_run, options);
  std::vector<double> costs{reference.initial_cost};
  for (const GaussNewtonIteration& it : reference.iterations) costs.push_back(it.cost);

  // The same iterates with the stop on: it must end at the first iteration whose cost is less
  // than 1e-4 below the cost three iterations earlier, and not before. (The reference's costs
  // are those of its accepted iterations; the stop is found well before its own end.)
  options.function_tolerance = 1e-4;
  options.function_window = 3;
  std::size_t expected = 0;
  for (std::size_t i = 3; i < costs.size() && expected == 0; ++i) {
    if (costs[i - 3] - costs[i] < 1e-4 * costs[i - 3]) expected = i;
  }
  ASSERT_GT(expected, 3U) << "the test needs a run that slows down after a few iterations";
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_EQ(summary.termination, Termination::kFunctionTolerance) << summary.briefReport();
  EXPECT_TRUE(summary.converged());
  EXPECT_EQ(summary.iterations.size(), expected);
  EXPECT_EQ(summary.final_cost, costs[expected]);
  EXPECT_NE(summary.message.find("over the last 3 iterations"), std::string::npos) << summary.message;
}

// Paused after 3 iterations and one before the stop, then run on, the solver takes the same
// iterates, damping and stop as one uninterrupted solve: the pause loses nothing, not even the
// function tolerance's window, which spans the second pause.
TEST(GaussNewton, PausedAndContinuedEqualsOneSolve) {
  const RobustProblem problem = makeProblem(2);
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-14;
  options.max_iterations = 40;
  options.function_tolerance = 1e-5;
  options.function_window = 3;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary reference = solveGaussNewton(problem, theta, options);
  ASSERT_GT(reference.iterations.size(), 8U) << reference.briefReport();
  ASSERT_EQ(reference.termination, Termination::kFunctionTolerance) << reference.briefReport();

  const int last_pause = static_cast<int>(reference.iterations.size()) - 1;
  GaussNewtonSolver solver(problem, Eigen::VectorXd::Zero(problem.parameterCount()), options);
  solver.run(3);
  EXPECT_FALSE(solver.finished());
  EXPECT_EQ(solver.summary().termination, Termination::kPaused);
  EXPECT_EQ(solver.summary().message, "paused after 3 iterations");
  EXPECT_EQ(solver.summary().iterations.size(), 3U);
  EXPECT_EQ(solver.summary().final_cost, reference.iterations[2].cost);
  solver.run(last_pause);
  EXPECT_FALSE(solver.finished());
  EXPECT_EQ(solver.summary().iterations.size(), static_cast<std::size_t>(last_pause));
  int calls = 0;
  solver.run(1000, [&](const GaussNewtonIteration& it) {
    EXPECT_EQ(it.iteration, last_pause + 1 + calls);
    ++calls;
  });
  EXPECT_TRUE(solver.finished());
  const GaussNewtonSummary& continued = solver.summary();
  EXPECT_EQ(continued.termination, reference.termination);
  EXPECT_EQ(continued.message, reference.message);
  ASSERT_EQ(continued.iterations.size(), reference.iterations.size());
  EXPECT_EQ(calls, 1);
  for (std::size_t i = 0; i < reference.iterations.size(); ++i) {
    EXPECT_EQ(continued.iterations[i].cost, reference.iterations[i].cost) << i;
    EXPECT_EQ(continued.iterations[i].damping, reference.iterations[i].damping) << i;
    EXPECT_EQ(continued.iterations[i].trials, reference.iterations[i].trials) << i;
  }
  EXPECT_EQ(continued.trials, reference.trials);
  EXPECT_EQ(solver.theta(), theta);
  solver.run(1000);  // finished: nothing more happens
  EXPECT_EQ(solver.summary().iterations.size(), reference.iterations.size());
}

// The same with a kept time steps' Hessian part (every 3rd evaluation) and the expected-decrease
// stop on: the kept part and the evaluation count survive the pauses, so the iterates do too.
TEST(GaussNewton, PausedAndContinuedEqualsOneSolveWithAKeptHessianPart) {
  const RobustProblem problem = makeProblem(2);
  GaussNewtonOptions options = fortyIterations();
  options.step_hessian_interval = 3;
  options.expected_decrease_tolerance = 1e-6;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary reference = solveGaussNewton(problem, theta, options);
  ASSERT_GT(reference.iterations.size(), 6U) << reference.briefReport();
  GaussNewtonSolver solver(problem, Eigen::VectorXd::Zero(problem.parameterCount()), options);
  for (int pause = 2; !solver.finished(); pause += 2) solver.run(pause);  // pauses at 2, 4, 6, ...
  const GaussNewtonSummary& continued = solver.summary();
  EXPECT_EQ(continued.termination, reference.termination);
  ASSERT_EQ(continued.iterations.size(), reference.iterations.size());
  for (std::size_t i = 0; i < reference.iterations.size(); ++i) {
    EXPECT_EQ(continued.iterations[i].cost, reference.iterations[i].cost) << i;
  }
  EXPECT_EQ(continued.derivative_evaluations, reference.derivative_evaluations);
  EXPECT_EQ(solver.theta(), theta);
}

TEST(GaussNewton, DivergedStartIsReportedAndLeavesNoNaN) {
  const RobustProblem problem = makeProblem(2);
  Eigen::VectorXd theta = Eigen::VectorXd::Constant(problem.parameterCount(), 1e200);
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, GaussNewtonOptions{});
  EXPECT_EQ(summary.termination, Termination::kDiverged);
  EXPECT_TRUE(theta.allFinite());
}

TEST(GaussNewton, InterruptAndTimeLimitStopAtTheNextIteration) {
  const RobustProblem problem = makeProblem(2);
  std::atomic<bool> stop{false};
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-14;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const GaussNewtonSummary summary = solveGaussNewton(
      problem, theta, options, [&](const GaussNewtonIteration& it) { stop = it.iteration >= 2; },
      {0, TerminationCondition::interrupt(&stop)});
  EXPECT_EQ(summary.termination, Termination::kInterrupted);
  EXPECT_EQ(summary.iterations.size(), 2U);

  theta.setZero();
  EXPECT_EQ(
      solveGaussNewton(problem, theta, options, {}, {0, TerminationCondition::timeLimit(1e-9)}).termination,
      Termination::kTimeLimit);
  // The condition's iteration count: three checks go on, the fourth stops.
  theta.setZero();
  const GaussNewtonSummary counted =
      solveGaussNewton(problem, theta, options, {}, {0, TerminationCondition::iterations(3)});
  EXPECT_EQ(counted.termination, Termination::kIterationLimit);
  EXPECT_EQ(counted.iterations.size(), 3U);
}

TEST(GaussNewton, SameResultOnOneAndTwoThreads) {
  const RobustProblem problem = makeProblem(3);
  GaussNewtonOptions options;
  options.max_iterations = 5;
  Eigen::VectorXd one = Eigen::VectorXd::Zero(problem.parameterCount());
  Eigen::VectorXd two = one;
  (void)solveGaussNewton(problem, one, options, {}, {.threads = 1, .stop = {}});
  (void)solveGaussNewton(problem, two, options, {}, {.threads = 2, .stop = {}});
  EXPECT_EQ(one, two);
}

// From rest, Gauss–Newton works on φ (θ = B φ): Bᵀ g is the derivative of φ ↦ cost(B φ), and
// every iterate stays in the subspace, also from a start outside it (which it projects).
TEST(GaussNewton, FromRestMovesOnlyInsideTheSubspace) {
  const RobustProblem problem =
      test::dragProblem({.systems = 3, .perturbation_std = 0.1, .shift = 0.004, .from_rest = true});
  const ControlSchedule& schedule = problem.schedule();
  const Eigen::SparseMatrix<double>& basis = schedule.parametrization().basis();
  Eigen::VectorXd phi(schedule.parametrization().freeParameterCount());
  for (int i = 0; i < phi.size(); ++i) phi(i) = 0.03 * std::sin(1.7 * i + 0.3);
  const RobustDerivatives d = computeDerivatives(problem, basis * phi);
  ASSERT_FALSE(d.diverged);
  const Eigen::MatrixXd numeric = test::centralJacobian(
      [&](const Eigen::VectorXd& p) { return Eigen::VectorXd::Constant(1, problem.cost(basis * p)); }, phi,
      1e-6);
  EXPECT_LT(test::relativeError((basis.transpose() * d.gradient).transpose(), numeric), 1e-6);

  Eigen::VectorXd theta(problem.parameterCount());
  for (int i = 0; i < theta.size(); ++i) theta(i) = 0.02 * std::cos(0.9 * i);
  GaussNewtonOptions options;
  options.gradient_tolerance = 1e-6;
  options.function_tolerance = 0.0;
  const GaussNewtonSummary summary = solveGaussNewton(problem, theta, options);
  EXPECT_TRUE(summary.converged()) << summary.briefReport();
  EXPECT_LT((schedule.parametrization().project(theta) - theta).norm(), 1e-12 * theta.norm());
  EXPECT_NEAR(summary.final_cost, problem.cost(theta), 1e-12 * summary.final_cost);
  EXPECT_LT(summary.final_cost, 0.5 * summary.initial_cost);
  // The subspace is smaller: the free problem's optimum is no worse.
  const RobustProblem free = test::dragProblem({.systems = 3, .perturbation_std = 0.1, .shift = 0.004});
  Eigen::VectorXd theta_free = Eigen::VectorXd::Zero(free.parameterCount());
  const GaussNewtonSummary free_summary = solveGaussNewton(free, theta_free, options);
  EXPECT_LE(free_summary.final_cost, summary.final_cost * (1.0 + 1e-6));
}

TEST(GaussNewton, OptionsAreValidated) {
  std::string error;
  GaussNewtonOptions options;
  EXPECT_TRUE(options.isValid(&error));
  options.gradient_tolerance = -1.0;
  EXPECT_FALSE(options.isValid(&error));
  EXPECT_NE(error.find("gradient_tolerance"), std::string::npos);
  options = GaussNewtonOptions{};
  options.function_tolerance = -0.1;
  EXPECT_FALSE(options.isValid(&error));
  EXPECT_NE(error.find("function_tolerance"), std::string::npos);
  options = GaussNewtonOptions{};
  options.function_window = 0;
  EXPECT_FALSE(options.isValid(&error));
  EXPECT_NE(error.find("function_window"), std::string::npos);
}

}  // namespace
}  // namespace dloplan
