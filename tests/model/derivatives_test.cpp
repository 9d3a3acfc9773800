// Every force term and the whole step against central finite differences (relative error
// under 1e-6) on random, nearly straight and strongly bent configurations, plus Taylor tests
// showing second-order decay of the linearization remainder.

#include <gtest/gtest.h>

#include <memory>
#include <tuple>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/forces.hpp"
#include "dloplan/model/step.hpp"
#include "support/fixtures.hpp"
#include "support/numdiff.hpp"

namespace dloplan {
namespace {

using test::Shape;

constexpr double kTolerance = 1e-6;
constexpr double kStep = 1e-6;  // m and m/s; edges are ~2 cm
constexpr int kMasses = 12;

RodMaterial testMaterial() {
  RodMaterial m;
  m.bending_stiffness = 2e-4;
  m.friction = 0.4;
  m.bending_damping = 3e-6;
  m.stretch_damping = 4.0;
  return m;
}

std::shared_ptr<const ForceTerm> makeTerm(int which) {
  switch (which) {
    case 0:
      return std::make_shared<StretchForce>();
    case 1:
      return std::make_shared<BendingForce>();
    case 2:
      return std::make_shared<FrictionForce>();
    case 3:
      return std::make_shared<BendingDampingForce>();
    default:
      return std::make_shared<StretchDampingForce>();
  }
}

constexpr const char* kTermNames[] = {"stretch", "bending", "friction", "bending_damping", "stretch_damping"};

class ForceTermDerivatives : public ::testing::TestWithParam<std::tuple<int, Shape, unsigned>> {};

TEST_P(ForceTermDerivatives, JacobiansMatchFiniteDifferences) {
  const auto [which, shape, seed] = GetParam();
  const auto term = makeTerm(which);
  const Rod rod = test::makeRod(testMaterial(), kMasses, seed);
  RodState state(kMasses);
  state.x = test::makeShape(shape, kMasses, 0.02, seed);
  state.v = test::makeVelocities(kMasses, seed);
  const test::ForceTermCheck check = test::checkForceTerm(term, rod, state, kStep);

  EXPECT_EQ(check.force, check.numeric_force);
  EXPECT_LT(check.dx_error, kTolerance) << term->name();
  EXPECT_LT(check.dv_error, kTolerance) << term->name();
  // Each term has the derivative it should have: positions for the elastic ones, velocities
  // for the dissipative ones (the damping terms depend on both).
  EXPECT_GT((which != 2 ? check.dx : check.dv).norm(), 0.0);
  if (which >= 3) {
    EXPECT_GT(check.dv.norm(), 0.0);
  }
}

TEST_P(ForceTermDerivatives, ConservativeForceIsMinusEnergyGradient) {
  const auto [which, shape, seed] = GetParam();
  const auto term = makeTerm(which);
  if (!term->isConservative()) GTEST_SKIP() << term->name() << " has no potential";
  const Rod rod = test::makeRod(testMaterial(), kMasses, seed);
  EXPECT_LT(test::energyGradientError(*term, rod, test::makeShape(shape, kMasses, 0.02, seed), kStep),
            kTolerance);
}

std::string termCaseName(const ::testing::TestParamInfo<std::tuple<int, Shape, unsigned>>& p) {
  const int which = std::get<0>(p.param);
  const std::string term = kTermNames[which];
  return term + "_" + test::shapeName(std::get<1>(p.param)) + "_" + std::to_string(std::get<2>(p.param));
}

INSTANTIATE_TEST_SUITE_P(AllTerms, ForceTermDerivatives,
                         ::testing::Combine(::testing::Values(0, 1, 2, 3, 4),
                                            ::testing::Values(Shape::kRandom, Shape::kNearlyStraight,
                                                              Shape::kStronglyBent),
                                            ::testing::Values(1U, 2U, 3U)),
                         termCaseName);

// ---- The whole step --------------------------------------------------------------------

// State packed per mass as (x, y, vx, vy), the order of StepJacobians' dense forms.
Eigen::VectorXd pack(const RodState& s) {
  Eigen::VectorXd out(4 * s.numMasses());
  for (int i = 0; i < s.numMasses(); ++i) out.segment<4>(4 * i) << s.x.col(i), s.v.col(i);
  return out;
}

RodState unpack(const Eigen::VectorXd& packed) {
  RodState s(static_cast<int>(packed.size() / 4));
  for (int i = 0; i < s.numMasses(); ++i) {
    s.x.col(i) = packed.segment<2>(4 * i);
    s.v.col(i) = packed.segment<2>(4 * i + 2);
  }
  return s;
}

std::vector<GripperCommand> grippersFor(int count) {
  std::vector<GripperCommand> g;
  if (count >= 1) g.push_back({0, Eigen::Vector3d(0.12, -0.05, 0.9)});
  if (count >= 2) g.push_back({6, Eigen::Vector3d(-0.03, 0.2, -1.7)});
  return g;
}

struct StepFixture {
  SymplecticEuler integrator{1e-3};
  Rod rod;
  RodState state;
  std::vector<GripperCommand> grippers;

  StepFixture(Shape shape, unsigned seed, int num_grippers)
      : rod(test::makeRod(testMaterial(), kMasses, seed)),
        state(kMasses),
        grippers(grippersFor(num_grippers)) {
    state.x = test::makeShape(shape, kMasses, 0.02, seed);
    state.v = test::makeVelocities(kMasses, seed);
  }

  Eigen::VectorXd stepState(const Eigen::VectorXd& packed) const {
    StepData data(kMasses);
    RodState out(kMasses);
    integrator.step(rod, unpack(packed), grippers, out, data);
    return pack(out);
  }

  Eigen::VectorXd stepTwists(const Eigen::VectorXd& twists) const {
    std::vector<GripperCommand> g = grippers;
    for (std::size_t k = 0; k < g.size(); ++k)
      g[k].twist = twists.segment<3>(3 * static_cast<Eigen::Index>(k));
    StepData data(kMasses);
    RodState out(kMasses);
    integrator.step(rod, state, g, out, data);
    return pack(out);
  }

  Eigen::VectorXd twists() const {
    Eigen::VectorXd u(3 * static_cast<Eigen::Index>(grippers.size()));
    for (std::size_t k = 0; k < grippers.size(); ++k)
      u.segment<3>(3 * static_cast<Eigen::Index>(k)) = grippers[k].twist;
    return u;
  }

  StepJacobians jacobians() const {
    StepData data(kMasses);
    RodState out(kMasses);
    StepJacobians jac(kMasses);
    integrator.step(rod, state, grippers, out, data, &jac);
    return jac;
  }
};

class SymplecticStepDerivatives : public ::testing::TestWithParam<std::tuple<Shape, int>> {};

TEST_P(SymplecticStepDerivatives, StateJacobianMatchesFiniteDifferences) {
  const auto [shape, num_grippers] = GetParam();
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const StepFixture fx(shape, seed, num_grippers);
    const Eigen::MatrixXd analytic = fx.jacobians().denseStateJacobian();
    const Eigen::MatrixXd numeric = test::centralJacobian(
        [&](const Eigen::VectorXd& x) { return fx.stepState(x); }, pack(fx.state), kStep);
    // Compare J − I too: the identity would hide errors in the force part.
    const Eigen::MatrixXd identity = Eigen::MatrixXd::Identity(analytic.rows(), analytic.cols());
    EXPECT_LT(test::relativeError(analytic, numeric), kTolerance);
    EXPECT_LT(test::relativeError(analytic - identity, numeric - identity), kTolerance);
  }
}

TEST_P(SymplecticStepDerivatives, ControlJacobianMatchesFiniteDifferences) {
  const auto [shape, num_grippers] = GetParam();
  if (num_grippers == 0) GTEST_SKIP() << "no control without a gripper";
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const StepFixture fx(shape, seed, num_grippers);
    const Eigen::MatrixXd analytic = fx.jacobians().denseControlJacobian();
    const Eigen::MatrixXd numeric =
        test::centralJacobian([&](const Eigen::VectorXd& u) { return fx.stepTwists(u); }, fx.twists(), kStep);
    EXPECT_LT(test::relativeError(analytic, numeric), kTolerance);
  }
}

TEST_P(SymplecticStepDerivatives, TaylorRemainderDecaysQuadratically) {
  const auto [shape, num_grippers] = GetParam();
  const StepFixture fx(shape, 7, num_grippers);
  const StepJacobians jac = fx.jacobians();
  std::mt19937 rng(11);
  std::normal_distribution<double> normal;
  Eigen::VectorXd direction(4 * kMasses);
  for (Eigen::Index i = 0; i < direction.size(); ++i) direction(i) = normal(rng);
  // Positions move by up to ~1 mm at eps0: well inside the nonlinear regime of bending.
  const auto result = test::taylorTest([&](const Eigen::VectorXd& x) { return fx.stepState(x); },
                                       jac.denseStateJacobian(), pack(fx.state), direction, 1e-3, 8);
  for (const double order : result.order) EXPECT_NEAR(order, 2.0, 0.15);
  if (num_grippers > 0) {
    Eigen::VectorXd du = Eigen::VectorXd::Ones(3 * num_grippers);
    const auto control = test::taylorTest([&](const Eigen::VectorXd& u) { return fx.stepTwists(u); },
                                          jac.denseControlJacobian(), fx.twists(), du, 1.0, 8);
    for (const double order : control.order) EXPECT_NEAR(order, 2.0, 0.15);
  }
}

std::string stepCaseName(const ::testing::TestParamInfo<std::tuple<Shape, int>>& p) {
  return std::string(test::shapeName(std::get<0>(p.param))) + "_" + std::to_string(std::get<1>(p.param)) +
         "_grippers";
}

INSTANTIATE_TEST_SUITE_P(Configurations, SymplecticStepDerivatives,
                         ::testing::Combine(::testing::Values(Shape::kRandom, Shape::kNearlyStraight,
                                                              Shape::kStronglyBent),
                                            ::testing::Values(0, 1, 2)),
                         stepCaseName);

// Through the spline: d X_{t+1} / dθ = (∂X'/∂u)(du/dθ) at every kind of instant.
TEST(StepDerivatives, CoefficientJacobianThroughTheSpline) {
  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{0, 6}}};
  const ControlSchedule schedule(sequence, 0.01, 3, 1e-3);
  std::mt19937 rng(5);
  std::normal_distribution<double> normal(0.0, 0.2);
  Eigen::VectorXd theta(schedule.parameterCount());
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) = normal(rng);

  const SymplecticEuler integrator(1e-3);
  const Rod rod = test::makeRod(testMaterial(), kMasses, 3);
  RodState state(kMasses);
  state.x = test::makeShape(Shape::kRandom, kMasses, 0.02, 3);
  state.v = test::makeVelocities(kMasses, 3);

  for (const int t : {0, 4, 9, 10, 13, 19}) {
    const auto stepWith = [&](const Eigen::VectorXd& th) {
      std::array<GripperCommand, kMaxGrippers> commands{};
      const int count = schedule.commands(t, th, commands);
      StepData data(kMasses);
      RodState out(kMasses);
      integrator.step(rod, state,
                      std::span<const GripperCommand>(commands.data(), static_cast<std::size_t>(count)), out,
                      data);
      return pack(out);
    };
    std::array<GripperCommand, kMaxGrippers> commands{};
    const int count = schedule.commands(t, theta, commands);
    StepData data(kMasses);
    RodState out(kMasses);
    StepJacobians jac(kMasses);
    integrator.step(rod, state,
                    std::span<const GripperCommand>(commands.data(), static_cast<std::size_t>(count)), out,
                    data, &jac);
    const Eigen::MatrixXd analytic = jac.denseControlJacobian() * schedule.twistJacobian(t);
    const Eigen::MatrixXd numeric = test::centralJacobian(stepWith, theta, kStep);
    EXPECT_LT(test::relativeError(analytic, numeric), kTolerance) << "t = " << t;
    EXPECT_GT(analytic.norm(), 0.0);
    // Only the active piece's coefficients move the rod.
    const ControlSchedule::Instant instant = schedule.at(t);
    for (Eigen::Index j = 0; j < theta.size(); ++j) {
      bool active = false;
      for (int g = 0; g < schedule.numGrippers(instant.step); ++g) {
        for (int c = 0; c < 3; ++c) {
          const int a0 = schedule.offset(instant.step, g, c, instant.piece);
          active = active || (j >= a0 && j < a0 + 4);
        }
      }
      if (!active) {
        EXPECT_EQ(analytic.col(j).norm(), 0.0) << "t = " << t << ", θ_" << j;
      }
    }
  }
}

}  // namespace
}  // namespace dloplan
