#include "dloplan/app/requests.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "dloplan/common/error.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/planner/memory.hpp"
#include "dloplan/planner/replan.hpp"

namespace dloplan {
namespace {

const std::string kSource = DLOPLAN_SOURCE_DIR;

// The field an InputError names, or "" when `f` accepts.
std::string refusedField(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.field();
  }
  return "";
}

TEST(Requests, TheDefaultsAreValid) {
  EXPECT_EQ(refusedField([] { PlanRequest{}.validate(); }), "");
  EXPECT_EQ(refusedField([] { ReplanRequest{}.validate(); }), "");
  EXPECT_EQ(refusedField([] { SimulateRequest{}.validate(); }), "");
  EXPECT_EQ(refusedField([] { EvaluateRequest{}.validate(); }), "");
  EXPECT_EQ(refusedField([] { ExportRequest{}.validate(); }), "");
  CalibrateRequest calibrate;
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "trials");  // a trial is needed
  calibrate.trials = {"trial.json"};
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "");
}

// Each option out of its range is refused naming it, the edges of the ranges accepted.
TEST(Requests, EachOptionOutOfItsRangeIsRefusedNamingIt) {
  const auto plan = [](auto change) {
    return refusedField([&] {
      PlanRequest r;
      change(r);
      r.validate();
    });
  };
  EXPECT_EQ(plan([](PlanRequest& r) { r.seed = kMaxSeed; }), "");
  EXPECT_EQ(plan([](PlanRequest& r) { r.seed = kMaxSeed + 1; }), "seed");
  EXPECT_EQ(plan([](PlanRequest& r) { r.time_limit = 0.0; }), "time_limit");
  EXPECT_EQ(plan([](PlanRequest& r) { r.time_limit = std::nan(""); }), "time_limit");
  EXPECT_EQ(plan([](PlanRequest& r) { r.threads = 1024; }), "");
  EXPECT_EQ(plan([](PlanRequest& r) { r.threads = 1025; }), "threads");
  EXPECT_EQ(plan([](PlanRequest& r) { r.threads = -1; }), "threads");

  const auto evaluate = [](auto change) {
    return refusedField([&] {
      EvaluateRequest r;
      change(r);
      r.validate();
    });
  };
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.systems = 0; }), "systems");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.systems = 100001; }), "systems");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.perturbation_std = -0.1; }), "perturbation_std");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.perturbation_std = 0.0; }), "");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.material_std = 2.5; }), "material_std");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.placement = "nearest"; }), "placement");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.placement = "from_start"; }), "");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.tolerance = 0.0; }), "tolerance");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.tolerance = std::numeric_limits<double>::infinity(); }),
            "tolerance");
  EXPECT_EQ(evaluate([](EvaluateRequest& r) { r.seed = kMaxSeed + 1; }), "seed");

  ReplanRequest replan;
  replan.perturbation_std = 4.0;
  EXPECT_EQ(refusedField([&] { replan.validate(); }), "perturbation_std");
  replan.perturbation_std.reset();
  replan.run.time_limit = -1.0;
  EXPECT_EQ(refusedField([&] { replan.validate(); }), "time_limit");

  EXPECT_EQ(refusedField([] { SimulateRequest{0}.validate(); }), "every");
  EXPECT_EQ(refusedField([] { ExportRequest{0.0}.validate(); }), "rate");
  EXPECT_EQ(refusedField([] { ExportRequest{-std::numeric_limits<double>::infinity()}.validate(); }), "rate");

  CalibrateRequest calibrate;
  calibrate.trials = {"trial.json"};
  calibrate.fit = {"friction", "friction"};
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "fit");
  calibrate.fit = {"stiffness"};
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "fit");
  calibrate.fit = {};
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "fit");
  calibrate.fit = {"friction"};
  calibrate.noise = 1.0;
  EXPECT_EQ(refusedField([&] { calibrate.validate(); }), "noise");
}

// An earlier frame whose time before gives a speed no rope on a table has is refused naming
// "previous" (it used to run and end as "every rollout diverged"); 1 cm in a second replans.
TEST(Requests, AnEarlierFrameWithImpossibleSpeedsIsRefusedNamingPrevious) {
  const Task task = loadTask(kSource + "/examples/s_shape.json");
  const Plan plan = loadPlan(kSource + "/examples/plans/s_shape_hand.json");
  const double length = task.rest_length * (task.num_masses - 1);
  ReplanRequest request;
  request.after = 1;
  request.observation = loadObservation(kSource + "/examples/closed_loop/s_shape_after_step_1.json", length);
  request.observation.previous = request.observation.points.colwise() + Eigen::Vector2d(0.01, 0.0);
  request.observation.seconds_before = 1e-4;  // 100 m/s
  try {
    (void)prepareReplan(task, plan, request);
    ADD_FAILURE() << "accepted 100 m/s";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "previous");
    EXPECT_NE(e.problem().find("100 m/s"), std::string::npos) << e.what();
  }
  request.observation.seconds_before = 1.0;
  const PreparedReplan prepared = prepareReplan(task, plan, request);
  EXPECT_NEAR(prepared.observed.rope.velocity.colwise().norm().maxCoeff(), 0.01, 0.005);
  EXPECT_EQ(prepared.stats.velocity, "from the earlier frame");
  EXPECT_EQ(prepared.next.sequences.size(), 1U);
  request.after = 3;  // the hand plan has 3 steps
  EXPECT_EQ(refusedField([&] { (void)prepareReplan(task, plan, request); }), "after");
}

// A replan's memory estimate is that of the replan's own budget (no MPPI without search, the kept
// Hessian part), not the task's.
TEST(Requests, AReplansMemoryEstimateIsThatOfItsBudget) {
  const Task task = loadTask(kSource + "/examples/s_shape.json");
  const Plan plan = loadPlan(kSource + "/examples/plans/s_shape_hand.json");
  ReplanRequest request;
  request.after = 1;
  request.observation = loadObservation(kSource + "/examples/closed_loop/s_shape_after_step_1.json",
                                        task.rest_length * (task.num_masses - 1));
  request.run.threads = 1;
  const PreparedReplan prepared = prepareReplan(task, plan, request);
  const PlannerOptions options = task.plannerOptions(1);
  const PlannerOptions budget = replanPlannerOptions(options, prepared.remaining, prepared.options);
  EXPECT_EQ(budget.mppi.iterations, 0);
  EXPECT_EQ(budget.refine.max_iterations, 6);  // 12 / 2 remaining steps
  EXPECT_EQ(budget.refine.step_hessian_interval, 4);
  const PlanOutcome outcome = runReplan(prepared, PlanControl{});
  ASSERT_TRUE(outcome.hasResult()) << outcome.error;
  EXPECT_EQ(outcome.memory.bytes, estimatePlanMemory(prepared.next, budget).bytes);
  EXPECT_NE(outcome.memory.bytes, estimatePlanMemory(prepared.next, options).bytes);
  for (const auto& part : outcome.memory.parts) EXPECT_NE(part.what, "MPPI samples");
}

// The outcome of a plain rollout: a result, no warnings, and the trajectory of the plan's steps.
TEST(Requests, SimulateAndExportGiveTheirResultWithoutWarningsOnTheHandPlan) {
  const Task task = loadTask(kSource + "/examples/s_shape.json");
  const Plan plan = loadPlan(kSource + "/examples/plans/s_shape_hand.json");
  const SimulateOutcome simulated = runSimulate(task, plan, SimulateRequest{100});
  EXPECT_TRUE(simulated.hasResult());
  EXPECT_EQ(simulated.status, CommandStatus::kDone);
  EXPECT_TRUE(simulated.warnings.empty());
  EXPECT_NEAR(simulated.trajectory.frames.back().time, plan.schedule(task).finalTime(), 1e-9);
  const ExportOutcome exported = runExport(task, plan, ExportRequest{});
  EXPECT_TRUE(exported.hasResult());
  EXPECT_TRUE(exported.warnings.empty());
  EXPECT_DOUBLE_EQ(exported.exported.rate, 100.0);
}

}  // namespace
}  // namespace dloplan
