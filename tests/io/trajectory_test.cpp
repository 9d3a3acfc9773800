#include "dloplan/io/trajectory.hpp"

#include <gtest/gtest.h>

#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace dloplan {
namespace {

RodSystem straightRope() {
  return restingSystem(RodMaterial{}, polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Zero(9),
                                                         Eigen::VectorXd::Constant(9, 0.02)));
}

TEST(Trajectory, RecordsEveryKthFrameAndAlwaysTheFirstAndLast) {
  const RodSystem rope = straightRope();
  const ControlSchedule schedule({GraspStep{{0}}}, 0.105, 1, 1e-3);
  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(schedule.parameterCount(), 0.01);
  const Trajectory t = recordTrajectory(SymplecticEuler(1e-3), rope.rod, rope.initial, schedule, theta, 10);
  ASSERT_EQ(t.frames.size(), 12U);  // 0, 10, …, 100 and 105
  EXPECT_DOUBLE_EQ(t.frames.back().time, 0.105);
  EXPECT_EQ(t.frames.front().positions, rope.initial.x);
  EXPECT_EQ(t.frames[1].grippers.size(), 1U);
  EXPECT_FALSE(t.diverged);
}

TEST(Trajectory, DivergedRolloutEndsOnItsLastFiniteFrame) {
  const RodSystem rope = straightRope();
  const ControlSchedule schedule({GraspStep{{0}}}, 1.0, 1, 1e-3);
  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(schedule.parameterCount(), 1e150);
  const Trajectory t = recordTrajectory(SymplecticEuler(1e-3), rope.rod, rope.initial, schedule, theta, 100);
  EXPECT_TRUE(t.diverged);
  ASSERT_EQ(t.frames.size(), 2U);  // the initial frame and the last finite one
  EXPECT_GT(t.frames.back().time, 0.0);
  EXPECT_LT(t.frames.back().time, 0.1);
  EXPECT_TRUE(t.frames.back().positions.allFinite());
}

}  // namespace
}  // namespace dloplan
