// The model's regime (docs/robustness.md): how sensitive a simple pull and push are to a tiny
// change of the rope's initial shape, how far a released rope slides on, and how far it
// stretches, for a list of materials. A straight pearl band (α 1e-5, μ 0.3, 20 masses 2 cm
// apart) is grasped at point 18 for 1 s, then released and left to settle for 1 s.
//
//   dloplan_bench_regime [--ropes N] [--std RAD] [--settle S]
//
// For each material and motion it prints: the largest final deviation of any mass from the
// unperturbed rope over N ropes whose edge directions are off by σ (default 8 ropes, 1e-4 rad),
// at release and after settling; the amplification (that deviation over the largest initial
// displacement); how far the nominal rope moves after release and how long until every mass is
// slower than 1 mm/s; the largest strain; the stable time step.

#include <fmt/format.h>

#include <Eigen/Core>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dloplan/control/rollout.hpp"
#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/stability.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace {

using namespace dloplan;

struct Variant {
  std::string name;
  RodMaterial material;
  double dt = 1e-3;
};

struct Motion {
  const char* name;
  Eigen::Vector3d twist;
};

struct Outcome {
  double release_deviation = 0.0;  // m, at the end of the grasp
  double final_deviation = 0.0;    // m, after settling
  double initial_offset = 0.0;     // m, largest initial displacement of a perturbed rope
  double slide = 0.0;              // m, largest displacement of a mass after release (nominal)
  double rest_time = -1.0;         // s after release until every mass < 1 mm/s; −1: never
  double max_strain = 0.0;
  bool diverged = false;
};

Eigen::Matrix2Xd straightBand() {
  Eigen::Matrix2Xd straight(2, 20);
  for (int i = 0; i < 20; ++i) straight.col(i) = Eigen::Vector2d(-0.19 + 0.02 * i, 0.0);
  return straight;
}

Outcome run(const Variant& variant, const Motion& motion, int ropes, double std_rad, double settle) {
  const Eigen::Matrix2Xd straight = straightBand();
  const int n = static_cast<int>(straight.cols());
  const ControlSchedule schedule({GraspStep{{18}}}, 1.0, 2, variant.dt, settle);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  for (int c = 0; c < 3; ++c) {
    for (int piece = 0; piece < 2; ++piece) theta(schedule.offset(0, 0, c, piece)) = motion.twist(c);
  }
  const Dynamics dynamics = SymplecticEuler(variant.dt);
  const int release = schedule.stepLength(0);

  // Nominal rope, observed: strain, the state at release, the time it comes to rest.
  Outcome out;
  const RodSystem nominal = restingSystem(variant.material, straight);
  Eigen::Matrix2Xd at_release;
  Eigen::Matrix2Xd nominal_release;
  const auto observe = [&](int t, const RodState& s, std::span<const GripperCommand>) {
    for (int e = 0; e + 1 < n; ++e) {
      const double strain = (s.x.col(e + 1) - s.x.col(e)).norm() / nominal.rod.restLengths()(e) - 1.0;
      out.max_strain = std::max(out.max_strain, std::abs(strain));
    }
    if (t == release) at_release = s.x;
    if (t > release) {
      out.slide = std::max(out.slide, (s.x - at_release).colwise().norm().maxCoeff());
      const bool resting = s.v.colwise().norm().maxCoeff() < 1e-3;
      if (!resting) out.rest_time = -1.0;
      if (resting && out.rest_time < 0.0) out.rest_time = (t - release) * variant.dt;
    }
  };
  const RolloutResult reference =
      simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta, observe);
  nominal_release = at_release;
  out.diverged = reference.diverged;

  EnsembleOptions options;
  options.systems = ropes;
  options.perturbation_std = std_rad;
  options.seed = 7;
  for (int k = 0; k < ropes; ++k) {
    const Eigen::Matrix2Xd shape = perturbedShape(straight, options, EnsemblePurpose::kEvaluation, k);
    out.initial_offset = std::max(out.initial_offset, (shape - straight).colwise().norm().maxCoeff());
    const RodSystem system = restingSystem(variant.material, shape);
    Eigen::Matrix2Xd x_release;
    const auto keep = [&](int t, const RodState& s, std::span<const GripperCommand>) {
      if (t == release) x_release = s.x;
    };
    const RolloutResult r = simulateRollout(dynamics, system.rod, system.initial, schedule, theta, keep);
    out.diverged = out.diverged || r.diverged;
    out.release_deviation =
        std::max(out.release_deviation, (x_release - nominal_release).colwise().norm().maxCoeff());
    out.final_deviation = std::max(out.final_deviation,
                                   (r.final_state.x - reference.final_state.x).colwise().norm().maxCoeff());
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int ropes = 8;
  double std_rad = 1e-4;
  double settle = 1.0;
  for (int a = 1; a + 1 < argc; a += 2) {
    if (std::strcmp(argv[a], "--ropes") == 0)
      ropes = std::atoi(argv[a + 1]);
    else if (std::strcmp(argv[a], "--std") == 0)
      std_rad = std::atof(argv[a + 1]);
    else if (std::strcmp(argv[a], "--settle") == 0)
      settle = std::atof(argv[a + 1]);
  }
  RodMaterial band;
  band.bending_stiffness = 1e-5;
  band.friction = 0.3;
  // mass, stretch stiffness, bending damping β, stretch damping c.
  const auto with = [&](double mass, double k, double beta = 0.0, double c = 0.0) {
    RodMaterial m = band;
    m.mass = mass;
    m.stretch_stiffness = k;
    m.bending_damping = beta;
    m.stretch_damping = c;
    return m;
  };
  const std::vector<Variant> variants = {
      {"m 1, k 5e4 (old default)", with(1.0, 5e4), 1e-3},
      {"m 1, k 5e3", with(1.0, 5e3), 1e-3},
      {"m 1, k 5e4, β 2e-5, c 20", with(1.0, 5e4, 2e-5, 20.0), 1e-3},
      {"m 0.3, k 6e4", with(0.3, 6e4), 1e-3},
      {"m 0.1, k 5e4", with(0.1, 5e4), 1e-3},
      {"m 0.1, k 2e4", with(0.1, 2e4), 1e-3},
      {"m 0.1, k 2e4, dt 2.5e-4", with(0.1, 2e4), 2.5e-4},
      {"m 0.1, k 2e4, c 5", with(0.1, 2e4, 0.0, 5.0), 1e-3},
      {"m 0.1, k 2e4, β 2e-7", with(0.1, 2e4, 2e-7), 1e-3},
      {"m 0.1, k 2e4, β 2e-6", with(0.1, 2e4, 2e-6), 1e-3},
      {"m 0.1, k 2e4, β 2e-6, c 5", with(0.1, 2e4, 2e-6, 5.0), 1e-3},
      {"m 0.1, k 2e4, β 1e-5", with(0.1, 2e4, 1e-5), 1e-3},
      {"m 0.05, k 1e4", with(0.05, 1e4), 1e-3},
      {"m 0.01, k 5e4, dt 1e-4", with(0.01, 5e4), 1e-4},
  };
  const Motion motions[] = {{"pull", Eigen::Vector3d(0.1, 0.1, 0.0)},
                            {"fast", Eigen::Vector3d(0.3, 0.2, 0.0)},
                            {"turn", Eigen::Vector3d(0.0, 0.15, 1.0)},
                            {"push", Eigen::Vector3d(-0.1, 0.0, 0.0)}};
  fmt::print(
      "straight band α 1e-5, μ 0.3, grasp point 18 for 1 s, settle {} s; {} ropes off by σ = {:g} rad\n",
      settle, ropes, std_rad);
  fmt::print("{:<28} {:<5} {:>10} {:>10} {:>8} {:>9} {:>9} {:>8} {:>9}\n", "material", "move", "dev rel mm",
             "dev end mm", "amplif", "slide mm", "rest s", "strain%", "max dt ms");
  for (const Variant& v : variants) {
    const StabilityEstimate stability =
        estimateStability(Rod::restingIn(v.material, straightBand()), straightBand());
    for (const Motion& m : motions) {
      const Outcome o = run(v, m, ropes, std_rad, settle);
      fmt::print("{:<28} {:<5} {:>10.3f} {:>10.3f} {:>8.3g} {:>9.2f} {:>9.3f} {:>8.2f} {:>9.2f}{}\n", v.name,
                 m.name, 1e3 * o.release_deviation, 1e3 * o.final_deviation,
                 o.final_deviation / o.initial_offset, 1e3 * o.slide, o.rest_time, 100.0 * o.max_strain,
                 1e3 * stability.max_dt, o.diverged ? "  DIVERGED" : "");
    }
  }
  return 0;
}
