// Physical validation of the rod model: each test compares with a number from theory.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "dloplan/control/rollout.hpp"
#include "dloplan/model/forces.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/stability.hpp"
#include "dloplan/model/step.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "support/fixtures.hpp"

namespace dloplan {
namespace {

using std::numbers::pi;

// A smooth curved rope: an arc of `turn` radians, 20 masses 2 cm apart.
Eigen::Matrix2Xd arcShape(int n, double h, double turn) {
  Eigen::VectorXd angles(n - 1);
  for (int e = 0; e < n - 1; ++e) angles(e) = turn * (e - 0.5 * (n - 2)) / (n - 1);
  return polylineFromAngles(Eigen::Vector2d(0.1, -0.2), angles, Eigen::VectorXd::Constant(n - 1, h));
}

Eigen::Matrix2Xd straightShape(int n, double h) {
  return polylineFromAngles(Eigen::Vector2d::Zero(), Eigen::VectorXd::Zero(n - 1),
                            Eigen::VectorXd::Constant(n - 1, h));
}

// Runs `steps` free steps (no grasp) and calls `observe(t, state)` after each.
template <class Observe>
void runFree(const SymplecticEuler& integrator, const Rod& rod, RodState& state, int steps,
             Observe&& observe) {
  RodState next(rod.numMasses());
  StepData data(rod.numMasses());
  for (int t = 1; t <= steps; ++t) {
    integrator.step(rod, state, {}, next, data);
    std::swap(state, next);
    observe(t, state);
  }
}

// ---- Rest ------------------------------------------------------------------------------

TEST(Physics, CurvedRopeInItsRestShapeStaysPut) {
  RodMaterial material;
  material.bending_stiffness = 1e-2;  // the stiffest material of the paper
  const Eigen::Matrix2Xd shape = arcShape(20, 0.02, 2.5);
  const RodSystem system = restingSystem(material, shape);
  const SymplecticEuler integrator(1e-3);

  // Free, and held still by a gripper with zero twist: 1 s either way.
  for (const bool held : {false, true}) {
    RodState state = system.initial;
    RodState next(20);
    StepData data(20);
    const std::array<GripperCommand, 1> grip{GripperCommand{6, Eigen::Vector3d::Zero()}};
    double worst = 0.0;
    for (int t = 0; t < 1000; ++t) {
      integrator.step(system.rod, state,
                      held ? std::span<const GripperCommand>(grip) : std::span<const GripperCommand>{}, next,
                      data);
      std::swap(state, next);
      worst = std::max(worst, (state.x - shape).cwiseAbs().maxCoeff());
    }
    EXPECT_LT(worst, 1e-12) << (held ? "held" : "free");
  }
}

// ---- Energy ----------------------------------------------------------------------------

struct EnergyRecord {
  double max_error = 0.0;   // max |E − E0| / E0
  double mean_error = 0.0;  // mean |E − E0| / E0
  double drift = 0.0;       // |mean E over the last tenth − mean over the first tenth| / E0
};

EnergyRecord energyRun(double dt, int steps) {
  RodMaterial material;
  material.friction = 0.0;
  material.bending_damping = 0.0;
  material.bending_stiffness = 1e-3;
  const Rod rod = Rod::restingIn(material, arcShape(20, 0.02, 1.0));
  // Released from a deformed shape: more bent than at rest, and stretched by 0.5 %.
  RodState state(20);
  state.x = arcShape(20, 0.0201, 2.0);
  const double e0 = totalEnergy(rod, state);
  EnergyRecord record;
  const int tenth = steps / 10;
  double first = 0.0;
  double last = 0.0;
  runFree(SymplecticEuler(dt), rod, state, steps, [&](int t, const RodState& s) {
    const double e = totalEnergy(rod, s);
    record.max_error = std::max(record.max_error, std::abs(e - e0) / e0);
    record.mean_error += std::abs(e - e0) / e0 / steps;
    if (t <= tenth) first += e;
    if (t > steps - tenth) last += e;
  });
  record.drift = std::abs(last - first) / tenth / e0;
  return record;
}

TEST(Physics, EnergyIsConservedWithoutFrictionWithinABoundThatShrinksWithDt) {
  // Symplectic Euler keeps the energy error bounded and O(Δt) once Δt ω_max << 1 (ω_max ≈ 450
  // rad/s here: Δt ω_max = 0.18, 0.09, 0.045), so halving Δt halves it.
  const EnergyRecord coarse = energyRun(4e-4, 100000);
  const EnergyRecord fine = energyRun(2e-4, 100000);
  const EnergyRecord finer = energyRun(1e-4, 100000);
  EXPECT_NEAR(fine.max_error / coarse.max_error, 0.5, 0.05);
  EXPECT_NEAR(finer.max_error / fine.max_error, 0.5, 0.05);
  // At the paper's Δt (Δt ω_max = 0.45) still bounded: a few percent, no drift, 10^5 steps.
  const EnergyRecord paper = energyRun(1e-3, 100000);
  EXPECT_LT(paper.max_error, 0.05);
  for (const EnergyRecord& r : {paper, coarse, fine, finer}) EXPECT_LT(r.drift, 0.1 * r.max_error);
  RecordProperty("energy_error", std::to_string(paper.max_error) + " " + std::to_string(coarse.max_error) +
                                     " " + std::to_string(fine.max_error) + " " +
                                     std::to_string(finer.max_error));
}

// ---- Discrete Euler buckling -----------------------------------------------------------

// Smallest eigenvalue of the elastic Hessian of a straight pinned–pinned rod of n edges of
// rest length h, in equilibrium under end load P (edges compressed by P/k). Mass 0 is pinned,
// mass n rolls along the axis. At a straight configuration axial (x) and transverse (y)
// coordinates decouple exactly, and buckling is transverse, so the y block of the free masses
// 1..n−1 decides; solving it alone keeps the stiff axial springs (k up to 1e12) from
// swamping the eigenvalue in rounding.
double smallestEigenvalue(const Rod& rod, double load) {
  const int n = rod.numEdges();
  const double h = rod.restLengths()(0);
  const double compressed = h - load / rod.material().stretch_stiffness;
  RodState state(n + 1);
  state.x = straightShape(n + 1, compressed);
  ForceJacobians jac(n + 1);
  Eigen::Matrix2Xd force = Eigen::Matrix2Xd::Zero(2, n + 1);
  StretchForce().addForce(rod, state, force, &jac);
  BendingForce().addForce(rod, state, force, &jac);
  const Eigen::MatrixXd hessian = -jac.dx.toDense();
  Eigen::MatrixXd transverse(n - 1, n - 1);
  for (int a = 1; a < n; ++a) {
    for (int b = 1; b < n; ++b) {
      transverse(a - 1, b - 1) = hessian(2 * a + 1, 2 * b + 1);
      EXPECT_EQ(hessian(2 * a, 2 * b + 1), 0.0) << "axial and transverse coordinates couple";
    }
  }
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(transverse, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .minCoeff();
}

// The load at which the smallest eigenvalue crosses zero, by bisection.
double criticalLoad(const Rod& rod, double upper) {
  double lo = 0.0;
  double hi = upper;
  EXPECT_GT(smallestEigenvalue(rod, lo), 0.0);
  EXPECT_LT(smallestEigenvalue(rod, hi), 0.0);
  for (int k = 0; k < 200 && hi - lo > 1e-14 * hi; ++k) {
    const double mid = 0.5 * (lo + hi);
    (smallestEigenvalue(rod, mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Rod straightRod(int edges, double length, double stretch_stiffness) {
  RodMaterial material;
  material.bending_stiffness = 1.4e-4;
  material.stretch_stiffness = stretch_stiffness;
  return Rod::restingIn(material, straightShape(edges + 1, length / edges));
}

TEST(Physics, DiscreteEulerBucklingLoad) {
  const double length = 0.38;
  const double ei = 1.4e-4;
  const double continuum = pi * pi * ei / (length * length);
  double previous_error = 0.0;
  for (const int n : {10, 20, 40, 80}) {
    const double h = length / n;
    const double s = std::sin(pi / (2.0 * n));
    const double discrete = 4.0 * ei / (h * h) * s * s;

    // Nearly inextensible springs (P/(k h) < 2e-7): the discrete Euler load itself. (Stiffer
    // still, the compression P/k drowns in the positions' rounding.)
    const double stiff = criticalLoad(straightRod(n, length, 1e7), 2.0 * discrete);
    EXPECT_NEAR(stiff / discrete, 1.0, 1e-6) << "n = " << n;

    // The default springs shorten the rod under load: P (1 − P/(k h)) = P_n exactly.
    const double k = RodMaterial{}.stretch_stiffness;
    const double extensible = 0.5 * k * h * (1.0 - std::sqrt(1.0 - 4.0 * discrete / (k * h)));
    const double measured = criticalLoad(straightRod(n, length, k), 2.0 * discrete);
    EXPECT_NEAR(measured / extensible, 1.0, 1e-6) << "n = " << n;
    EXPECT_GT(std::abs(measured / discrete - 1.0), 1e-6) << "the extensible correction is visible";

    // The measured load tends to π² EI / L²: its error is −π²/(12 n²) + O(n⁻⁴), a quarter per
    // doubling of n.
    const double error = stiff / continuum - 1.0;
    EXPECT_LT(error, 0.0);
    EXPECT_NEAR(error / (-pi * pi / (12.0 * n * n)), 1.0, 0.02) << "n = " << n;
    if (previous_error != 0.0) {
      EXPECT_NEAR(error / previous_error, 0.25, 0.01) << "n = " << n;
    }
    previous_error = error;
    RecordProperty("buckling_n" + std::to_string(n), std::to_string(stiff) + " N (P_n " +
                                                         std::to_string(discrete) + ", continuum " +
                                                         std::to_string(continuum) + ")");
  }
}

// ---- Time-step stability ---------------------------------------------------------------

// Largest velocity over `steps` free steps from the rest shape with tiny random velocities.
double growth(const Rod& rod, const Eigen::Matrix2Xd& shape, double dt, int steps) {
  RodState state(rod.numMasses());
  state.x = shape;
  std::mt19937 rng(3);
  std::normal_distribution<double> normal(0.0, 1e-9);
  for (Eigen::Index i = 0; i < state.v.size(); ++i) state.v.data()[i] = normal(rng);
  const double v0 = state.v.norm();
  double worst = 0.0;
  runFree(SymplecticEuler(dt), rod, state, steps, [&](int, const RodState& s) {
    worst = std::max(worst, std::isfinite(s.v.norm()) ? s.v.norm() : std::numeric_limits<double>::infinity());
  });
  return worst / v0;
}

TEST(Physics, StepIsStableBelowAndUnstableAboveTheComputedBound) {
  // Friction alone commutes with the stiffness: the bound is exact.
  for (const double friction : {0.0, 0.5}) {
    RodMaterial material;
    material.friction = friction;
    material.bending_stiffness = 1e-2;
    material.bending_damping = 0.0;
    const Eigen::Matrix2Xd shape = arcShape(20, 0.02, 2.0);
    const Rod rod = Rod::restingIn(material, shape);
    const StabilityEstimate estimate = estimateStability(rod, shape);
    ASSERT_TRUE(estimate.exact);
    EXPECT_LT(growth(rod, shape, 0.98 * estimate.max_dt, 20000), 100.0) << "μ = " << friction;
    EXPECT_GT(growth(rod, shape, 1.02 * estimate.max_dt, 2000), 1e6) << "μ = " << friction;
  }
}

TEST(Physics, HighestFrequencyOfAStraightSpringChainIsTheClosedForm) {
  // Without bending a straight free chain of n masses has the longitudinal modes
  // ω_j² = (4k/m) sin²(jπ/(2n)), j = 0 … n − 1 (transverse stiffness is zero there), so the
  // highest is (4k/m) cos²(π/(2n)).
  for (const int n : {2, 5, 20}) {
    RodMaterial material;
    material.bending_stiffness = 0.0;
    const Eigen::Matrix2Xd shape = straightShape(n, 0.02);
    const StabilityEstimate estimate = estimateStability(Rod::restingIn(material, shape), shape);
    const double expected =
        std::sqrt(4.0 * material.stretch_stiffness / material.mass) * std::cos(pi / (2.0 * n));
    EXPECT_NEAR(estimate.omega_max / expected, 1.0, 1e-10) << "n = " << n;
  }
}

TEST(Physics, InternalDampingKeepsTheBoundSafeAndCloseToTheTrueLimit) {
  // With internal damping the bound pairs the largest frequency with the largest damping rate:
  // stable below it, and the true limit less than 30 % above (measured: 0–24 %, docs/model.md).
  for (const double bending_damping : {2e-6, 2e-5}) {
    for (const double stretch_damping : {0.0, 5.0, 20.0}) {
      RodMaterial material;
      material.bending_stiffness = 1e-2;
      material.bending_damping = bending_damping;
      material.stretch_damping = stretch_damping;
      const Eigen::Matrix2Xd shape = arcShape(20, 0.02, 2.0);
      const Rod rod = Rod::restingIn(material, shape);
      const StabilityEstimate estimate = estimateStability(rod, shape);
      EXPECT_GT(estimate.damping, material.friction / (material.mass * material.friction_smoothing));
      EXPECT_LT(growth(rod, shape, 0.98 * estimate.max_dt, 20000), 100.0)
          << "β = " << bending_damping << ", c = " << stretch_damping;
      EXPECT_GT(growth(rod, shape, 1.3 * estimate.max_dt, 4000), 1e6)
          << "β = " << bending_damping << ", c = " << stretch_damping;
    }
  }
}

TEST(Physics, DefaultMaterialLeavesAStabilityMargin) {
  // docs/model.md: the default mass and stiffness keep Δt = 1e-3 s about twice inside the
  // bound, even for the paper's steel wire.
  RodMaterial material;
  material.bending_stiffness = 1.2e-2;
  const Eigen::Matrix2Xd shape = straightShape(20, 0.02);
  const StabilityEstimate estimate = estimateStability(Rod::restingIn(material, shape), shape);
  EXPECT_GT(estimate.max_dt, 2.0e-3);
  EXPECT_LT(estimate.max_dt, 2.5e-3);
}

// ---- Friction --------------------------------------------------------------------------

TEST(Physics, SlidingRopeStopsAsTheFrictionLawPredicts) {
  // A heavy rope (1 kg per mass) slides long enough to resolve the law at Δt = 1e-3; the
  // default mass only shortens the time scale m d / μ.
  RodMaterial material;
  material.mass = 1.0;
  material.friction = 0.3;
  const double m = material.mass;
  const double mu = material.friction;
  const double d = material.friction_smoothing;
  const double v0 = 0.5;
  const Eigen::Vector2d direction(std::cos(0.3), std::sin(0.3));
  const Eigen::Matrix2Xd shape = arcShape(20, 0.02, 1.0);
  const Rod rod = Rod::restingIn(material, shape);

  // m dv/dt = −μ v / sqrt(v² + d²): the distance to stop is (m/μ) ∫₀^v0 sqrt(v² + d²) dv and
  // the time from v0 to v is (m/μ) [F(v0) − F(v)], F(v) = s − d ln((d + s)/v), s = sqrt(v² + d²).
  const auto primitive = [&](double v) {
    const double s = std::sqrt(v * v + d * d);
    return 0.5 * (v * s + d * d * std::log(v + s));
  };
  const double stop_distance = (m / mu) * (primitive(v0) - primitive(0.0));
  const auto timeTo = [&](double v) {
    const auto f = [&](double w) {
      const double s = std::sqrt(w * w + d * d);
      return s - d * std::log((d + s) / w);
    };
    return (m / mu) * (f(v0) - f(v));
  };

  double previous_error = 0.0;
  for (const double dt : {1e-3, 1e-4}) {
    RodState state(20);
    state.x = shape;
    for (int i = 0; i < 20; ++i) state.v.col(i) = v0 * direction;
    const int steps = static_cast<int>(std::lround(8.0 / dt));
    double crossed_tenth = -1.0;
    runFree(SymplecticEuler(dt), rod, state, steps, [&](int t, const RodState& s) {
      if (crossed_tenth < 0.0 && s.v.col(0).norm() < 0.1 * v0) crossed_tenth = t * dt;
    });
    // Below v1 = v0/10 the deceleration is at least μ v / (m sqrt(v1² + d²)): an exponential
    // tail bounds the speed that is left at the end.
    const double v1 = 0.1 * v0;
    const double tail = v1 * std::exp(-mu * (steps * dt - crossed_tenth) / (m * std::sqrt(v1 * v1 + d * d)));
    const Eigen::Vector2d moved = state.x.col(7) - shape.col(7);
    const double distance_error = std::abs(moved.norm() / stop_distance - 1.0);
    EXPECT_LT(distance_error, 2.0 * dt) << "dt = " << dt;
    EXPECT_NEAR(crossed_tenth, timeTo(0.1 * v0), 2.0 * dt) << "dt = " << dt;
    EXPECT_LT((moved.normalized() - direction).norm(), 1e-9);
    EXPECT_LT(state.v.colwise().norm().maxCoeff(), 1.01 * tail);
    EXPECT_LT(tail, 1e-7);  // at rest, for any practical purpose
    if (previous_error > 0.0) {
      EXPECT_LT(distance_error, 0.2 * previous_error) << "first order in dt";
    }
    previous_error = distance_error;
  }
}

// ---- Frame invariance ------------------------------------------------------------------

TEST(Physics, RotatingAndTranslatingTheTaskMovesTheTrajectoryRigidly) {
  const double angle = 1.1;
  const Eigen::Vector2d shift(0.3, -0.7);
  Eigen::Matrix2d rot;
  rot << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);

  RodMaterial material;
  material.bending_stiffness = 1e-4;
  // A rope as a camera would see it. (From a crumpled start, buckling amplifies rounding
  // differences exponentially, ×4 per 0.1 s, which is the sensitivity the robust objective
  // exists to avoid, not a frame dependence.)
  const Eigen::Matrix2Xd initial = arcShape(20, 0.02, 1.5);
  const Eigen::Matrix2Xd moved_initial = (rot * initial).colwise() + shift;
  const EnsembleOptions options{3, 0.2, 9};
  const auto systems =
      makeEnsemble(material, nominalShape(initial, 0.02), options, EnsemblePurpose::kOptimization);
  const auto moved_systems =
      makeEnsemble(material, nominalShape(moved_initial, 0.02), options, EnsemblePurpose::kOptimization);

  const GraspSequence sequence = {GraspStep{{0}}, GraspStep{{3, 18}}, GraspStep{{12}}};
  const ControlSchedule schedule(sequence, 0.4, 2, 1e-3);
  std::mt19937 rng(2);
  std::normal_distribution<double> normal(0.0, 0.1);
  Eigen::VectorXd theta(schedule.parameterCount());
  for (Eigen::Index i = 0; i < theta.size(); ++i) theta(i) = normal(rng);
  // Twists transform as (vx, vy) → R (vx, vy), ω → ω, coefficient by coefficient.
  Eigen::VectorXd moved_theta = theta;
  for (int k = 0; k < schedule.numSteps(); ++k) {
    for (int g = 0; g < schedule.numGrippers(k); ++g) {
      for (int j = 0; j < schedule.pieces(); ++j) {
        for (int a = 0; a < 4; ++a) {
          const int ix = schedule.offset(k, g, 0, j) + a;
          const int iy = schedule.offset(k, g, 1, j) + a;
          const Eigen::Vector2d v = rot * Eigen::Vector2d(theta(ix), theta(iy));
          moved_theta(ix) = v.x();
          moved_theta(iy) = v.y();
        }
      }
    }
  }

  const SymplecticEuler integrator(1e-3);
  for (std::size_t i = 0; i < systems.size(); ++i) {
    std::vector<Eigen::Matrix2Xd> frames;
    simulateRollout(integrator, systems[i].rod, systems[i].initial, schedule, theta,
                    [&](int, const RodState& s, std::span<const GripperCommand>) { frames.push_back(s.x); });
    double worst = 0.0;
    std::size_t frame = 0;
    const RolloutResult result =
        simulateRollout(integrator, moved_systems[i].rod, moved_systems[i].initial, schedule, moved_theta,
                        [&](int, const RodState& s, std::span<const GripperCommand>) {
                          const Eigen::Matrix2Xd expected = (rot * frames[frame++]).colwise() + shift;
                          worst = std::max(worst, (s.x - expected).cwiseAbs().maxCoeff());
                        });
    EXPECT_FALSE(result.diverged);
    EXPECT_EQ(frame, frames.size());
    EXPECT_LT(worst, 1e-9) << "system " << i;
    // The motion is not trivial: the rope really moved.
    EXPECT_GT((frames.back() - frames.front()).cwiseAbs().maxCoeff(), 0.01);
  }
}

}  // namespace
}  // namespace dloplan
