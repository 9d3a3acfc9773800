#include "dloplan/planner/replan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "dloplan/control/rollout.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/stability.hpp"
#include "dloplan/problem/objective.hpp"

namespace dloplan {
namespace {

// A gently curved rope of 8 masses and one three-step sequence of short grasps.
PlanningTask threeStepTask() {
  PlanningTask task;
  task.material.bending_stiffness = 2e-4;
  Eigen::VectorXd angles(7);
  for (int e = 0; e < 7; ++e) angles(e) = 0.1 * e;
  task.nominal = polylineFromAngles(Eigen::Vector2d::Zero(), angles, Eigen::VectorXd::Constant(7, 0.02));
  task.target = task.nominal;
  task.target.row(1).array() += 0.01;
  task.sequences = {{GraspStep{{0}}, GraspStep{{6}}, GraspStep{{3}}}};
  task.duration = 0.05;
  task.ensemble = EnsembleOptions{1, 0.2, 3};
  task.validation_systems = 0;
  return task;
}

// Some control that moves every gripper: a few coefficients of each cubic.
Eigen::VectorXd someControl(const ControlSchedule& schedule) {
  Eigen::VectorXd theta(schedule.parameterCount());
  for (Eigen::Index i = 0; i < theta.size(); ++i)
    theta(i) = 0.05 * std::sin(1.7 * static_cast<double>(i) + 0.3);
  return theta;
}

// The task's nominal rope after the first step of someControl(), and the plan's remaining steps.
struct AfterFirstStep {
  explicit AfterFirstStep(const PlanningTask& task)
      : schedule(task.schedule(task.sequences[0])),
        theta(someControl(schedule)),
        at(stateAfterSteps(task.dynamics(), nominalSystem(task.material, task.rope()), schedule, theta, 1)),
        remaining(remainingSteps(schedule, theta, 1)) {}
  ControlSchedule schedule;
  Eigen::VectorXd theta;
  RodState at;
  RemainingPlan remaining;
};

TEST(Replan, RemainingStepsAreTheTailOfTheSequenceAndOfTheControls) {
  const PlanningTask task = threeStepTask();
  const ControlSchedule schedule = task.schedule(task.sequences[0]);
  const Eigen::VectorXd theta = someControl(schedule);
  const RemainingPlan all = remainingSteps(schedule, theta, 0);
  EXPECT_EQ(all.sequence, task.sequences[0]);
  EXPECT_EQ(all.theta, theta);
  const RemainingPlan two = remainingSteps(schedule, theta, 1);
  EXPECT_EQ(two.executed, 1);
  ASSERT_EQ(two.sequence.size(), 2U);
  EXPECT_EQ(two.sequence[0].points, std::vector<int>{6});
  const int offset = schedule.offset(1, 0, 0, 0);
  EXPECT_EQ(two.theta, theta.tail(theta.size() - offset));
  EXPECT_EQ(two.theta.size(), task.schedule(two.sequence).parameterCount());
}

TEST(Replan, FromTheExactStateTheRemainingPlanEndsWhereThePlanEnds) {
  const PlanningTask task = threeStepTask();
  const ControlSchedule schedule = task.schedule(task.sequences[0]);
  const Eigen::VectorXd theta = someControl(schedule);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const Dynamics dynamics = task.dynamics();
  const RolloutResult whole = simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta);
  ASSERT_FALSE(whole.diverged);
  for (int k = 1; k < 3; ++k) {
    const RodState at = stateAfterSteps(dynamics, nominal, schedule, theta, k);
    EXPECT_GT(at.v.norm(), 0.0);  // the rope is moving when a step ends
    const RemainingPlan remaining = remainingSteps(schedule, theta, k);
    // The observation is exact: positions and velocities, rest shape the task's; the replan at
    // the task's time step.
    ReplanOptions at_task_step;
    at_task_step.dt = -1.0;
    const PlanningTask next =
        replanningTask(task, NominalRope(at.x, task.nominal, at.v), remaining, at_task_step);
    ASSERT_EQ(next.sequences.size(), 1U);
    EXPECT_EQ(next.startingControl(0), remaining.theta);
    const RobustProblem problem = next.problem(next.sequences[0]);
    const RobustProblem::SystemResult r = problem.evaluateSystem(0, remaining.theta);
    EXPECT_LT((r.final_state.x - whole.final_state.x).cwiseAbs().maxCoeff(), 1e-12) << "after step " << k;
    // So the replan's terminal cost is the plan's.
    const Objective objective(task.weights, task.target, task.schedule_settings.dt);
    CostTerms plan_terms;
    objective.addTerminal(whole.final_state, plan_terms);
    EXPECT_NEAR(r.terms.goal, plan_terms.goal, 1e-12 * plan_terms.goal);
  }
}

TEST(Replan, ReplanningFromTheExactStateNeverRaisesTheRemainingCost) {
  const PlanningTask task = threeStepTask();
  const AfterFirstStep after(task);
  const RemainingPlan& remaining = after.remaining;
  const NominalRope observed(after.at.x, task.nominal, after.at.v);
  PlannerOptions options;
  options.refine.max_iterations = 5;
  const PlannerSummary summary = replan(task, observed, remaining, {}, options);
  ASSERT_TRUE(summary.hasResult());
  const SequenceOutcome& best = summary.best();
  EXPECT_FALSE(best.coarse);  // no search: Gauss–Newton from the plan's own controls
  const double warm =
      replanningTask(task, observed, remaining, {}).problem(remaining.sequence).cost(remaining.theta);
  EXPECT_DOUBLE_EQ(best.initial_cost, warm);
  EXPECT_LT(best.cost, warm);
}

TEST(Replan, TheRemainingPlanKeepsItsOwnTiming) {
  // A plan made with other pieces and another settle than the task's (a hand-written one).
  const PlanningTask task = threeStepTask();
  const ControlSchedule schedule(task.sequences[0], 0.04, 3, task.schedule_settings.dt, 0.01);
  const RemainingPlan remaining = remainingSteps(schedule, someControl(schedule), 2);
  const PlanningTask next = replanningTask(task, NominalRope(task.nominal), remaining, {});
  EXPECT_EQ(next.schedule_settings.pieces, 3);
  EXPECT_EQ(next.duration, 0.04);
  EXPECT_EQ(next.schedule_settings.settle, 0.01);
  EXPECT_EQ(next.schedule(next.sequences[0]).parameterCount(), remaining.theta.size());
  EXPECT_EQ(next.startingControl(0), remaining.theta);
}

// Steps of their own durations keep them: the remaining steps' schedule is the plan's tail, and
// a replan without search refines it with those durations. With search under a duration range
// the plan's own ending keeps its durations and the other endings are decided again.
TEST(Replan, TheRemainingStepsKeepTheirOwnDurations) {
  PlanningTask task = threeStepTask();
  const ControlSchedule schedule(task.sequences[0], std::vector<double>{0.03, 0.04, 0.06},
                                 task.schedule_settings.pieces, task.schedule_settings.dt);
  const Eigen::VectorXd theta = someControl(schedule);
  const RemainingPlan remaining = remainingSteps(schedule, theta, 1);
  EXPECT_EQ(remaining.durations, (std::vector<double>{0.04, 0.06}));
  const PlanningTask next = replanningTask(task, NominalRope(task.nominal), remaining, {});
  EXPECT_EQ(next.fixedDurations(0), remaining.durations);
  // The state after step 1 under the plan's own timing.
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const RodState after = stateAfterSteps(task.dynamics(), nominal, schedule, theta, 1);
  const ControlSchedule first({task.sequences[0][0]}, 0.03, task.schedule_settings.pieces,
                              task.schedule_settings.dt);
  EXPECT_EQ(after.x, simulateRollout(task.dynamics(), nominal.rod, nominal.initial, first,
                                     theta.head(first.parameterCount()))
                         .final_state.x);
  PlannerOptions options;
  options.mppi.iterations = 0;
  options.refine.max_iterations = 2;
  const PlannerSummary summary = replan(task, NominalRope(after.x), remaining, {}, options);
  ASSERT_TRUE(summary.hasResult());
  EXPECT_EQ(summary.best().durations, remaining.durations);

  task.sequences.push_back({GraspStep{{0}}, GraspStep{{3}}, GraspStep{{6}}});
  task.max_duration = 0.1;
  ReplanOptions search;
  search.search = true;
  options.mppi.iterations = 3;
  options.mppi.samples = 8;
  const PlannerSummary searched = replan(task, NominalRope(after.x), remaining, search, options);
  ASSERT_EQ(searched.sequences.size(), 2U);
  EXPECT_EQ(searched.sequences[0].durations, remaining.durations);
  const std::vector<double> levels = task.durationLevels();
  const double decided = searched.sequences[1].durations.front();
  EXPECT_NE(std::find(levels.begin(), levels.end(), decided), levels.end()) << decided;
}

// A replan may roll out at a multiple of the task's time step: the largest below 95 % of the
// observed rope's stable step that divides every remaining duration; the task's where none larger
// does or when asked. The plan it returns, run at the task's step, is better than the warm start.
TEST(Replan, RollsOutAtTheLargestStableMultipleOfTheTasksStep) {
  const PlanningTask task = threeStepTask();
  const double dt = task.schedule_settings.dt;
  const ControlSchedule schedule = task.schedule(task.sequences[0]);  // steps of 0.05 s: 50 dt
  const Eigen::VectorXd theta = someControl(schedule);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const RodState at = stateAfterSteps(task.dynamics(), nominal, schedule, theta, 1);
  const NominalRope observed(at.x, task.nominal);
  const RemainingPlan remaining = remainingSteps(schedule, theta, 1);
  const double stable = estimateStability(nominalSystem(task.material, observed).rod, at.x).max_dt;
  int expected = static_cast<int>(std::floor(ReplanOptions::kStableFraction * stable / dt));
  while (expected > 1 && 50 % expected != 0) --expected;
  ASSERT_GT(expected, 1) << "the test needs a rope stable at twice the task's step; stable " << stable;
  ReplanOptions automatic;
  automatic.dt = 0.0;
  EXPECT_DOUBLE_EQ(replanTimeStep(task, observed, remaining, automatic), expected * dt);
  EXPECT_DOUBLE_EQ(replanningTask(task, observed, remaining, automatic).schedule_settings.dt, expected * dt);
  EXPECT_DOUBLE_EQ(replanTimeStep(task, observed, remaining, {}), expected * dt);  // the default
  ReplanOptions at_task_step;
  at_task_step.dt = -1.0;
  EXPECT_EQ(replanTimeStep(task, observed, remaining, at_task_step), dt);
  ReplanOptions given;
  given.dt = 5e-3;
  EXPECT_EQ(replanTimeStep(task, observed, remaining, given), 5e-3);
  RemainingPlan prime = remaining;
  prime.durations = {0.053, 0.05};  // 53 steps: no multiple divides it
  EXPECT_EQ(replanTimeStep(task, observed, prime, automatic), dt);

  PlannerOptions options;
  options.refine.max_iterations = 5;
  const PlannerSummary summary = replan(task, observed, remaining, automatic, options);
  ASSERT_TRUE(summary.hasResult());
  const RobustProblem original =
      replanningTask(task, observed, remaining, at_task_step).problem(remaining.sequence);
  EXPECT_LT(original.cost(summary.best().theta), 0.9 * original.cost(remaining.theta));
}

// A replan's budget: at most 8 systems, 12 / K Gauss–Newton iterations for K remaining steps
// and no held-out systems or growth rounds without search; `thorough` keeps the task's.
TEST(Replan, HasABudgetOfItsOwnAndThoroughKeepsTheTasks) {
  PlanningTask task = threeStepTask();
  task.ensemble.systems = 12;
  task.refine_systems = 16;
  task.validation_systems = 6;
  const ControlSchedule schedule = task.schedule(task.sequences[0]);
  const RemainingPlan remaining = remainingSteps(schedule, someControl(schedule), 1);
  const NominalRope observed(task.nominal);
  const PlanningTask next = replanningTask(task, observed, remaining, {});
  EXPECT_EQ(next.ensemble.systems, 8);
  EXPECT_EQ(next.refine_systems, 8);
  EXPECT_EQ(next.validation_systems, 0);
  EXPECT_EQ(next.growth_rounds, 0);
  const PlanningTask thorough = replanningTask(task, observed, remaining, ReplanOptions::thorough({}));
  EXPECT_EQ(thorough.ensemble.systems, 12);
  EXPECT_EQ(thorough.refine_systems, 16);
  EXPECT_EQ(thorough.validation_systems, 6);
  EXPECT_EQ(thorough.growth_rounds, task.growth_rounds);
  EXPECT_EQ(thorough.schedule_settings.dt, task.schedule_settings.dt);
  ReplanOptions search;
  search.search = true;  // a search ranks on held-out systems
  EXPECT_EQ(replanningTask(task, observed, remaining, search).validation_systems, 6);
  task.ensemble.systems = 3;  // fewer than the budget: the task's
  task.refine_systems = 3;
  EXPECT_EQ(replanningTask(task, observed, remaining, {}).refine_systems, 3);

  PlannerOptions options;
  options.refine.max_iterations = 50;
  options.refine.gradient_tolerance = 1e-14;
  options.refine.function_tolerance = 0.0;
  const PlannerSummary summary = replan(task, observed, remaining, {}, options);
  ASSERT_TRUE(summary.hasResult());
  // 12 / K iterations for K remaining steps: 6 for the last two.
  EXPECT_EQ(summary.best().refine.iterations.size(), 6U) << summary.best().refine.briefReport();
}

// A replan step at which every start diverges falls back to the task's and says so; the
// plan's checks run at the task's step either way.
TEST(Replan, AStepThatDivergesFallsBackToTheTasks) {
  const PlanningTask task = threeStepTask();
  const AfterFirstStep after(task);
  const RemainingPlan& remaining = after.remaining;
  ReplanOptions coarse;
  coarse.dt = 2 * task.schedule_settings.dt;
  const NominalRope observed(after.at.x, task.nominal);
  EXPECT_EQ(replanningTask(task, observed, remaining, coarse).check_dt, task.schedule_settings.dt);
  EXPECT_EQ(replan(task, observed, remaining, coarse, PlannerOptions{}).dt, coarse.dt);
  // Controls no rollout survives, at any step: the replan tries the task's, and says so.
  RemainingPlan wild = remaining;
  wild.theta.setConstant(1e200);
  const PlannerSummary summary = replan(task, observed, wild, coarse, PlannerOptions{});
  EXPECT_EQ(summary.dt, task.schedule_settings.dt);
  ASSERT_FALSE(summary.warnings.empty());
  EXPECT_NE(summary.warnings.front().find("every start diverged"), std::string::npos)
      << summary.warnings.front();
}

TEST(Replan, SearchTriesEveryEndingOfTheTasksSequencesThePlansOwnFirst) {
  PlanningTask task = threeStepTask();
  task.sequences = {{GraspStep{{0}}, GraspStep{{6}}, GraspStep{{3}}},
                    {GraspStep{{6}}, GraspStep{{6}}, GraspStep{{3}}},
                    {GraspStep{{0}}, GraspStep{{3}}, GraspStep{{6}}},
                    {GraspStep{{0, 4}}}};
  const ControlSchedule schedule = task.schedule(task.sequences[0]);
  const RemainingPlan remaining = remainingSteps(schedule, someControl(schedule), 1);
  ReplanOptions options;
  options.search = true;
  const PlanningTask next = replanningTask(task, NominalRope(task.nominal), remaining, options);
  ASSERT_EQ(next.sequences.size(), 2U);  // [6][3] once, [3][6]; the one-step sequence is too short
  EXPECT_EQ(next.sequences[0], remaining.sequence);
  EXPECT_EQ(next.sequences[1][0].points, std::vector<int>{3});
  EXPECT_EQ(next.startingControl(0), remaining.theta);
  EXPECT_EQ(next.startingControl(1),
            Eigen::VectorXd::Zero(task.schedule(next.sequences[1]).parameterCount()));
  // The ensemble around the observation has the replan's σ (the camera's uncertainty), or the
  // task's when asked.
  EXPECT_EQ(next.ensemble.perturbation_std, 0.05);
  options.perturbation_std = -1.0;
  EXPECT_EQ(replanningTask(task, NominalRope(task.nominal), remaining, options).ensemble.perturbation_std,
            0.2);
}

TEST(Replan, ObservationIsResampledFlippedRebuiltAndKeepsTheRopesLength) {
  const PlanningTask task = threeStepTask();
  const double rest_length = 0.02;
  // The camera sees the rope as 29 points along it, listed from the other end.
  const Eigen::Matrix2Xd seen = resampleByArcLength(task.nominal, 29).rowwise().reverse();
  RopeObservation observation;
  observation.points = seen;
  const ObservedRope observed = observeRope(observation, task.nominal, task.nominal, rest_length);
  EXPECT_TRUE(observed.flipped);
  ASSERT_EQ(observed.rope.shape.cols(), 8);
  for (int e = 0; e < 7; ++e) {
    EXPECT_NEAR((observed.rope.shape.col(e + 1) - observed.rope.shape.col(e)).norm(), rest_length, 1e-12);
  }
  // Resampling a polyline's points between its corners cuts them by well under a millimetre.
  EXPECT_LT(observed.rms_to_expected, 5e-4);
  EXPECT_EQ(observed.rope.rest, task.nominal);
  EXPECT_EQ(observed.rope.velocity.size(), 0);  // one frame: at rest
  // Listed the right way round it is not flipped and lies at the same place.
  observation.points = seen.rowwise().reverse();
  const ObservedRope straight = observeRope(observation, task.nominal, task.nominal, rest_length);
  EXPECT_FALSE(straight.flipped);
  EXPECT_LT((straight.rope.shape - observed.rope.shape).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Replan, VelocityFromAnEarlierFrameOfARopeSlidingSideways) {
  const PlanningTask task = threeStepTask();
  RopeObservation observation;
  observation.points = task.nominal;
  Eigen::Matrix2Xd before = task.nominal;
  before.row(1).array() -= 0.003;                            // 3 mm lower 1/30 s earlier: 0.09 m/s upwards
  observation.previous = before.rowwise().reverse().eval();  // listed from the other end
  observation.seconds_before = 1.0 / 30.0;
  const ObservedRope observed = observeRope(observation, task.nominal, task.nominal, 0.02);
  ASSERT_EQ(observed.rope.velocity.cols(), 8);
  EXPECT_LT((observed.rope.velocity.row(0)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((observed.rope.velocity.row(1).array() - 0.09).abs().maxCoeff(), 1e-9);
  const RodSystem system = nominalSystem(task.material, observed.rope);
  EXPECT_EQ(system.initial.v, observed.rope.velocity);
}

TEST(Replan, PerturbedCopiesOfAMovedRopeKeepItsStrain) {
  // A rope that rests straight but lies bent: every copy is bent against its own rest shape by
  // the same turning angles, since shape and rest shape get the same edge-angle offsets.
  PlanningTask task = threeStepTask();
  task.rest = polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Zero(7),
                                 Eigen::VectorXd::Constant(7, 0.02));
  const std::vector<RodSystem> systems =
      makeEnsemble(task.material, task.rope(), EnsembleOptions{6, 0.2, 9}, EnsemblePurpose::kOptimization);
  const auto turning = [](const Eigen::Matrix2Xd& x) {
    const Eigen::VectorXd a = edgeAngles(x);
    return Eigen::VectorXd(a.tail(a.size() - 1) - a.head(a.size() - 1));
  };
  const Eigen::VectorXd strain = turning(task.nominal) - turning(task.rest);
  for (const RodSystem& s : systems) {
    // The rest curvature is 2 tan(φ̄/2) of the copy's rest turning angles.
    Eigen::VectorXd rest_turning(6);
    for (int i = 0; i < 6; ++i) rest_turning(i) = 2.0 * std::atan(0.5 * s.rod.restCurvature()(i));
    EXPECT_LT((turning(s.initial.x) - rest_turning - strain).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((s.rod.restLengths().array() - 0.02).abs().maxCoeff(), 1e-15);
  }
  EXPECT_GT((systems[1].initial.x - systems[0].initial.x).norm(), 1e-3);  // perturbed at all
}

}  // namespace
}  // namespace dloplan
