// The abstracted model of the prior work (tension-only springs, bending, viscous damping) and
// its optimization-based implicit Euler integrator: physics with numbers, and every derivative
// against central finite differences.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <tuple>

#include "dloplan/model/abstracted_forces.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/implicit_euler.hpp"
#include "dloplan/model/polyline.hpp"
#include "support/fixtures.hpp"
#include "support/numdiff.hpp"

namespace dloplan {
namespace {

using test::Shape;

constexpr double kTolerance = 1e-6;
constexpr double kStep = 1e-6;
constexpr int kMasses = 12;
constexpr double kDt = 0.05;      // the prior work's step
constexpr double kDamping = 5.0;  // μ/d of the default rope

RodMaterial testMaterial() {
  RodMaterial m;
  m.bending_stiffness = 2e-4;
  return m;
}

Eigen::Matrix2Xd straightRope(int n, double edge) {
  return polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Zero(n - 1),
                            Eigen::VectorXd::Constant(n - 1, edge));
}

TEST(TensionOnlySpring, CompressedSpringExertsNoForceExtendedOneIsHookean) {
  const RodMaterial material = testMaterial();
  const Rod rod = Rod::restingIn(material, straightRope(3, 0.02));
  RodState state(3);
  state.x.col(0) = Eigen::Vector2d(0.0, 0.0);
  state.x.col(1) = Eigen::Vector2d(0.018, 0.0);   // edge 0 compressed by 2 mm
  state.x.col(2) = Eigen::Vector2d(0.0385, 0.0);  // edge 1 extended by 0.5 mm
  const TensionOnlyStretchForce term;
  Eigen::Matrix2Xd force = Eigen::Matrix2Xd::Zero(2, 3);
  ForceJacobians jac(3);
  term.addForce(rod, state, force, &jac);
  EXPECT_EQ(force.col(0).norm(), 0.0);
  EXPECT_NEAR(force(0, 2), -material.stretch_stiffness * 5e-4, 1e-9);  // −25 N, back towards mass 1
  EXPECT_NEAR(force(0, 1), material.stretch_stiffness * 5e-4, 1e-9);
  EXPECT_EQ(jac.dx(0, 0).norm(), 0.0);
  EXPECT_EQ(jac.dx(0, 1).norm(), 0.0);
  EXPECT_NEAR(term.energy(rod, state.x), 0.5 * material.stretch_stiffness * 5e-4 * 5e-4, 1e-12);
  // The full model's spring pushes back on the compressed edge: 100 N on mass 0.
  Eigen::Matrix2Xd hookean = Eigen::Matrix2Xd::Zero(2, 3);
  StretchForce().addForce(rod, state, hookean, nullptr);
  EXPECT_NEAR(hookean(0, 0), -material.stretch_stiffness * 2e-3, 1e-9);
}

std::shared_ptr<const ForceTerm> makeTerm(int which) {
  if (which == 0) return std::make_shared<TensionOnlyStretchForce>();
  if (which == 1) return std::make_shared<AbstractedBendingForce>();
  return std::make_shared<ViscousDampingForce>(kDamping);
}

class AbstractedTermDerivatives : public ::testing::TestWithParam<std::tuple<int, Shape, unsigned>> {};

TEST_P(AbstractedTermDerivatives, JacobiansMatchFiniteDifferences) {
  const auto [which, shape, seed] = GetParam();
  const auto term = makeTerm(which);
  const Rod rod = test::makeRod(testMaterial(), kMasses, seed);
  RodState state(kMasses);
  state.x = test::makeShape(shape, kMasses, 0.02, seed);
  state.v = test::makeVelocities(kMasses, seed);
  const test::ForceTermCheck check = test::checkForceTerm(term, rod, state, kStep);
  EXPECT_LT(check.dx_error, kTolerance);
  EXPECT_LT(check.dv_error, kTolerance);
  EXPECT_GT((which < 2 ? check.dx : check.dv).norm(), 0.0);
  if (term->isConservative()) {
    EXPECT_LT(test::energyGradientError(*term, rod, state.x, kStep), kTolerance);
  }
}

INSTANTIATE_TEST_SUITE_P(Terms, AbstractedTermDerivatives,
                         ::testing::Combine(::testing::Values(0, 1, 2),
                                            ::testing::Values(Shape::kRandom, Shape::kStronglyBent),
                                            ::testing::Values(1U, 2U)));

// A straight 20-mass rope stretched by 1 % and let go: the abstracted forces under symplectic
// Euler at Δt = 0.05 s blow up (the springs' ω Δt is about 20, far beyond the explicit limit of 2);
// implicit Euler stays finite and relaxes.
TEST(ImplicitEuler, StableAtTheLargeStepWhereSymplecticEulerIsNot) {
  const int n = 20;
  const RodMaterial material = testMaterial();
  const Rod rod = Rod::restingIn(material, straightRope(n, 0.02));
  RodState initial(n);
  initial.x = 1.01 * straightRope(n, 0.02);
  const double initial_energy = TensionOnlyStretchForce().energy(rod, initial.x);
  ASSERT_GT(initial_energy, 0.0);

  const SymplecticEuler explicit_euler(
      kDt, {std::make_shared<TensionOnlyStretchForce>(), std::make_shared<BendingForce>(),
            std::make_shared<ViscousDampingForce>(kDamping)});
  const Dynamics implicit_euler = ImplicitEuler::abstracted(kDt, kDamping);
  const auto energy = [&](const RodState& s) {
    return TensionOnlyStretchForce().energy(rod, s.x) + BendingForce().energy(rod, s.x) +
           0.5 * material.mass * s.v.squaredNorm();
  };
  bool explicit_blew_up = false;
  RodState a = initial;
  RodState b(n);
  StepData explicit_data(n);
  for (int t = 0; t < 20 && !explicit_blew_up; ++t) {
    explicit_euler.step(rod, a, {}, b, explicit_data);
    std::swap(a, b);
    explicit_blew_up = !a.x.allFinite() || !(energy(a) < 1e3 * initial_energy);
  }
  EXPECT_TRUE(explicit_blew_up);

  DynamicsData data(n);
  a = initial;
  for (int t = 0; t < 20; ++t) {
    ASSERT_EQ(implicit_euler.step(rod, a, {}, b, data), StepStatus::kOk) << "t = " << t;
    std::swap(a, b);
    EXPECT_LE(data.implicit.residual, data.implicit.residual_tolerance);
  }
  EXPECT_LT(energy(a), 1e-3 * initial_energy);
  // Relaxed, and shorter than at rest: nothing resists the springs' overshoot into compression.
  const double length = (a.x.col(n - 1) - a.x.col(0)).norm();
  EXPECT_LT(length, 0.38);
  EXPECT_GT(length, 0.35);
}

// The step solves the implicit Euler equations m (v' − v)/Δt = F(x') − c v' on the free masses
// and moves the grasped pair rigidly.
TEST(ImplicitEuler, StepSolvesTheBackwardEulerEquations) {
  const ImplicitEuler integrator = ImplicitEuler::abstracted(kDt, kDamping);
  const Rod rod = test::makeRod(testMaterial(), kMasses, 4);
  RodState in(kMasses);
  in.x = test::makeShape(Shape::kRandom, kMasses, 0.02, 4);
  in.v = 0.1 * test::makeVelocities(kMasses, 4);
  const std::vector<GripperCommand> grippers = {{3, Eigen::Vector3d(0.1, -0.05, 0.8)}};
  RodState out(kMasses);
  ImplicitStepData data(kMasses);
  ASSERT_EQ(integrator.step(rod, in, grippers, out, data), StepStatus::kOk);
  EXPECT_GT(data.iterations, 1);
  Eigen::Matrix2Xd force = Eigen::Matrix2Xd::Zero(2, kMasses);
  for (const auto& term : integrator.terms()) term->addForce(rod, out, force, nullptr);
  const double mass = rod.material().mass;
  for (int i = 0; i < kMasses; ++i) {
    if (i == 3 || i == 4) continue;
    const Eigen::Vector2d residual =
        mass * (out.v.col(i) - in.v.col(i)) / kDt - force.col(i) + kDamping * out.v.col(i);
    EXPECT_LT(residual.norm(), 1.5 * data.residual_tolerance) << "mass " << i;
  }
  Eigen::Vector2d xp;
  Eigen::Vector2d xq;
  moveGraspedPair(in.x.col(3), in.x.col(4), grippers[0].twist, kDt, xp, xq);
  EXPECT_LT((out.x.col(3) - xp).norm(), 1e-15);
  EXPECT_LT((out.x.col(4) - xq).norm(), 1e-15);
}

// Implicit Euler's numerical damping, exactly: on a linear oscillator (two masses, one Hookean
// spring, c = 0) every step multiplies the energy by 1 / (1 + ω²Δt²), ω² = 2k/m.
TEST(ImplicitEuler, DampsALinearOscillatorByOnePlusOmegaDtSquaredPerStep) {
  RodMaterial material;
  material.mass = 1.0;
  material.stretch_stiffness = 4.0;
  material.bending_stiffness = 0.0;
  const Rod rod = Rod::restingIn(material, straightRope(2, 0.1));
  const ImplicitEuler integrator(kDt, {std::make_shared<StretchForce>()}, 0.0, ImplicitEulerOptions{1e-13});
  RodState a(2);
  a.x = straightRope(2, 0.11);
  RodState b(2);
  ImplicitStepData data(2);
  const auto energy = [&](const RodState& s) {
    return StretchForce().energy(rod, s.x) + 0.5 * material.mass * s.v.squaredNorm();
  };
  const double omega2 = 2.0 * material.stretch_stiffness / material.mass;
  const double per_step = 1.0 / (1.0 + omega2 * kDt * kDt);
  // The first step starts at rest, not on the oscillator's energy ellipse; measure from step 1.
  ASSERT_EQ(integrator.step(rod, a, {}, b, data), StepStatus::kOk);
  std::swap(a, b);
  const double e1 = energy(a);
  for (int t = 0; t < 20; ++t) {
    const double before = energy(a);
    ASSERT_EQ(integrator.step(rod, a, {}, b, data), StepStatus::kOk);
    std::swap(a, b);
    EXPECT_NEAR(energy(a) / before, per_step, 1e-9) << "step " << t + 1;
  }
  // docs/abstracted.md: 1/1.02 = 0.980 per step, 0.673 of the energy left after 1 s (20 steps).
  EXPECT_NEAR(energy(a) / e1, 0.6730, 1e-4);
}

TEST(ImplicitEuler, FailureIsAStatusNotANaN) {
  ImplicitEulerOptions options;
  options.max_iterations = 1;
  const ImplicitEuler integrator = ImplicitEuler::abstracted(kDt, kDamping, options);
  const Rod rod = test::makeRod(testMaterial(), kMasses, 5);
  RodState in(kMasses);
  in.x = test::makeShape(Shape::kRandom, kMasses, 0.02, 5);
  in.v = 0.1 * test::makeVelocities(kMasses, 5);
  RodState out(kMasses);
  ImplicitStepData data(kMasses);
  const StepStatus status = integrator.step(rod, in, {}, out, data);
  EXPECT_EQ(status, StepStatus::kMaxIterations);
  EXPECT_STREQ(toString(status), "newton_max_iterations");
  EXPECT_GT(data.residual, data.residual_tolerance);
}

// ---- Derivatives of the implicit step (implicit function theorem) ---------------------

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

class ImplicitStepDerivatives : public ::testing::TestWithParam<std::tuple<Shape, int>> {};

TEST_P(ImplicitStepDerivatives, StateAndControlJacobiansMatchFiniteDifferences) {
  const Shape shape = std::get<0>(GetParam());
  const int num_grippers = std::get<1>(GetParam());  // a variable, not a binding: the lambda below uses it
  ImplicitEulerOptions options;
  options.tolerance = 1e-12;  // Newton's rounding floor is near 1e-13 here
  const ImplicitEuler integrator = ImplicitEuler::abstracted(kDt, kDamping, options);
  for (unsigned seed = 1; seed <= 2; ++seed) {
    const Rod rod = test::makeRod(testMaterial(), kMasses, seed);
    RodState state(kMasses);
    state.x = test::makeShape(shape, kMasses, 0.02, seed);
    state.v = 0.1 * test::makeVelocities(kMasses, seed);
    std::vector<GripperCommand> grippers;
    if (num_grippers >= 1) grippers.push_back({0, Eigen::Vector3d(0.12, -0.05, 0.9)});
    if (num_grippers >= 2) grippers.push_back({6, Eigen::Vector3d(-0.03, 0.2, -1.7)});
    const auto run = [&](const RodState& in, const std::vector<GripperCommand>& g) {
      ImplicitStepData data(kMasses);
      RodState out(kMasses);
      EXPECT_EQ(integrator.step(rod, in, g, out, data), StepStatus::kOk);
      return pack(out);
    };
    ImplicitStepData data(kMasses);
    ImplicitStepJacobians jac(kMasses);
    RodState out(kMasses);
    ASSERT_EQ(integrator.step(rod, state, grippers, out, data, &jac), StepStatus::kOk);
    const Eigen::MatrixXd analytic = jac.denseStateJacobian();
    const Eigen::MatrixXd numeric = test::centralJacobian(
        [&](const Eigen::VectorXd& x) { return run(unpack(x), grippers); }, pack(state), kStep);
    EXPECT_LT(test::relativeError(analytic, numeric), kTolerance) << "seed " << seed;
    if (num_grippers == 0) continue;
    Eigen::VectorXd u(3 * num_grippers);
    for (int k = 0; k < num_grippers; ++k) u.segment<3>(3 * k) = grippers[static_cast<std::size_t>(k)].twist;
    const Eigen::MatrixXd control = test::centralJacobian(
        [&](const Eigen::VectorXd& twists) {
          std::vector<GripperCommand> g = grippers;
          for (int k = 0; k < num_grippers; ++k)
            g[static_cast<std::size_t>(k)].twist = twists.segment<3>(3 * k);
          return run(state, g);
        },
        u, kStep);
    EXPECT_LT(test::relativeError(jac.denseControlJacobian(), control), kTolerance) << "seed " << seed;
  }
}

// Not kStronglyBent: next to a fold the bending Hessian is so indefinite that Newton needs
// shifts of 1e6 times the inertia and may report kLineSearchFailed (docs/abstracted.md).
INSTANTIATE_TEST_SUITE_P(Configurations, ImplicitStepDerivatives,
                         ::testing::Combine(::testing::Values(Shape::kRandom, Shape::kNearlyStraight),
                                            ::testing::Values(0, 1, 2)));

}  // namespace
}  // namespace dloplan

namespace dloplan {
namespace {

// At rest lengths the abstracted bending is the rod's; with an edge shrunk to 1 % it stays
// bounded where the rod curvature's force grows like 1/|a|.
TEST(AbstractedBending, EqualsRodBendingAtRestLengthsAndStaysBoundedForVanishingEdges) {
  const Rod rod = test::makeRod(testMaterial(), kMasses, 3);
  const Eigen::Matrix2Xd rest_shape = test::makeShape(Shape::kRandom, kMasses, 0.02, 1003);
  RodState state(kMasses);
  state.x = test::makeShape(Shape::kRandom, kMasses, 0.02, 3, false);
  // Rescale every edge to its rest length, keeping its direction.
  for (int e = 0; e < kMasses - 1; ++e) {
    const Eigen::Vector2d d = state.x.col(e + 1) - state.x.col(e);
    state.x.col(e + 1) = state.x.col(e) + rod.restLengths()(e) * d.normalized();
  }
  (void)rest_shape;
  EXPECT_NEAR(AbstractedBendingForce().energy(rod, state.x), BendingForce().energy(rod, state.x),
              1e-12 * BendingForce().energy(rod, state.x));
  // Shrink edge 5 to 1 % of its length.
  const Eigen::Vector2d shift = 0.99 * (state.x.col(6) - state.x.col(5));
  for (int i = 6; i < kMasses; ++i) state.x.col(i) -= shift;
  Eigen::Matrix2Xd rod_force = Eigen::Matrix2Xd::Zero(2, kMasses);
  Eigen::Matrix2Xd abstracted_force = Eigen::Matrix2Xd::Zero(2, kMasses);
  BendingForce().addForce(rod, state, rod_force, nullptr);
  AbstractedBendingForce().addForce(rod, state, abstracted_force, nullptr);
  EXPECT_GT(rod_force.norm(), 20.0 * abstracted_force.norm());
}

}  // namespace
}  // namespace dloplan
