#include "dloplan/control/schedule.hpp"

#include <gtest/gtest.h>

#include "dloplan/common/error.hpp"

namespace dloplan {
namespace {

TEST(Schedule, MapsTimeStepsToGraspStepsPiecesAndLocalTime) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 12}}, GraspStep{{18}}};
  const ControlSchedule schedule(sequence, 1.0, 4, 1e-3, 0.25);
  EXPECT_EQ(schedule.stepLength(0), 1000);
  EXPECT_EQ(schedule.stepStart(2), 2000);
  EXPECT_EQ(schedule.numTimeSteps(), 3250);
  EXPECT_DOUBLE_EQ(schedule.finalTime(), 3.25);
  EXPECT_EQ(schedule.parameterCount(), (1 + 2 + 1) * 3 * 4 * 4);

  // τ = 0.6 s into step 1: piece ⌊0.6·4⌋ = 2, s = 0.4.
  const auto instant = schedule.at(1600);
  EXPECT_EQ(instant.step, 1);
  EXPECT_EQ(instant.piece, 2);
  EXPECT_NEAR(instant.s, 0.4, 1e-15);
  // Piece boundaries are exact: τ = 0.25 s starts piece 1 at s = 0.
  EXPECT_EQ(schedule.at(250).piece, 1);
  EXPECT_EQ(schedule.at(250).s, 0.0);
  EXPECT_EQ(schedule.at(999).step, 0);
  EXPECT_EQ(schedule.at(1000).step, 1);
  EXPECT_EQ(schedule.at(3000).step, -1);  // settling
  EXPECT_EQ(schedule.at(3249).step, -1);
}

TEST(Schedule, OffsetsFollowThePlanFilesOrder) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 12}}};
  const ControlSchedule schedule(sequence, 0.5, 2, 1e-3);
  // [step][gripper][channel][piece][a0..a3]
  EXPECT_EQ(schedule.offset(0, 0, 0, 0), 0);
  EXPECT_EQ(schedule.offset(0, 0, 0, 1), 4);
  EXPECT_EQ(schedule.offset(0, 0, 1, 0), 8);
  EXPECT_EQ(schedule.offset(0, 0, 2, 1), 20);
  EXPECT_EQ(schedule.offset(1, 0, 0, 0), 24);
  EXPECT_EQ(schedule.offset(1, 1, 0, 0), 48);
  EXPECT_EQ(schedule.parameterCount(), 72);
}

// The twist of gripper g, channel c in step k at local piece coordinate s of piece j, straight
// from the coefficients (s = 1: the piece's end).
double cubicAt(const ControlSchedule& schedule, const Eigen::VectorXd& theta, int k, int g, int c, int j,
               double s) {
  const double* a = theta.data() + schedule.offset(k, g, c, j);
  return a[0] + s * (a[1] + s * (a[2] + s * a[3]));
}

TEST(Schedule, FromRestControlsStartAndEndEveryStepAtRestWithoutJumps) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 12}}};
  for (const int pieces : {1, 2, 3}) {
    const ControlSchedule schedule(sequence, 0.3, pieces, 1e-3, 0.0, true);
    ASSERT_TRUE(schedule.fromRest());
    // 3 grippers × 3 channels, each 3H − 1 free coefficients.
    ASSERT_EQ(schedule.parametrization().freeParameterCount(), 9 * (3 * pieces - 1));
    ASSERT_EQ(schedule.parametrization().basis().rows(), schedule.parameterCount());
    ASSERT_EQ(schedule.parametrization().basis().cols(), schedule.parametrization().freeParameterCount());
    const Eigen::VectorXd phi = Eigen::VectorXd::Random(schedule.parametrization().freeParameterCount());
    const Eigen::VectorXd theta = schedule.parametrization().basis() * phi;
    for (int k = 0; k < 2; ++k) {
      for (int g = 0; g < schedule.numGrippers(k); ++g) {
        for (int c = 0; c < ControlSchedule::kChannels; ++c) {
          EXPECT_EQ(cubicAt(schedule, theta, k, g, c, 0, 0.0), 0.0) << "at the grasp, pieces " << pieces;
          EXPECT_NEAR(cubicAt(schedule, theta, k, g, c, pieces - 1, 1.0), 0.0, 1e-14) << "at the release";
          for (int j = 1; j < pieces; ++j) {
            EXPECT_NEAR(cubicAt(schedule, theta, k, g, c, j, 0.0),
                        cubicAt(schedule, theta, k, g, c, j - 1, 1.0), 1e-14)
                << "between pieces " << j - 1 << " and " << j;
          }
        }
      }
    }
    // The commands agree: zero at each step's first time step.
    std::array<GripperCommand, kMaxGrippers> out{};
    ASSERT_EQ(schedule.commands(schedule.stepStart(1), theta, out), 2);
    EXPECT_EQ(out[0].twist.norm(), 0.0);
    EXPECT_EQ(out[1].twist.norm(), 0.0);
    // φ is θ's free part, and the subspace is left alone by the projection.
    EXPECT_EQ(schedule.parametrization().coordinates(theta), phi);
    EXPECT_LT((schedule.parametrization().project(theta) - theta).norm(), 1e-14);
    // Any θ projects into it, and projecting twice changes nothing.
    const Eigen::VectorXd any = Eigen::VectorXd::Random(schedule.parameterCount());
    const Eigen::VectorXd projected = schedule.parametrization().project(any);
    EXPECT_LT((schedule.parametrization().project(projected) - projected).norm(), 1e-12 * projected.norm());
    EXPECT_EQ(cubicAt(schedule, projected, 1, 1, 2, 0, 0.0), 0.0);
    EXPECT_NEAR(cubicAt(schedule, projected, 1, 1, 2, pieces - 1, 1.0), 0.0, 1e-12);
  }
}

// ∫ over every piece of the squared twist of θ (the L2 norm the projection minimizes).
double twistSquaredIntegral(const Eigen::VectorXd& theta) {
  double sum = 0.0;
  for (Eigen::Index p = 0; p < theta.size(); p += ControlSchedule::kCoefficients) {
    for (int i = 0; i < ControlSchedule::kCoefficients; ++i) {
      for (int j = 0; j < ControlSchedule::kCoefficients; ++j)
        sum += theta(p + i) * theta(p + j) / (i + j + 1);
    }
  }
  return sum;
}

// A warm start with jumps (a plan made without from rest) becomes the subspace's twist nearest
// to it: a constant twist keeps most of its motion, and no other control of the subspace is
// nearer.
TEST(Schedule, FromRestProjectionIsTheNearestTwist) {
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{6}}}, 0.3, 2, 1e-3, 0.0, true);
  Eigen::VectorXd constant = Eigen::VectorXd::Zero(schedule.parameterCount());
  for (Eigen::Index p = 0; p < constant.size(); p += ControlSchedule::kCoefficients) constant(p) = 0.1;
  const Eigen::VectorXd projected = schedule.parametrization().project(constant);
  const double distance = twistSquaredIntegral(projected - constant);
  EXPECT_LT(distance, 0.5 * twistSquaredIntegral(constant)) << "more than half of the motion kept";
  // The step's mean twist survives: ∫ u ds over the step is close to the constant's.
  double mean = 0.0;
  for (int j = 0; j < 2; ++j) {
    const double* a = projected.data() + schedule.offset(0, 0, 0, j);
    mean += 0.5 * (a[0] + a[1] / 2 + a[2] / 3 + a[3] / 4);
  }
  EXPECT_GT(mean, 0.07);
  const Eigen::VectorXd phi = schedule.parametrization().coordinates(projected);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::VectorXd other =
        schedule.parametrization().basis() * (phi + 0.01 * Eigen::VectorXd::Random(phi.size()));
    EXPECT_GE(twistSquaredIntegral(other - constant), distance) << trial;
  }
}

TEST(Schedule, WithoutFromRestEveryCoefficientIsFree) {
  const ControlSchedule schedule({GraspStep{{0}}}, 0.1, 2, 1e-3);
  EXPECT_FALSE(schedule.fromRest());
  EXPECT_EQ(schedule.parametrization().freeParameterCount(), schedule.parameterCount());
  EXPECT_EQ(schedule.parametrization().basis().size(), 0);
  const Eigen::VectorXd theta = Eigen::VectorXd::Random(schedule.parameterCount());
  EXPECT_EQ(schedule.parametrization().project(theta), theta);
}

TEST(Schedule, EvaluatesTheCubicOfTheActivePiece) {
  const GraspSequence sequence = {GraspStep{{3, 9}}};
  const ControlSchedule schedule(sequence, 0.1, 2, 1e-3);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  // Gripper 1, channel ω, piece 1: u = 1 + 2s − s² + 0.5 s³.
  theta.segment<4>(schedule.offset(0, 1, 2, 1)) << 1.0, 2.0, -1.0, 0.5;
  std::array<GripperCommand, kMaxGrippers> out{};
  const int t = 50 + 30;  // piece 1 starts at 50; s = 30/50 = 0.6
  ASSERT_EQ(schedule.commands(t, theta, out), 2);
  EXPECT_EQ(out[0].point, 3);
  EXPECT_EQ(out[1].point, 9);
  const double s = 0.6;
  EXPECT_NEAR(out[1].twist.z(), 1.0 + 2.0 * s - s * s + 0.5 * s * s * s, 1e-14);
  EXPECT_EQ(out[1].twist.head<2>().norm(), 0.0);
  EXPECT_EQ(out[0].twist.norm(), 0.0);
  // du/dθ reproduces the same value.
  EXPECT_NEAR((schedule.twistJacobian(t) * theta)(5), out[1].twist.z(), 1e-14);
}

TEST(Schedule, RefusesDurationsThatAreNotWholeTimeSteps) {
  const GraspSequence sequence = {GraspStep{{0}}};
  EXPECT_THROW(ControlSchedule(sequence, 1.0005, 1, 1e-3), InputError);
  EXPECT_THROW(ControlSchedule(sequence, 1.0, 1, 1e-3, 0.0004), InputError);
  EXPECT_THROW(ControlSchedule(sequence, 1.0, 0, 1e-3), InputError);
  EXPECT_THROW(ControlSchedule(sequence, 0.002, 3, 1e-3), InputError);  // fewer steps than pieces
  EXPECT_NO_THROW(ControlSchedule(sequence, 0.003, 3, 1e-3));
  try {
    (void)ControlSchedule(sequence, 1.0005, 1, 1e-3);
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "duration");
  }
}

TEST(Schedule, EachStepHasItsOwnDuration) {
  // 0.5 s, 1.2 s and 0.3 s at 1 ms, 2 pieces each, then 0.1 s of settling.
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6, 12}}, GraspStep{{18}}};
  const ControlSchedule schedule(sequence, std::vector<double>{0.5, 1.2, 0.3}, 2, 1e-3, 0.1);
  EXPECT_FALSE(schedule.uniformDurations());
  EXPECT_EQ(schedule.stepStart(0), 0);
  EXPECT_EQ(schedule.stepStart(1), 500);
  EXPECT_EQ(schedule.stepStart(2), 1700);
  EXPECT_EQ(schedule.stepStart(3), 2000);
  EXPECT_EQ(schedule.stepLength(1), 1200);
  EXPECT_EQ(schedule.numTimeSteps(), 2100);
  EXPECT_DOUBLE_EQ(schedule.duration(1), 1.2);
  EXPECT_EQ(schedule.commonStepDivisor(), 100);  // gcd(500, 1200, 300)
  // The durations change the time, not θ's layout.
  EXPECT_EQ(schedule.parameterCount(), ControlSchedule(sequence, 1.0, 2, 1e-3).parameterCount());
  // Step 1's piece 1 begins 600 time steps into it; s runs over its own length.
  EXPECT_EQ(schedule.at(499).step, 0);
  EXPECT_EQ(schedule.at(500).step, 1);
  EXPECT_EQ(schedule.at(500).local, 0);
  EXPECT_EQ(schedule.at(1099).piece, 0);
  EXPECT_EQ(schedule.at(1100).piece, 1);
  EXPECT_EQ(schedule.at(1100).s, 0.0);
  EXPECT_NEAR(schedule.at(1400).s, 0.5, 1e-15);
  EXPECT_EQ(schedule.at(1700).step, 2);
  EXPECT_EQ(schedule.at(1775).piece, 0);
  EXPECT_NEAR(schedule.at(1775).s, 0.5, 1e-15);  // 75 of piece 0's 150 time steps in step 2
  EXPECT_EQ(schedule.at(2000).step, -1);
  // A step's commands come from its own coefficients at its own phase.
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  theta.segment<4>(schedule.offset(2, 0, 0, 0)) << 1.0, 2.0, 0.0, 0.0;  // vx = 1 + 2s on piece 0
  std::array<GripperCommand, kMaxGrippers> out{};
  ASSERT_EQ(schedule.commands(1775, theta, out), 1);
  EXPECT_NEAR(out[0].twist.x(), 2.0, 1e-14);
  EXPECT_EQ(out[0].point, 18);
  // One duration for every step is the uniform schedule, time step for time step.
  const ControlSchedule same(sequence, std::vector<double>(3, 0.4), 2, 1e-3);
  const ControlSchedule uniform(sequence, 0.4, 2, 1e-3);
  EXPECT_TRUE(same.uniformDurations());
  for (int t = 0; t < uniform.numTimeSteps(); t += 37) {
    EXPECT_EQ(same.at(t).step, uniform.at(t).step);
    EXPECT_EQ(same.at(t).piece, uniform.at(t).piece);
    EXPECT_EQ(same.at(t).s, uniform.at(t).s);
  }
}

TEST(Schedule, RefusesPerStepDurationsThatDoNotFit) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{6}}};
  const auto field = [&](std::vector<double> durations, int pieces) -> std::string {
    try {
      (void)ControlSchedule(sequence, std::move(durations), pieces, 1e-3);
    } catch (const InputError& e) {
      return e.field();
    }
    return "accepted";
  };
  EXPECT_EQ(field({1.0}, 1), "durations");         // one per step
  EXPECT_EQ(field({1.0, 0.0105}, 1), "duration");  // 10.5 time steps
  EXPECT_EQ(field({1.0, -1.0}, 1), "duration");    // not positive
  EXPECT_EQ(field({1.0, 0.002}, 3), "pieces");     // fewer time steps than pieces
  EXPECT_EQ(field({1.0, 0.003}, 3), "accepted");
}

}  // namespace
}  // namespace dloplan
