#include "dloplan/problem/ensemble.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dloplan/model/forces.hpp"
#include "dloplan/model/polyline.hpp"

namespace dloplan {
namespace {

Eigen::Matrix2Xd sampleInitial() {
  Eigen::Matrix2Xd shape(2, 20);
  for (int i = 0; i < 20; ++i) shape.col(i) << 0.02 * i, 0.05 * std::sin(0.3 * i);
  return shape;
}

TEST(Ensemble, NominalFirstThenPerturbedCopiesAllAtRest) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  const EnsembleOptions options{8, 0.2, 3};
  const auto systems = makeEnsemble(RodMaterial{}, nominal, options, EnsemblePurpose::kOptimization);
  ASSERT_EQ(systems.size(), 8U);
  EXPECT_EQ(systems[0].initial.x, nominal);
  for (const RodSystem& s : systems) {
    // Same start, rest lengths kept, zero velocity, zero elastic force: at rest.
    EXPECT_EQ(s.initial.x.col(0), nominal.col(0));
    EXPECT_NEAR((s.rod.restLengths().array() - 0.02).abs().maxCoeff(), 0.0, 1e-15);
    EXPECT_EQ(s.initial.v.norm(), 0.0);
    Eigen::Matrix2Xd force = Eigen::Matrix2Xd::Zero(2, 20);
    StretchForce().addForce(s.rod, s.initial, force, nullptr);
    BendingForce().addForce(s.rod, s.initial, force, nullptr);
    EXPECT_LT(force.norm(), 1e-9);
  }
}

TEST(Ensemble, EdgeAngleOffsetsHaveTheRequestedSpread) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  const EnsembleOptions options{200, 0.2, 5};
  const auto systems = makeEnsemble(RodMaterial{}, nominal, options, EnsemblePurpose::kOptimization);
  const Eigen::VectorXd base = edgeAngles(nominal);
  double sum_sq = 0.0;
  int count = 0;
  for (std::size_t i = 1; i < systems.size(); ++i) {
    const Eigen::VectorXd angles = edgeAngles(systems[i].initial.x);
    for (Eigen::Index e = 0; e < angles.size(); ++e) {
      const double offset = std::remainder(angles(e) - base(e), 2.0 * M_PI);
      sum_sq += offset * offset;
      ++count;
    }
  }
  // 199 × 19 offsets: the sample std has a standard error of σ/sqrt(2·3781) = 0.0023; allow 4.
  EXPECT_NEAR(std::sqrt(sum_sq / count), 0.2, 0.0092);
}

TEST(Ensemble, SeededAndDisjointBetweenOptimizationAndEvaluation) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  const EnsembleOptions options{4, 0.2, 11};
  const auto a = makeEnsemble(RodMaterial{}, nominal, options, EnsemblePurpose::kOptimization);
  const auto b = makeEnsemble(RodMaterial{}, nominal, options, EnsemblePurpose::kOptimization);
  const auto eval = makeEnsemble(RodMaterial{}, nominal, options, EnsemblePurpose::kEvaluation);
  EnsembleOptions reseeded = options;
  reseeded.seed = 12;
  const auto c = makeEnsemble(RodMaterial{}, nominal, reseeded, EnsemblePurpose::kOptimization);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].initial.x, b[i].initial.x);
    // Evaluation systems are all perturbed, and none is an optimization system.
    EXPECT_GT((eval[i].initial.x - nominal).norm(), 1e-3);
    for (const RodSystem& s : a) EXPECT_GT((eval[i].initial.x - s.initial.x).norm(), 1e-3);
    if (i > 0) {
      EXPECT_GT((a[i].initial.x - c[i].initial.x).norm(), 1e-3);
    }
  }
}

TEST(Ensemble, NominalShapeKeepsDirectionsAndSetsRestLength) {
  Eigen::Matrix2Xd initial(2, 4);
  initial << 0.0, 0.03, 0.03, 0.05, 0.0, 0.0, 0.01, 0.01;
  const Eigen::Matrix2Xd nominal = nominalShape(initial, 0.02);
  EXPECT_NEAR((edgeAngles(nominal) - edgeAngles(initial)).norm(), 0.0, 1e-15);
  for (int e = 0; e < 3; ++e) EXPECT_NEAR((nominal.col(e + 1) - nominal.col(e)).norm(), 0.02, 1e-15);
}

}  // namespace
}  // namespace dloplan
