#include "dloplan/problem/ensemble.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dloplan/model/dynamics.hpp"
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
  EnsembleOptions options{8, 0.2, 3};
  options.placement = Placement::kFromStart;  // the paper's: every copy starts at mass 0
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

TEST(Ensemble, TheRestShapeFollowsTheShapeUnlessItHasItsOwnStd) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  EnsembleOptions options{8, 0.2, 3};
  ASSERT_LT(options.rest_perturbation_std, 0.0);  // the default: as the shape's
  EXPECT_EQ(options.restStd(), 0.2);
  EnsembleOptions same = options;
  same.rest_perturbation_std = 0.2;
  EnsembleOptions own = options;
  own.rest_perturbation_std = 0.05;
  for (int i = 1; i < 8; ++i) {
    const NominalRope relaxed = perturbedRope(nominal, options, EnsemblePurpose::kEvaluation, i);
    EXPECT_TRUE(relaxed.relaxed());
    EXPECT_TRUE(perturbedRope(nominal, same, EnsemblePurpose::kEvaluation, i).relaxed());
    // Exactly the copy a rope resting in its perturbed shape is (the ensemble before σ_ρ existed).
    const RodSystem copy = perturbedSystem(RodMaterial{}, nominal, options, EnsemblePurpose::kEvaluation, i);
    const RodSystem resting =
        restingSystem(perturbedMaterial(RodMaterial{}, options, EnsemblePurpose::kEvaluation, i),
                      perturbedShape(nominal, options, EnsemblePurpose::kEvaluation, i));
    EXPECT_EQ(copy.initial.x, resting.initial.x);
    EXPECT_EQ(copy.rod.restCurvature(), resting.rod.restCurvature());
    EXPECT_EQ(copy.rod.restLengths(), resting.rod.restLengths());
    const NominalRope apart = perturbedRope(nominal, own, EnsemblePurpose::kEvaluation, i);
    ASSERT_FALSE(apart.relaxed());
    EXPECT_EQ(apart.shape, relaxed.shape);  // the rest shape's std does not move the shape
    // The same draws at a quarter of the std: every turning angle's offset is a quarter of the
    // shape's (turning angles do not see the shape's rigid placement).
    const Eigen::VectorXd base = edgeAngles(nominal);
    const Eigen::VectorXd shape = edgeAngles(apart.shape);
    const Eigen::VectorXd rest = edgeAngles(apart.rest);
    for (Eigen::Index e = 1; e < base.size(); ++e) {
      const double shape_turn = std::remainder(shape(e) - shape(e - 1) - (base(e) - base(e - 1)), 2.0 * M_PI);
      const double rest_turn = std::remainder(rest(e) - rest(e - 1) - (base(e) - base(e - 1)), 2.0 * M_PI);
      EXPECT_NEAR(rest_turn, 0.25 * shape_turn, 1e-12);
    }
    for (Eigen::Index e = 0; e < base.size(); ++e)
      EXPECT_NEAR((apart.rest.col(e + 1) - apart.rest.col(e)).norm(), 0.02, 1e-15);
  }
  // A rope moved off its rest shape (a replan's): its copies' rest shapes are its rest shape with
  // the draws at σ_ρ, by default σ_ξ; a velocity does not change that.
  Eigen::Matrix2Xd bent_rest = nominal;
  for (int m = 0; m < 20; ++m) bent_rest(1, m) = 0.0;  // rests straight
  bent_rest = nominalShape(bent_rest, 0.02);
  const NominalRope moved(nominal, bent_rest, Eigen::Matrix2Xd::Constant(2, 20, 0.01));
  for (const EnsembleOptions& o : {options, own}) {
    const NominalRope copy = perturbedRope(moved, o, EnsemblePurpose::kEvaluation, 2);
    ASSERT_FALSE(copy.relaxed());
    EXPECT_EQ(copy.velocity, moved.velocity);
    const Eigen::VectorXd shape = edgeAngles(copy.shape);
    const Eigen::VectorXd rest = edgeAngles(copy.rest);
    const Eigen::VectorXd base = edgeAngles(nominal);
    const Eigen::VectorXd rest_base = edgeAngles(bent_rest);
    for (Eigen::Index e = 1; e < base.size(); ++e) {
      const double shape_turn = std::remainder(shape(e) - shape(e - 1) - (base(e) - base(e - 1)), 2.0 * M_PI);
      const double rest_turn =
          std::remainder(rest(e) - rest(e - 1) - (rest_base(e) - rest_base(e - 1)), 2.0 * M_PI);
      EXPECT_NEAR(rest_turn, o.restStd() / o.perturbation_std * shape_turn, 1e-12);
    }
  }
}

// Why a stiff rope's copies rest where they lie (docs/robustness.md, "Shape and rest shape"): a
// copy lying off its rest shape pushes its masses with a fraction of their friction μ when the
// rope is soft and creeps back over seconds, and with many times μ when it is stiff and springs
// back at once. Smooth Coulomb friction holds nothing still, so the test lets them lie free.
TEST(Ensemble, ACopyOffItsRestShapeCreepsBackWhenSoftAndSpringsBackWhenStiff) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  EnsembleOptions options{8, 0.2, 3};
  options.rest_perturbation_std = 0.0;  // every copy rests in the nominal shape
  options.bending_std = options.friction_std = 0.0;
  const Dynamics dynamics(SymplecticEuler(1e-3));
  const auto turning = [](const Eigen::Matrix2Xd& x) {
    const Eigen::VectorXd a = edgeAngles(x);
    Eigen::VectorXd t(a.size() - 1);
    for (Eigen::Index e = 1; e < a.size(); ++e) t(e - 1) = std::remainder(a(e) - a(e - 1), 2.0 * M_PI);
    return t;
  };
  const Eigen::VectorXd rest_turning = turning(nominal);
  struct Response {
    double force = 0.0;       // the largest bending force on a mass at the start, in units of μ
    double least_left = 1.0;  // the share of the turning-angle offset left after 1 s lying free:
    double most_left = 0.0;   // the least and the most over the copies
  };
  const auto response = [&](double bending_stiffness) {
    RodMaterial material;
    material.bending_stiffness = bending_stiffness;
    Response r;
    for (int i = 1; i < 8; ++i) {
      const RodSystem s = perturbedSystem(material, nominal, options, EnsemblePurpose::kEvaluation, i);
      Eigen::Matrix2Xd force = Eigen::Matrix2Xd::Zero(2, 20);
      BendingForce().addForce(s.rod, s.initial, force, nullptr);
      r.force = std::max(r.force, force.colwise().norm().maxCoeff() / material.friction);
      RodState state = s.initial;
      RodState next(20);
      DynamicsData data(20);
      for (int t = 0; t < 1000; ++t) {
        EXPECT_EQ(dynamics.step(s.rod, state, {}, next, data), StepStatus::kOk);
        std::swap(state, next);
      }
      const double left =
          (turning(state.x) - rest_turning).norm() / (turning(s.initial.x) - rest_turning).norm();
      r.least_left = std::min(r.least_left, left);
      r.most_left = std::max(r.most_left, left);
    }
    return r;
  };
  const Response soft = response(1e-5);     // the S task's rope
  const Response stiff = response(1.2e-2);  // the steel wire
  EXPECT_LT(soft.force, 0.5);               // 0.13
  EXPECT_GT(stiff.force, 50.0);             // 150
  EXPECT_GT(soft.least_left, 0.3);          // 0.40–0.57 left after 1 s
  EXPECT_LT(stiff.most_left, 0.05);         // 0.002–0.02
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

TEST(Ensemble, MaterialFactorsAreTheDrawnLogNormalsAndTheNominalKeepsItsMaterial) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  RodMaterial material;
  material.bending_stiffness = 1e-5;
  material.friction = 0.3;
  EnsembleOptions options{400, 0.2, 6};
  options.bending_std = 0.2;
  options.friction_std = 0.1;
  const auto systems = makeEnsemble(material, nominal, options, EnsemblePurpose::kOptimization);
  EXPECT_EQ(systems[0].rod.material().bending_stiffness, 1e-5);
  EXPECT_EQ(systems[0].rod.material().friction, 0.3);
  double sum_a = 0.0, sum_a2 = 0.0, sum_m2 = 0.0, cross = 0.0;
  for (std::size_t i = 1; i < systems.size(); ++i) {
    const RodMaterial& m = systems[i].rod.material();
    // Exactly the factors drawn for this system: the function that draws them is the same.
    EXPECT_EQ(m.bending_stiffness,
              perturbedMaterial(material, options, EnsemblePurpose::kOptimization, static_cast<int>(i))
                  .bending_stiffness);
    // Only α and μ are perturbed.
    EXPECT_EQ(m.mass, material.mass);
    EXPECT_EQ(m.stretch_stiffness, material.stretch_stiffness);
    EXPECT_EQ(m.bending_damping, material.bending_damping);
    const double za = std::log(m.bending_stiffness / material.bending_stiffness) / 0.2;
    const double zm = std::log(m.friction / material.friction) / 0.1;
    sum_a += za;
    sum_a2 += za * za;
    sum_m2 += zm * zm;
    cross += za * zm;
  }
  const double n = static_cast<double>(systems.size() - 1);
  // Standard normals: mean 0 (standard error 0.05), variance 1 (0.07), independent; 4 errors.
  EXPECT_NEAR(sum_a / n, 0.0, 0.2);
  EXPECT_NEAR(sum_a2 / n, 1.0, 0.28);
  EXPECT_NEAR(sum_m2 / n, 1.0, 0.28);
  EXPECT_NEAR(cross / n, 0.0, 0.2);
  // The material draws do not move the shape draws: the same shapes as without them.
  EnsembleOptions shapes_only = options;
  shapes_only.bending_std = shapes_only.friction_std = 0.0;
  const auto plain = makeEnsemble(material, nominal, shapes_only, EnsemblePurpose::kOptimization);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(plain[i].initial.x, systems[i].initial.x);
  EXPECT_EQ(plain[3].rod.material().bending_stiffness, material.bending_stiffness);
}

TEST(Ensemble, RigidFitPlacesACopyOnTheNominalRopeAndFromStartRebuildsItFromMassZero) {
  const Eigen::Matrix2Xd nominal = nominalShape(sampleInitial(), 0.02);
  EnsembleOptions from_start{64, 0.2, 8};
  from_start.placement = Placement::kFromStart;
  EnsembleOptions fitted = from_start;
  fitted.placement = Placement::kRigidFit;
  double end_offset_start = 0.0;
  double end_offset_fitted = 0.0;
  for (int i = 1; i < 64; ++i) {
    const Eigen::Matrix2Xd a = perturbedShape(nominal, from_start, EnsemblePurpose::kEvaluation, i);
    const Eigen::Matrix2Xd b = perturbedShape(nominal, fitted, EnsemblePurpose::kEvaluation, i);
    EXPECT_EQ(a.col(0), nominal.col(0));
    // The same rope (same edge lengths and turning angles), moved rigidly...
    for (int e = 0; e + 1 < 20; ++e) {
      EXPECT_NEAR((b.col(e + 1) - b.col(e)).norm(), 0.02, 1e-14);
    }
    EXPECT_NEAR(
        (edgeAngles(b).tail(18) - edgeAngles(b).head(18) - edgeAngles(a).tail(18) + edgeAngles(a).head(18))
            .cwiseAbs()
            .maxCoeff(),
        0.0, 1e-12);
    // ...onto the nominal rope: same centroid, and no rotation lowers the squared distance.
    EXPECT_LT((b.rowwise().mean() - nominal.rowwise().mean()).norm(), 1e-15);
    const auto spread = [&](double angle) {
      Eigen::Matrix2d r;
      r << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
      const Eigen::Vector2d c = b.rowwise().mean();
      return ((r * (b.colwise() - c)).colwise() + c - nominal).squaredNorm();
    };
    EXPECT_LE(spread(0.0), spread(1e-3));
    EXPECT_LE(spread(0.0), spread(-1e-3));
    end_offset_start += (a.col(19) - nominal.col(19)).norm() / 63.0;
    end_offset_fitted += (b.col(19) - nominal.col(19)).norm() / 63.0;
  }
  // From mass 0 the far end wanders off by centimetres; fitted it stays closer.
  EXPECT_GT(end_offset_start, 0.01);
  EXPECT_LT(end_offset_fitted, 0.5 * end_offset_start);
}

TEST(Polyline, BestRigidFitRecoversAKnownMotion) {
  const Eigen::Matrix2Xd points = sampleInitial();
  RigidMotion motion;
  motion.rotation << std::cos(0.7), -std::sin(0.7), std::sin(0.7), std::cos(0.7);
  motion.translation = Eigen::Vector2d(0.3, -0.1);
  const RigidMotion found = bestRigidFit(points, motion.apply(points));
  EXPECT_LT((found.rotation - motion.rotation).norm(), 1e-14);
  EXPECT_LT((found.translation - motion.translation).norm(), 1e-14);
  EXPECT_LT((found.apply(points) - motion.apply(points)).norm(), 1e-14);
}

}  // namespace
}  // namespace dloplan
