#include "dloplan/mppi/batch_rollout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "dloplan/control/rollout.hpp"
#include "dloplan/io/task.hpp"

namespace dloplan {
namespace {

// The paper's setting: S task, 8 systems, 3 grasps (of 1 s unless `duration` says otherwise)
// at Δt = 1 ms.
RobustProblem paperProblem(double duration = 1.0) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  PlanningTask planning = task.planningTask();
  planning.duration = duration;
  return planning.problem({GraspStep{{0}}, GraspStep{{18}}, GraspStep{{6}}});
}

// Random smooth controls: gripper speeds of a few cm/s, turning rates of a fraction of a rad/s.
Eigen::MatrixXf randomControls(const ControlSchedule& schedule, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> normal;
  Eigen::MatrixXf thetas(schedule.parameterCount(), count);
  for (int k = 0; k < count; ++k) {
    for (int step = 0; step < schedule.numSteps(); ++step) {
      for (int g = 0; g < schedule.numGrippers(step); ++g) {
        for (int c = 0; c < 3; ++c) {
          const float scale = c < 2 ? 0.05F : 0.3F;
          for (int j = 0; j < schedule.pieces(); ++j) {
            for (int a = 0; a < 4; ++a)
              thetas(schedule.offset(step, g, c, j) + a, k) = scale * normal(rng) / (1.0F + a);
          }
        }
      }
    }
  }
  return thetas;
}

// Over a short horizon (3 × 20 ms) the float32 kernel reproduces the double reference to float
// precision, state and cost. (Over the full 3 s random pushes of the floppy pearl band are
// chaotic: the double reference itself, started 1e-8 m off, ends up to 2 % of the rope's length
// away, so there the comparison measures the dynamics, not the kernel; docs/results.md.)
TEST(BatchRollout, Float32MatchesTheDoubleReference) {
  const RobustProblem problem = paperProblem(0.02);
  const BatchRollout batch(problem);
  const int samples = 24;
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), samples, 1);
  std::vector<Eigen::Matrix2Xd> positions;
  batch.finalPositions(thetas, positions);
  Eigen::VectorXd costs;
  batch.evaluate(thetas, costs);

  const double length = problem.systems().front().rod.length();
  std::vector<double> errors;
  double worst_cost_error = 0.0;
  for (int k = 0; k < samples; ++k) {
    const Eigen::VectorXd theta = thetas.col(k).cast<double>();
    for (int i = 0; i < problem.numSystems(); ++i) {
      const RodSystem& s = problem.systems()[static_cast<std::size_t>(i)];
      const RolloutResult ref =
          simulateRollout(problem.integrator(), s.rod, s.initial, problem.schedule(), theta);
      ASSERT_FALSE(ref.diverged);
      const Eigen::Matrix2Xd& x = positions[static_cast<std::size_t>(k * problem.numSystems() + i)];
      errors.push_back((x - ref.final_state.x).colwise().norm().maxCoeff() / length);
    }
    const double reference = problem.cost(theta);
    worst_cost_error = std::max(worst_cost_error, std::abs(costs(k) - reference) / reference);
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  const double p99 = errors[errors.size() * 99 / 100];
  RecordProperty("median_relative_error", std::to_string(median));
  RecordProperty("p99_relative_error", std::to_string(p99));
  EXPECT_LT(median, 1e-6);
  EXPECT_LT(errors.back(), 2e-6);
  EXPECT_LT(worst_cost_error, 1e-5);
}

TEST(BatchRollout, SameCostsOnOneAndTwoThreadsAndForAnyBatchSplit) {
  const RobustProblem problem = paperProblem();
  const BatchRollout batch(problem);
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), 5, 2);  // 40 lanes: a partial block
  Eigen::VectorXd one;
  Eigen::VectorXd two;
  batch.evaluate(thetas, one, 1);
  batch.evaluate(thetas, two, 2);
  EXPECT_EQ(one, two);
  Eigen::VectorXd single;
  batch.evaluate(thetas.col(3), single, 1);
  EXPECT_EQ(single(0), one(3));
}

TEST(BatchRollout, PortableAndAvx512BuildsAgree) {
  if (!BatchRollout::cpuHasAvx512()) GTEST_SKIP() << "this CPU has no AVX-512";
  const RobustProblem problem = paperProblem();
  const BatchRollout portable(problem, BatchRollout::Kernel::kPortable);
  const BatchRollout wide(problem, BatchRollout::Kernel::kAvx512);
  EXPECT_STREQ(portable.kernelName(), "portable");
  EXPECT_STREQ(wide.kernelName(), "avx512");
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), 4, 5);
  Eigen::VectorXd a;
  Eigen::VectorXd b;
  portable.evaluate(thetas, a);
  wide.evaluate(thetas, b);
  // Lane-wise the same IEEE operations; only the register width differs.
  for (Eigen::Index k = 0; k < a.size(); ++k) EXPECT_NEAR(a(k), b(k), 1e-9 * a(k));
}

TEST(BatchRollout, DivergedRolloutCostsInfinityAndDoesNotTouchOthers) {
  const RobustProblem problem = paperProblem();
  const BatchRollout batch(problem);
  Eigen::MatrixXf thetas = randomControls(problem.schedule(), 3, 3);
  thetas.col(1).setConstant(1e30F);
  Eigen::VectorXd costs;
  batch.evaluate(thetas, costs);
  EXPECT_EQ(costs(1), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isfinite(costs(0)));
  EXPECT_TRUE(std::isfinite(costs(2)));
  Eigen::VectorXd alone;
  batch.evaluate(thetas.col(0), alone);
  EXPECT_EQ(alone(0), costs(0));
}

}  // namespace
}  // namespace dloplan
