#include "dloplan/refine/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dloplan/control/rollout.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/polyline.hpp"

namespace dloplan {
namespace {

constexpr double kDt = 1e-3;

// A gently curved rope of 8 masses, dragged by one end and then by its middle (0.15 s each),
// seen every 30 ms.
CalibrationTrial makeTrial(const RodMaterial& truth, double bend, std::uint32_t variant) {
  Eigen::VectorXd angles(7);
  for (int e = 0; e < 7; ++e) angles(e) = bend * e;
  const Eigen::Matrix2Xd initial =
      polylineFromAngles(Eigen::Vector2d::Zero(), angles, Eigen::VectorXd::Constant(7, 0.02));
  ControlSchedule schedule({GraspStep{{0}}, GraspStep{{3}}}, 0.15, 1, kDt, 0.05);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  for (Eigen::Index i = 0; i < theta.size(); ++i) {
    theta(i) = 0.15 * std::sin(1.3 * static_cast<double>(i) + 0.7 * variant);
  }
  CalibrationTrial trial{initial, schedule, theta, {}};
  const Rod rod = Rod::restingIn(truth, initial);
  RodState start(8);
  start.x = initial;
  (void)simulateRollout(Dynamics::make(ModelSettings{}, kDt), rod, start, schedule, theta,
                        [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
                          if (t > 0 && t % 30 == 0) trial.frames.push_back({t, s.x});
                        });
  return trial;
}

RodMaterial startMaterial() {
  RodMaterial m;
  m.bending_stiffness = 1e-4;
  m.friction = 0.3;
  m.stretch_damping = 2.0;  // so that its derivative is tested at a non-zero value too
  return m;
}

TEST(Calibration, ParameterDerivativesMatchFiniteDifferences) {
  const RodMaterial material = startMaterial();
  RodMaterial other = material;
  other.bending_stiffness *= 1.4;
  other.friction *= 0.8;
  const CalibrationTrial trial = makeTrial(other, 0.15, 1);
  const std::vector<RodParameter> all = {
      RodParameter::kBendingStiffness,  RodParameter::kFriction, RodParameter::kStretchStiffness,
      RodParameter::kFrictionSmoothing, RodParameter::kMass,     RodParameter::kBendingDamping,
      RodParameter::kStretchDamping};
  const TrialResiduals exact = trialResiduals(material, kDt, trial, all);
  ASSERT_FALSE(exact.diverged);
  ASSERT_EQ(exact.jacobian.cols(), 7);
  for (std::size_t k = 0; k < all.size(); ++k) {
    const double p = valueOf(material, all[k]);
    const double h = 1e-5 * p;
    RodMaterial up = material, down = material;
    valueOf(up, all[k]) += h;
    valueOf(down, all[k]) -= h;
    const Eigen::VectorXd fd =
        (trialResiduals(up, kDt, trial, {}).residuals - trialResiduals(down, kDt, trial, {}).residuals) /
        (2.0 * h);
    const Eigen::VectorXd column = exact.jacobian.col(static_cast<Eigen::Index>(k));
    EXPECT_GT(column.norm(), 0.0) << toString(all[k]);
    EXPECT_LT((column - fd).norm(), 1e-5 * fd.norm() + 1e-12)
        << toString(all[k]) << ": exact " << column.norm() << ", finite differences " << fd.norm();
  }
}

TEST(Calibration, RecoversKnownParametersFromNoiselessTrials) {
  RodMaterial truth = startMaterial();
  truth.bending_stiffness = 1.5e-4;
  truth.friction = 0.24;
  const std::vector<CalibrationTrial> trials = {makeTrial(truth, 0.15, 1), makeTrial(truth, -0.1, 2),
                                                makeTrial(truth, 0.3, 3)};
  CalibrationOptions options;
  options.noise = 1e-5;
  const CalibrationSummary fit = calibrate(startMaterial(), kDt, trials, options);
  ASSERT_EQ(fit.parameters.size(), 2U);
  EXPECT_NEAR(fit.material.bending_stiffness / truth.bending_stiffness, 1.0, 1e-6) << fit.message;
  EXPECT_NEAR(fit.material.friction / truth.friction, 1.0, 1e-6) << fit.message;
  EXPECT_TRUE(fit.parameters[0].identifiable);
  EXPECT_TRUE(fit.parameters[1].identifiable);
  EXPECT_LT(fit.residual_rms, 1e-8);
  ASSERT_EQ(fit.trial_rms.size(), 3U);
  EXPECT_GT(fit.iterations, 0);
  EXPECT_LT(fit.costs.back(), 1e-6 * fit.costs.front());
  EXPECT_NEAR(fit.correlation(0, 0), 1.0, 1e-12);
}

TEST(Calibration, AnOutlierDoesNotDragTheFit) {
  RodMaterial truth = startMaterial();
  truth.friction = 0.36;
  std::vector<CalibrationTrial> trials = {makeTrial(truth, 0.15, 1), makeTrial(truth, 0.3, 3)};
  trials[0].frames[2].positions.col(5) += Eigen::Vector2d(0.05, -0.03);  // a 6 cm glitch
  CalibrationOptions options;
  options.parameters = {RodParameter::kFriction};
  const CalibrationSummary robust = calibrate(startMaterial(), kDt, trials, options);
  options.huber = 1.0;  // effectively least squares
  const CalibrationSummary plain = calibrate(startMaterial(), kDt, trials, options);
  const double robust_error = std::abs(robust.material.friction / truth.friction - 1.0);
  const double plain_error = std::abs(plain.material.friction / truth.friction - 1.0);
  EXPECT_LT(robust_error, 0.5 * plain_error);
  EXPECT_LT(robust_error, 0.01);
}

TEST(Calibration, ALimpRopesBendingStiffnessIsNotIdentifiable) {
  RodMaterial truth = startMaterial();
  truth.bending_stiffness = 1e-8;  // limp: bending forces far below friction
  RodMaterial start = truth;
  start.bending_stiffness = 2e-8;
  start.friction = 0.35;
  const std::vector<CalibrationTrial> trials = {makeTrial(truth, 0.15, 1), makeTrial(truth, 0.3, 3)};
  const CalibrationSummary fit = calibrate(start, kDt, trials, CalibrationOptions{});
  ASSERT_EQ(fit.parameters.size(), 2U);
  EXPECT_FALSE(fit.parameters[0].identifiable) << "1σ " << fit.parameters[0].relative_std;
  EXPECT_EQ(fit.parameters[0].reason, "the trials cannot tell it");
  EXPECT_EQ(fit.material.bending_stiffness, start.bending_stiffness);  // held, not guessed
  EXPECT_TRUE(fit.parameters[1].identifiable);
  EXPECT_NEAR(fit.material.friction / truth.friction, 1.0, 1e-3);
}

// Each trial alone is told well (noiseless), but they were recorded with different friction: the
// covariance's 1σ is small, the jackknife's is not, so the friction is not trusted.
TEST(Calibration, TrialsThatDisagreeAreNotTrusted) {
  RodMaterial truth = startMaterial();
  truth.friction = 0.24;
  RodMaterial other = truth;
  other.friction = 0.6;
  const std::vector<CalibrationTrial> trials = {makeTrial(truth, 0.15, 1), makeTrial(other, -0.1, 2),
                                                makeTrial(truth, 0.3, 3)};
  CalibrationOptions options;
  options.parameters = {RodParameter::kFriction};
  options.noise = 1e-5;
  const CalibrationSummary fit = calibrate(startMaterial(), kDt, trials, options);
  ASSERT_EQ(fit.parameters.size(), 1U);
  EXPECT_FALSE(fit.parameters[0].identifiable) << "1σ " << fit.parameters[0].relative_std;
  EXPECT_EQ(fit.parameters[0].reason, "the trials disagree on it");
  EXPECT_GT(fit.parameters[0].relative_std, 0.1);
  EXPECT_GT(fit.parameters[0].estimate, truth.friction);  // what the fit found, between the two
  EXPECT_LT(fit.parameters[0].estimate, other.friction);
  EXPECT_EQ(fit.material.friction, startMaterial().friction);  // held at the start
  // The same trials without the jackknife: the covariance alone would trust the mixture.
  options.jackknife = false;
  const CalibrationSummary trusting = calibrate(startMaterial(), kDt, trials, options);
  EXPECT_TRUE(trusting.parameters[0].identifiable) << "1σ " << trusting.parameters[0].relative_std;
  // And trials that agree stay trusted with it.
  options.jackknife = true;
  const CalibrationSummary agreeing =
      calibrate(startMaterial(), kDt, {makeTrial(truth, 0.15, 1), makeTrial(truth, -0.1, 2)}, options);
  EXPECT_TRUE(agreeing.parameters[0].identifiable) << "1σ " << agreeing.parameters[0].relative_std;
  EXPECT_NEAR(agreeing.material.friction / truth.friction, 1.0, 1e-6);
}

// The Execution's condition stops the fit between iterations: the fit so far, marked incomplete
// and judged by the covariance alone; with room for every iteration it is the complete fit.
TEST(Calibration, StopsAtTheExecutionsConditionWithTheFitSoFarMarkedIncomplete) {
  RodMaterial truth = startMaterial();
  truth.bending_stiffness = 1.5e-4;
  truth.friction = 0.24;
  const std::vector<CalibrationTrial> trials = {makeTrial(truth, 0.15, 1), makeTrial(truth, -0.1, 2)};
  CalibrationOptions options;
  options.noise = 1e-5;
  Execution one;
  one.stop = TerminationCondition::iterations(1);
  const CalibrationSummary stopped = calibrate(startMaterial(), kDt, trials, options, one);
  EXPECT_FALSE(stopped.complete);
  EXPECT_EQ(stopped.termination, Termination::kIterationLimit);
  EXPECT_EQ(stopped.iterations, 1);
  ASSERT_EQ(stopped.costs.size(), 2U);
  EXPECT_LT(stopped.costs[1], stopped.costs[0]);
  const CalibrationSummary full = calibrate(startMaterial(), kDt, trials, options);
  EXPECT_TRUE(full.complete);
  EXPECT_GT(full.iterations, 1);
  EXPECT_LT(full.costs.back(), stopped.costs.back());
}

TEST(Calibration, OptionsOutOfRangeAreNamed) {
  const auto refused = [](auto change) {
    CalibrationOptions o;
    change(o);
    std::string error;
    return o.isValid(&error) ? std::string() : error.substr(0, error.find(':'));
  };
  EXPECT_EQ(refused([](CalibrationOptions&) {}), "");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.noise = 0.0; }), "noise");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.noise = 1.0; }), "noise");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.huber = -1.0; }), "huber");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.identifiable_std = 0.0; }), "identifiable_std");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.max_iterations = -1; }), "max_iterations");
  EXPECT_EQ(refused([](CalibrationOptions& o) { o.function_tolerance = 2.0; }), "function_tolerance");
  EXPECT_EQ(refused([](CalibrationOptions& o) {
              o.parameters = {RodParameter::kFriction, RodParameter::kFriction};
            }),
            "fit");
}

TEST(Calibration, ParameterNamesAreTheTaskFields) {
  for (const char* name : {"bending_stiffness", "friction", "stretch_stiffness", "friction_smoothing", "mass",
                           "bending_damping", "stretch_damping"}) {
    const auto p = rodParameterFromString(name);
    ASSERT_TRUE(p.has_value()) << name;
    EXPECT_STREQ(toString(*p), name);
  }
  EXPECT_FALSE(rodParameterFromString("stiffness").has_value());
}

}  // namespace
}  // namespace dloplan
