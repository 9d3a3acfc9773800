#include "dloplan/problem/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dloplan/model/polyline.hpp"

namespace dloplan {
namespace {

Eigen::Matrix2Xd straightRope() {
  return polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Zero(19),
                            Eigen::VectorXd::Constant(19, 0.02));
}

// A rope at rest under a zero control stays where it lies, so every system's final shape is
// its initial shape: the statistics are known exactly.
struct Resting {
  ControlSchedule schedule{{GraspStep{{0}}}, 0.01, 1, 1e-3};
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  Dynamics dynamics = SymplecticEuler(1e-3);
};

TEST(Evaluation, RmsAndSuccessOfRopesShiftedByKnownDistances) {
  const Resting r;
  const Eigen::Matrix2Xd target = straightRope();
  // Ten ropes translated by 1, 2, ..., 10 mm: RMS distance exactly that.
  std::vector<RodSystem> systems;
  for (int k = 1; k <= 10; ++k) {
    const Eigen::Matrix2Xd shape = target.colwise() + Eigen::Vector2d(0.6e-3 * k, 0.8e-3 * k);
    systems.push_back(restingSystem(RodMaterial{}, shape));
  }
  const EvaluationResult e = evaluateSystems(r.dynamics, systems, target, 100.0, r.schedule, r.theta, 0.0055);
  ASSERT_EQ(e.systems, 10);
  for (int k = 1; k <= 10; ++k) {
    EXPECT_NEAR(e.rms[static_cast<std::size_t>(k - 1)], 1e-3 * k, 1e-12);
    EXPECT_NEAR(e.terminal_costs[static_cast<std::size_t>(k - 1)], 100.0 * 20 * 1e-6 * k * k, 1e-12);
  }
  EXPECT_DOUBLE_EQ(e.success_rate, 0.5);  // 1..5 mm are within 5.5 mm
  EXPECT_NEAR(e.median_rms, 5.5e-3, 1e-12);
  EXPECT_NEAR(e.p90_rms, 9.1e-3, 1e-12);  // linear between the 9th and 10th: 9 + 0.1
  EXPECT_NEAR(e.max_rms, 10e-3, 1e-12);
  EXPECT_NEAR(e.mean_rms, 5.5e-3, 1e-12);
  EXPECT_NEAR(e.mean_terminal_cost, 100.0 * 20 * 1e-6 * 38.5, 1e-12);
}

TEST(Evaluation, ADivergedRopeFailsAndIsLeftOutOfTheStatistics) {
  const Resting r;
  const Eigen::Matrix2Xd target = straightRope();
  std::vector<RodSystem> systems{restingSystem(RodMaterial{}, target)};
  // A rope with a collapsed edge has no defined bending force: its rollout is not finite.
  Eigen::Matrix2Xd broken = target;
  broken.col(5) = broken.col(4);
  RodSystem bad = restingSystem(RodMaterial{}, target);
  bad.initial.x = broken;
  systems.push_back(bad);
  const EvaluationResult e = evaluateSystems(r.dynamics, systems, target, 100.0, r.schedule, r.theta, 0.01);
  ASSERT_EQ(e.diverged, 1);
  EXPECT_TRUE(std::isinf(e.rms[1]));
  EXPECT_DOUBLE_EQ(e.success_rate, 0.5);  // over all systems: the diverged one failed
  EXPECT_EQ(e.max_rms, 0.0);              // over the others
  EXPECT_EQ(e.mean_terminal_cost, 0.0);
}

TEST(Evaluation, SweepEvaluatesEveryScaleOnNewRopesAndGrowsWithIt) {
  const Resting r;
  const Eigen::Matrix2Xd target = straightRope();
  EvaluationOptions options;
  options.systems = EnsembleOptions{16, 0.2, 3};
  options.systems.placement = Placement::kRigidFit;
  options.tolerance = 0.002;
  const std::vector<SweepPoint> sweep = evaluateSweep(r.dynamics, RodMaterial{}, target, target, 100.0,
                                                      r.schedule, r.theta, options, kDefaultSweep);
  ASSERT_EQ(sweep.size(), 5U);
  for (std::size_t k = 0; k < sweep.size(); ++k) {
    EXPECT_EQ(sweep[k].perturbation_std, kDefaultSweep[k]);
    EXPECT_EQ(sweep[k].result.systems, 16);
    // A resting rope ends in its own perturbed shape: RMS of order σ times the rope's length.
    EXPECT_GT(sweep[k].result.median_rms, 0.0);
    if (k > 0) {
      EXPECT_GT(sweep[k].result.mean_terminal_cost, sweep[k - 1].result.mean_terminal_cost);
    }
  }
  EXPECT_EQ(sweep[0].result.success_rate, 1.0);
  EXPECT_LT(sweep[4].result.success_rate, 1.0);
  // The same as one evaluation at that scale.
  EvaluationOptions at = options;
  at.systems.perturbation_std = 1e-2;
  const EvaluationResult one =
      evaluateControl(r.dynamics, RodMaterial{}, target, target, 100.0, r.schedule, r.theta, at);
  EXPECT_EQ(one.terminal_costs, sweep[2].result.terminal_costs);
}

TEST(Evaluation, ResultDoesNotDependOnThreads) {
  const Resting r;
  const Eigen::Matrix2Xd target = straightRope();
  EvaluationOptions options;
  options.systems = EnsembleOptions{9, 0.1, 5};
  options.systems.bending_std = options.systems.friction_std = 0.2;
  options.threads = 1;
  const EvaluationResult one =
      evaluateControl(r.dynamics, RodMaterial{}, target, target, 100.0, r.schedule, r.theta, options);
  options.threads = 2;
  const EvaluationResult two =
      evaluateControl(r.dynamics, RodMaterial{}, target, target, 100.0, r.schedule, r.theta, options);
  EXPECT_EQ(one.rms, two.rms);
  EXPECT_EQ(one.mean_terminal_cost, two.mean_terminal_cost);
  EXPECT_EQ(one.p90_rms, two.p90_rms);
}

}  // namespace
}  // namespace dloplan
