#include "dloplan/mppi/batch_rollout.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#if defined(__SSE2__)
#include <xmmintrin.h>
#endif

#include "common/floating_point.hpp"
#include "dloplan/control/random_controls.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/task.hpp"

namespace dloplan {
namespace {

// What a test problem adds to the bundled S task's defaults.
struct Variant {
  bool material_perturbations = false;  // α and μ differ per system
  double stretch_damping = 0.0;
  double bending_damping = RodMaterial{}.bending_damping;
  Placement placement = Placement::kFromStart;
};

// The paper's setting: S task, 8 systems, 3 grasps (of 1 s unless `duration` says otherwise)
// at Δt = 1 ms.
RobustProblem paperProblem(double duration = 1.0, const Variant& variant = {}) {
  const Task task = loadTask(std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json");
  PlanningTask planning = task.planningTask();
  planning.duration = duration;
  planning.material.stretch_damping = variant.stretch_damping;
  planning.material.bending_damping = variant.bending_damping;
  planning.ensemble.placement = variant.placement;
  if (variant.material_perturbations) planning.ensemble.bending_std = planning.ensemble.friction_std = 0.3;
  return planning.problem({GraspStep{{0}}, GraspStep{{18}}, GraspStep{{6}}});
}

// Random smooth controls of about `scale` m/s.
Eigen::MatrixXf randomControls(const ControlSchedule& schedule, int count, unsigned seed,
                               float scale = 0.05F) {
  return randomSmoothControls(schedule, count, seed, scale);
}

// Final positions and costs of the float32 kernel against the double reference, for `samples`
// random controls of `scale` m/s over grasps of `duration` s.
struct Agreement {
  double median = 0.0;  // of the final-position error (max over masses) / rope length
  double p99 = 0.0;
  double worst = 0.0;
  double worst_cost = 0.0;  // relative
};
Agreement agreement(double duration, int samples, float scale, const Variant& variant = {}) {
  const RobustProblem problem = paperProblem(duration, variant);
  const BatchRollout batch(problem);
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), samples, 1, scale);
  std::vector<Eigen::Matrix2Xd> positions;
  batch.finalPositions(thetas, positions);
  Eigen::VectorXd costs;
  batch.evaluate(thetas, costs);
  const double length = problem.systems().front().rod.length();
  std::vector<double> errors;
  Agreement out;
  for (int k = 0; k < samples; ++k) {
    const Eigen::VectorXd theta = thetas.col(k).cast<double>();
    for (int i = 0; i < problem.numSystems(); ++i) {
      const RodSystem& s = problem.systems()[static_cast<std::size_t>(i)];
      const RolloutResult ref =
          simulateRollout(problem.integrator(), s.rod, s.initial, problem.schedule(), theta);
      EXPECT_FALSE(ref.diverged);
      const Eigen::Matrix2Xd& x = positions[static_cast<std::size_t>(k * problem.numSystems() + i)];
      errors.push_back((x - ref.final_state.x).colwise().norm().maxCoeff() / length);
    }
    const double reference = problem.cost(theta);
    out.worst_cost = std::max(out.worst_cost, std::abs(costs(k) - reference) / reference);
  }
  std::sort(errors.begin(), errors.end());
  out.median = errors[errors.size() / 2];
  out.p99 = errors[errors.size() * 99 / 100];
  out.worst = errors.back();
  return out;
}

// Over a short horizon (3 × 20 ms) the float32 kernel reproduces the double reference to float
// precision, state and cost.
TEST(BatchRollout, Float32MatchesTheDoubleReference) {
  const Agreement a = agreement(0.02, 24, 0.05F);
  EXPECT_LT(a.median, 1e-7);
  EXPECT_LT(a.worst, 1e-6);
  EXPECT_LT(a.worst_cost, 1e-5);
}

// Issue 4's "same problem in both stages" over the paper's whole 3 s horizon: random smooth
// controls of 1 cm/s (MPPI's σ), 32 of them on the 8 systems. The kernel stores displacements
// from the initial shape, which starts as an exact float equilibrium; storing positions gave a
// median of 1.2e-5 and a 99th percentile of 3e-4 here. (Faster pushes buckle the band and the
// dynamics turn chaotic: a 1e-9 m nudge of the double reference moves the end by up to 5e-4 of
// the length at 2 cm/s; build/bench/dloplan_bench_float_agreement, docs/results.md.)
TEST(BatchRollout, Float32MatchesTheDoubleReferenceOverTheWholeHorizon) {
  const Agreement a = agreement(1.0, 32, 0.01F);
  RecordProperty("median_relative_error", std::to_string(a.median));
  RecordProperty("p99_relative_error", std::to_string(a.p99));
  EXPECT_LT(a.median, 1e-5);
  EXPECT_LT(a.p99, 1e-4);
  EXPECT_LT(a.worst_cost, 1e-3);
}

// Each system's own α and μ, both damping terms, with and without bending damping, and copies
// placed by rigid fit.
const Variant kVariants[] = {
    {true, 0.0, 2e-6, Placement::kFromStart},
    {true, 5.0, 2e-6, Placement::kRigidFit},
    {false, 5.0, 0.0, Placement::kRigidFit},
    {false, 0.0, 0.0, Placement::kFromStart},
};

// Every variant: the same agreement.
TEST(BatchRollout, Float32MatchesTheDoubleReferenceForEveryModelVariant) {
  for (const Variant& v : kVariants) {
    const Agreement a = agreement(0.02, 16, 0.05F, v);
    EXPECT_LT(a.median, 1e-7) << v.material_perturbations << " " << v.stretch_damping << " "
                              << v.bending_damping;
    EXPECT_LT(a.worst, 1e-6);
    EXPECT_LT(a.worst_cost, 1e-5);
  }
  // The systems really differ in α and μ.
  const RobustProblem problem = paperProblem(0.02, kVariants[0]);
  EXPECT_NE(problem.systems()[1].rod.material().friction, problem.systems()[2].rod.material().friction);
  EXPECT_NE(problem.systems()[1].rod.material().bending_stiffness,
            problem.systems()[2].rod.material().bending_stiffness);
}

// The same variants over a longer horizon (3 × 0.3 s) at MPPI's σ: within the whole horizon's
// bounds above (the 60 ms check alone said nothing about the drift).
TEST(BatchRollout, Float32MatchesTheDoubleReferenceForEveryModelVariantOverALongerHorizon) {
  for (const Variant& v : kVariants) {
    const Agreement a = agreement(0.3, 8, 0.01F, v);
    EXPECT_LT(a.median, 1e-5) << v.material_perturbations << " " << v.stretch_damping << " "
                              << v.bending_damping;
    EXPECT_LT(a.p99, 1e-4);
    EXPECT_LT(a.worst_cost, 1e-3);
  }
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

// MPPI's early iterations: on the first k systems, each sample's cost is the mean over exactly
// those systems, with the bits that a rollout of a problem made of them alone gives.
TEST(BatchRollout, OnTheFirstSystemsCostsEqualAProblemOfThoseSystemsAlone) {
  const RobustProblem problem = paperProblem(0.05, {.material_perturbations = true});
  const BatchRollout batch(problem);
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), 7, 3);
  Eigen::VectorXd all;
  batch.evaluate(thetas, all, 2);
  Eigen::VectorXd by_default;
  batch.evaluate(thetas, by_default, 2, 0);
  EXPECT_EQ(all, by_default);
  Eigen::VectorXd capped;
  batch.evaluate(thetas, capped, 2, problem.numSystems() + 5);  // more than there are: all
  EXPECT_EQ(all, capped);
  for (const int k : {1, 2, 5}) {
    const std::vector<RodSystem> first(problem.systems().begin(), problem.systems().begin() + k);
    const RobustProblem few(first, problem.schedule(), problem.objective(), problem.integrator(),
                            problem.limits());
    Eigen::VectorXd alone;
    BatchRollout(few).evaluate(thetas, alone, 1);
    Eigen::VectorXd subset;
    batch.evaluate(thetas, subset, 2, k);
    EXPECT_EQ(subset, alone) << k << " systems";
    EXPECT_NE(subset, all) << k << " systems";  // the perturbed copies do count
    EXPECT_EQ(batch.massStepsPerSample(k), batch.massStepsPerSample() * k / problem.numSystems());
  }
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

#if defined(__SSE2__)
// The kernel runs in the same floating-point mode whatever the caller's (subnormals flushed),
// and gives the caller's mode back (ScopedFlushSubnormals is tested on its own).
TEST(BatchRollout, ResultDoesNotDependOnTheCallersFloatingPointModeAndRestoresIt) {
  const RobustProblem problem = paperProblem();
  const BatchRollout batch(problem);
  const Eigen::MatrixXf thetas = randomControls(problem.schedule(), 3, 11);
  constexpr unsigned int kControl = ~0x3FU;  // MXCSR without the sticky exception flags
  constexpr unsigned int kFlush =
      ScopedFlushSubnormals::kFlushToZero | ScopedFlushSubnormals::kDenormalsAreZero;
  const unsigned int original = _mm_getcsr();
  _mm_setcsr(original & ~kFlush);
  Eigen::VectorXd plain;
  batch.evaluate(thetas, plain, 1);
  EXPECT_EQ(_mm_getcsr() & kControl, (original & ~kFlush) & kControl);
  _mm_setcsr(original | kFlush);  // the caller flushes subnormals itself
  Eigen::VectorXd flushed;
  batch.evaluate(thetas, flushed, 1);
  EXPECT_EQ(_mm_getcsr() & kControl, (original | kFlush) & kControl);
  _mm_setcsr(original);
  EXPECT_EQ(plain, flushed);
}
#endif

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
