// The one interface both integrators offer the sensitivity pass: StepDerivatives' tangent
// propagation equals the dense Jacobians' product (those are checked against finite differences
// in derivatives_test.cpp and abstracted_test.cpp), for either integrator, on the first `cols`
// columns only.

#include "dloplan/model/dynamics.hpp"

#include <gtest/gtest.h>

#include <random>
#include <string>
#include <vector>

#include "support/fixtures.hpp"

namespace dloplan {
namespace {

using test::Shape;

constexpr int kMasses = 12;
constexpr int kDirections = 7;

struct Integrator {
  std::string name;
  Dynamics dynamics;
  double velocity_scale;  // of the random start state
};

std::vector<Integrator> integrators() {
  return {{"symplectic", SymplecticEuler(1e-3), 1.0},
          {"implicit", ImplicitEuler::abstracted(0.05, 5.0), 0.1}};
}

// The tangent packed per mass as (x, y, vx, vy), the dense Jacobians' order.
Eigen::MatrixXd pack(const StateTangent& t) {
  Eigen::MatrixXd packed(4 * kMasses, t.x.cols());
  for (int i = 0; i < kMasses; ++i) {
    packed.middleRows<2>(4 * i) = t.x.middleRows<2>(2 * i);
    packed.middleRows<2>(4 * i + 2) = t.v.middleRows<2>(2 * i);
  }
  return packed;
}

class StepDerivativesPropagation : public ::testing::TestWithParam<int> {};

TEST_P(StepDerivativesPropagation, EqualsTheDenseJacobiansOnTheActiveColumns) {
  const int num_grippers = GetParam();
  std::mt19937 rng(5);
  std::normal_distribution<double> normal;
  RodMaterial material;
  material.bending_stiffness = 2e-4;
  for (const Integrator& integrator : integrators()) {
    SCOPED_TRACE(integrator.name);
    const Rod rod = test::makeRod(material, kMasses, 3);
    RodState in(kMasses);
    in.x = test::makeShape(Shape::kRandom, kMasses, 0.02, 3);
    in.v = integrator.velocity_scale * test::makeVelocities(kMasses, 3);
    std::vector<GripperCommand> grippers;
    if (num_grippers >= 1) grippers.push_back({0, Eigen::Vector3d(0.12, -0.05, 0.9)});
    if (num_grippers >= 2) grippers.push_back({6, Eigen::Vector3d(-0.03, 0.2, -1.7)});

    DynamicsData data(kMasses);
    StepDerivatives derivatives(kMasses);
    RodState out(kMasses);
    ASSERT_EQ(integrator.dynamics.step(rod, in, grippers, out, data, &derivatives), StepStatus::kOk);
    ASSERT_EQ(derivatives.grippers().size(), grippers.size());

    StateTangent tangent(kMasses, kDirections);
    tangent.x = tangent.x.unaryExpr([&](double) { return normal(rng); });
    tangent.v = tangent.v.unaryExpr([&](double) { return normal(rng); });
    const Eigen::MatrixXd control = Eigen::MatrixXd::NullaryExpr(
        3 * num_grippers, kDirections, [&](Eigen::Index, Eigen::Index) { return normal(rng); });
    const int cols = kDirections - 2;
    StateTangent next(kMasses, kDirections);
    next.x.setConstant(7.0);  // what the columns past `cols` must keep
    next.v.setConstant(7.0);
    derivatives.propagateGrasped(tangent, next, cols);
    for (int g = 0; g < num_grippers; ++g) {
      const GraspJacobians::Gripper& grip = derivatives.grippers()[static_cast<std::size_t>(g)];
      const auto u = control.middleRows<3>(3 * g).leftCols(cols);
      next.x.middleRows<2>(2 * grip.point).leftCols(cols) += grip.dp_du * u;
      next.x.middleRows<2>(2 * grip.point + 2).leftCols(cols) += grip.dq_du * u;
    }
    derivatives.propagateRest(tangent, next, cols);

    Eigen::MatrixXd expected = derivatives.denseStateJacobian() * pack(tangent);
    if (num_grippers > 0) expected += derivatives.denseControlJacobian() * control;
    const Eigen::MatrixXd got = pack(next);
    EXPECT_LT((got.leftCols(cols) - expected.leftCols(cols)).norm(), 1e-9 * expected.norm());
    EXPECT_TRUE((got.rightCols(kDirections - cols).array() == 7.0).all());
  }
}

INSTANTIATE_TEST_SUITE_P(Grippers, StepDerivativesPropagation, ::testing::Values(0, 1, 2));

TEST(DynamicsKind, NamesTheTaskModelAndNoneForTermsChosenInCode) {
  EXPECT_EQ(Dynamics(SymplecticEuler(1e-3)).kind(), ModelKind::kFull);
  EXPECT_EQ(Dynamics(ImplicitEuler::abstracted(0.05, 5.0)).kind(), ModelKind::kAbstracted);
  EXPECT_EQ(Dynamics::make(ModelSettings{}, 1e-3).kind(), ModelKind::kFull);
  EXPECT_EQ(Dynamics(SymplecticEuler(1e-3, {std::make_shared<StretchForce>()})).kind(), std::nullopt);
  EXPECT_EQ(Dynamics(ImplicitEuler(0.05, {}, 5.0)).kind(), std::nullopt);
}

}  // namespace
}  // namespace dloplan
