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
  options.early_fraction = 0.0;  // every iteration on the whole ensemble, unless a test says so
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
  EXPECT_LT((schedule.parametrization().project(mean) - mean).norm(), 1e-12 * mean.norm());
  const Eigen::VectorXd& best = solver.best();
  ASSERT_GT(best.norm(), 0.0);
  EXPECT_LT((schedule.parametrization().project(best) - best).norm(), 1e-6 * best.norm());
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
  EXPECT_EQ(whole.termination, Termination::kCompleted);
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
  EXPECT_EQ(solver.summary().termination, Termination::kInterrupted);
  stop = false;
  solver.run(12);  // going on after a stop
  EXPECT_EQ(solver.iterationsDone(), 12);
  EXPECT_EQ(solver.summary().termination, Termination::kCompleted);

  MppiSolver counted(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2,
                     {0, TerminationCondition::iterations(2) || TerminationCondition::timeLimit(1e9)});
  counted.run(12);
  EXPECT_EQ(counted.iterationsDone(), 3);  // the first, then two checks that go on
  EXPECT_EQ(counted.summary().termination, Termination::kIterationLimit);

  MppiSolver timed(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), smallOptions(), 3, 2,
                   {0, TerminationCondition::interrupt(nullptr) || TerminationCondition::timeLimit(1e-9)});
  timed.run(12);
  EXPECT_EQ(timed.iterationsDone(), 1);
  EXPECT_EQ(timed.summary().termination, Termination::kTimeLimit);
}

// Fewer systems in the early iterations: those iterations are an MPPI run on the first systems
// alone (the same noise, so the same means), and from the first full iteration on the best is
// over the whole ensemble, so the returned control's cost is the whole ensemble's.
TEST(Mppi, EarlyIterationsRunOnTheFirstSystemsAndTheBestIsOverTheWholeEnsemble) {
  const RobustProblem problem = test::dragProblem({.systems = 4, .duration = 0.1});
  const BatchRollout rollout(problem);
  MppiOptions options = smallOptions();
  options.early_fraction = 0.5;
  options.early_systems = 2;
  ASSERT_EQ(options.earlyIterations(), 6);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(problem.parameterCount());
  const MppiSummary summary = runMppi(rollout, theta, options, 7, 0);
  EXPECT_EQ(summary.early_iterations, 6);
  EXPECT_EQ(summary.early_systems, 2);
  // The starting control's cost is the whole ensemble's (one more rollout per system).
  Eigen::VectorXd zero_cost;
  rollout.evaluate(Eigen::MatrixXf::Zero(problem.parameterCount(), 1), zero_cost);
  EXPECT_EQ(summary.initial_cost, zero_cost(0));
  EXPECT_EQ(summary.mass_steps,
            32 * (6.0 * rollout.massStepsPerSample(2) + 6.0 * rollout.massStepsPerSample()) +
                rollout.massStepsPerSample());

  // The early part is a run on a problem of the first two systems.
  const std::vector<RodSystem> first(problem.systems().begin(), problem.systems().begin() + 2);
  const RobustProblem pair(first, problem.schedule(), problem.objective(), problem.integrator());
  const BatchRollout pair_rollout(pair);
  const MppiOptions plain = smallOptions();
  MppiSolver early(pair_rollout, Eigen::VectorXd::Zero(problem.parameterCount()), plain, 7, 0);
  early.run(6);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(summary.best_cost[static_cast<std::size_t>(i)],
              early.summary().best_cost[static_cast<std::size_t>(i)]);
    EXPECT_EQ(summary.mean_cost[static_cast<std::size_t>(i)],
              early.summary().mean_cost[static_cast<std::size_t>(i)]);
  }
  // Then the whole ensemble, from that mean: the first full iteration's noiseless sample is it.
  Eigen::VectorXd mean_cost;
  rollout.evaluate(early.theta().cast<float>(), mean_cost);
  EXPECT_EQ(summary.mean_cost[6], mean_cost(0));
  EXPECT_LE(summary.best_cost[6], mean_cost(0));
  Eigen::VectorXd best_cost;
  rollout.evaluate(theta.cast<float>(), best_cost);
  EXPECT_EQ(best_cost(0), summary.final_cost);
  Eigen::VectorXd reference = Eigen::VectorXd::Zero(problem.parameterCount());
  const MppiSummary on_all = runMppi(rollout, reference, plain, 7, 0);
  EXPECT_NE(summary.final_cost, on_all.final_cost);

  // Paused across the switch and resumed elsewhere, as the planner's rounds and processes do.
  MppiSolver paused(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), options, 7, 0);
  paused.run(4);
  const BatchRollout other(problem);
  MppiSolver resumed(other, paused.state(), paused.summary(), options, 7, 0, {.threads = 1, .stop = {}});
  resumed.run(8);
  resumed.run(12);
  EXPECT_EQ(resumed.best(), theta);
  EXPECT_EQ(resumed.summary().best_cost, summary.best_cost);
  EXPECT_EQ(resumed.summary().early_iterations, 6);
  // Paused exactly at the switch: the run is still ranked by its best's whole-ensemble cost,
  // and the reset happens as the first step of the next call.
  MppiSolver at_switch(rollout, Eigen::VectorXd::Zero(problem.parameterCount()), options, 7, 0);
  at_switch.run(6);
  Eigen::VectorXd early_best_cost;
  rollout.evaluate(at_switch.best().cast<float>(), early_best_cost);
  EXPECT_EQ(at_switch.summary().final_cost, early_best_cost(0));
  EXPECT_NE(at_switch.summary().final_cost, at_switch.summary().best_cost.back());  // 2 systems' cost
  MppiSolver from_switch(other, at_switch.state(), at_switch.summary(), options, 7, 0);
  from_switch.run(12);
  EXPECT_EQ(from_switch.best(), theta);
  EXPECT_EQ(from_switch.summary().best_cost, summary.best_cost);
  EXPECT_EQ(from_switch.summary().final_cost, summary.final_cost);

  // No early iterations when the early systems are the whole ensemble, or with one iteration.
  options.early_systems = 4;
  Eigen::VectorXd whole = Eigen::VectorXd::Zero(problem.parameterCount());
  EXPECT_EQ(runMppi(rollout, whole, options, 7, 0).early_iterations, 0);
  EXPECT_EQ(whole, reference);
  options.early_fraction = 1.0;
  options.iterations = 1;
  EXPECT_EQ(options.earlyIterations(), 0);
  options.iterations = 12;
  EXPECT_EQ(options.earlyIterations(), 11);  // the last iteration is always on the whole ensemble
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
  fails([](MppiOptions& o) { o.early_fraction = -0.1; }, "early_fraction");
  fails([](MppiOptions& o) { o.early_fraction = 1.5; }, "early_fraction");
  fails([](MppiOptions& o) { o.early_systems = 0; }, "early_systems");
}

}  // namespace
}  // namespace dloplan
