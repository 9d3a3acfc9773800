#include "dloplan/mppi/mppi.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "support/problems.hpp"

namespace dloplan {
namespace {

RobustProblem makeProblem() {
  return test::dragProblem({.systems = 3, .duration = 0.1});
}

MppiOptions smallOptions() {
  MppiOptions options;
  options.samples = 32;
  options.iterations = 12;
  options.sigma = 0.02;
  return options;
}

TEST(Mppi, MakesProgressAndReturnsTheBestControlItEvaluated) {
  const RobustProblem problem = makeProblem();
  const BatchRollout rollout(problem);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const MppiSummary summary = runMppi(rollout, theta, smallOptions(), 7, 0);
  ASSERT_EQ(summary.best_cost.size(), 12U);
  ASSERT_EQ(summary.mean_cost.size(), 12U);
  EXPECT_EQ(summary.mean_cost[0], summary.initial_cost);
  EXPECT_LT(summary.final_cost, 0.8 * summary.initial_cost);
  // The best cost after iteration i is the cost of the control that a run of i iterations
  // returns (the kernel's own cost of it), and no higher than any noiseless sample so far.
  double lowest_mean = summary.mean_cost[0];
  for (const int iterations : {1, 4, 12}) {
    MppiOptions options = smallOptions();
    options.iterations = iterations;
    Eigen::VectorXd shorter = Eigen::VectorXd::Zero(problem.parameterCount());
    (void)runMppi(rollout, shorter, options, 7, 0);
    Eigen::VectorXd cost;
    rollout.evaluate(shorter.cast<float>(), cost);
    EXPECT_EQ(cost(0), summary.best_cost[iterations - 1]) << iterations << " iterations";
  }
  for (std::size_t i = 0; i < summary.best_cost.size(); ++i) {
    lowest_mean = std::min(lowest_mean, summary.mean_cost[i]);
    EXPECT_LE(summary.best_cost[i], lowest_mean) << "iteration " << i;
  }
  // The returned control is the best evaluated one, and the double-precision refiner's cost of
  // it agrees with the float32 kernel's.
  EXPECT_NEAR(problem.cost(theta), summary.final_cost, 1e-4 * summary.final_cost);
  for (const double ess : summary.effective_samples) {
    EXPECT_GE(ess, 1.0 - 1e-12);
    EXPECT_LE(ess, 32.0 + 1e-9);
  }
  EXPECT_EQ(summary.mass_steps, 12.0 * 32 * rollout.massStepsPerSample());
}

// From rest, the noise is B ε: the mean (a weighted average of samples) stays in the
// subspace exactly, the best sample to the kernel's float precision.
TEST(Mppi, FromRestTheSamplesAndTheMeanStayInTheSubspace) {
  const RobustProblem problem = test::dragProblem({.systems = 3, .duration = 0.1, .from_rest = true});
  const BatchRollout rollout(problem);
  MppiSolver solver(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 7, 0);
  solver.run(12);
  const ControlSchedule& schedule = problem.schedule();
  const Eigen::VectorXd& mean = solver.state().mean;
  ASSERT_GT(mean.norm(), 0.0);
  EXPECT_LT((schedule.fromRestPart(mean) - mean).norm(), 1e-12 * mean.norm());
  const Eigen::VectorXd& best = solver.best();
  ASSERT_GT(best.norm(), 0.0);
  EXPECT_LT((schedule.fromRestPart(best) - best).norm(), 1e-6 * best.norm());
  EXPECT_LT(solver.summary().final_cost, 0.9 * solver.summary().initial_cost);
}

TEST(Mppi, SameResultOnOneAndTwoThreadsAndTheSeedAndSequenceIndexChangeTheNoise) {
  const RobustProblem problem = makeProblem();
  const BatchRollout rollout(problem);
  Eigen::VectorXd one = Eigen::VectorXd::Zero(problem.parameterCount());
  Eigen::VectorXd two = one;
  Eigen::VectorXd other_sequence = one;
  Eigen::VectorXd other_seed = one;
  const MppiSummary a = runMppi(rollout, one, smallOptions(), 7, 0, {.threads = 1, .stop = {}});
  const MppiSummary b = runMppi(rollout, two, smallOptions(), 7, 0, {.threads = 2, .stop = {}});
  (void)runMppi(rollout, other_sequence, smallOptions(), 7, 1, {.threads = 2, .stop = {}});
  (void)runMppi(rollout, other_seed, smallOptions(), 8, 0, {.threads = 2, .stop = {}});
  EXPECT_EQ(one, two);
  EXPECT_EQ(a.best_cost, b.best_cost);
  EXPECT_NE(one, other_sequence);
  EXPECT_NE(one, other_seed);
  EXPECT_NE(other_sequence, other_seed);
}

TEST(Mppi, DivergedSamplesWeighNothing) {
  const RobustProblem problem = makeProblem();
  const BatchRollout rollout(problem);
  MppiOptions options = smallOptions();
  options.sigma = 1e6;  // every noisy sample diverges; only the noiseless one survives
  options.iterations = 3;
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const MppiSummary summary = runMppi(rollout, theta, options, 7, 0);
  EXPECT_TRUE(theta.allFinite());
  EXPECT_TRUE(std::isfinite(summary.final_cost));
  EXPECT_EQ(summary.final_cost, summary.initial_cost);
  for (const double ess : summary.effective_samples) EXPECT_NEAR(ess, 1.0, 1e-12);
}

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

TEST(Mppi, ContinuingInPiecesEqualsOneRun) {
  const RobustProblem problem = makeProblem();
  const BatchRollout rollout(problem);
  Eigen::VectorXd once = Eigen::VectorXd::Zero(problem.parameterCount());
  const MppiSummary whole = runMppi(rollout, once, smallOptions(), 3, 2);
  EXPECT_EQ(whole.termination, MppiTermination::kIterations);
  MppiSolver solver(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2);
  solver.run(5);
  EXPECT_EQ(solver.iterationsDone(), 5);
  // Exported after the pause and imported into a solver on another rollout of the problem, as
  // the planner's rounds and processes do.
  const BatchRollout other(problem);
  MppiSolver resumed(other, solver.state(), solver.summary(), smallOptions(), 3, 2);
  resumed.run(12);
  EXPECT_EQ(resumed.best(), once);
  EXPECT_EQ(resumed.summary().best_cost, whole.best_cost);
  EXPECT_EQ(resumed.summary().mean_cost, whole.mean_cost);
  EXPECT_EQ(resumed.summary().initial_cost, whole.initial_cost);
  EXPECT_EQ(resumed.iterationsDone(), 12);
  solver.run(12);  // the same from the first solver
  EXPECT_EQ(solver.best(), once);
  EXPECT_EQ(solver.theta(), resumed.theta());
}

TEST(Mppi, TheTerminationConditionStopsBeforeAnIterationButTheFirst) {
  const RobustProblem problem = makeProblem();
  const BatchRollout rollout(problem);
  std::atomic<bool> stop{true};
  MppiSolver solver(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2,
                    {0, TerminationCondition::interrupt(&stop)});
  solver.run(12);
  EXPECT_EQ(solver.iterationsDone(), 1);  // one iteration, so that the cost is known
  EXPECT_EQ(solver.summary().termination, MppiTermination::kInterrupted);
  stop = false;
  solver.run(12);  // going on after a stop
  EXPECT_EQ(solver.iterationsDone(), 12);
  EXPECT_EQ(solver.summary().termination, MppiTermination::kIterations);

  MppiSolver counted(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2,
                     {0, TerminationCondition::iterations(2) || TerminationCondition::timeLimit(1e9)});
  counted.run(12);
  EXPECT_EQ(counted.iterationsDone(), 3);  // the first, then two checks that go on
  EXPECT_EQ(counted.summary().termination, MppiTermination::kIterationLimit);

  MppiSolver timed(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2,
                   {0, TerminationCondition::interrupt(nullptr) || TerminationCondition::timeLimit(1e-9)});
  timed.run(12);
  EXPECT_EQ(timed.iterationsDone(), 1);
  EXPECT_EQ(timed.summary().termination, MppiTermination::kTimeLimit);
}

TEST(Mppi, OptionsAreValidated) {
  std::string error;
  MppiOptions options;
  EXPECT_TRUE(options.isValid(&error));
  const auto fails = [&](auto change, const char* field) {
    MppiOptions o;
    change(o);
    error.clear();
    EXPECT_FALSE(o.isValid(&error)) << field;
    EXPECT_EQ(error.rfind(std::string(field) + ": ", 0), 0U) << error;
  };
  fails([](MppiOptions& o) { o.samples = 0; }, "samples");
  fails([](MppiOptions& o) { o.iterations = -1; }, "iterations");
  fails([](MppiOptions& o) { o.sigma = -1.0; }, "sigma");
  fails([](MppiOptions& o) { o.lambda = 0.0; }, "lambda");
  fails([](MppiOptions& o) { o.prune_keep = 0.0; }, "prune_keep");
  fails([](MppiOptions& o) { o.prune_rounds = 0; }, "prune_rounds");
}

}  // namespace
}  // namespace dloplan
