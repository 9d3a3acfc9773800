// What any plan could reach on each held-out rope (issue on Fig. 6, docs/robustness.md): the
// task planned once per rope for that rope alone, known exactly (its shape, rest shape and
// material; one system, no validation, no growth), and run on it. A held-out rope that even its
// own plan cannot bring within the tolerance says the protocol asks for more than a plan can do;
// one that its own plan brings there and the task's plan does not says the task's plan is at
// fault.
//
//   dloplan_bench_oracle --task steel_wire [--ropes 32] [--seed 7] [--sigma 0.2]
//                        [--rest-sigma σ_ρ] [--material-std 0.2] [--threads N]
//
// The ropes are those of `evaluate --systems R --seed S --perturbation-std σ
// --rest-perturbation-std σ_ρ --material-std s` (the evaluation stream). Prints, per rope, the
// RMS its own plan reaches, then the share within 1 cm, the median, p90 and max (nearest order
// statistics).

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/evaluation.hpp"

int main(int argc, char** argv) {
  using namespace dloplan;
  std::string name = "steel_wire";
  int ropes = 32;
  std::uint64_t seed = 7;
  double sigma = 0.2;
  std::optional<double> rest_sigma;  // default: the task's robust.rest_perturbation_std
  double material_std = 0.2;
  int threads = 0;
  if (argc % 2 == 0) {
    fmt::print(stderr, "{}: every option takes a value\n", argv[argc - 1]);
    return 2;
  }
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const std::string value = argv[a + 1];
    if (flag == "--task") {
      name = value;
    } else if (flag == "--ropes") {
      ropes = std::atoi(value.c_str());
    } else if (flag == "--seed") {
      seed = std::strtoull(value.c_str(), nullptr, 10);
    } else if (flag == "--sigma") {
      sigma = std::atof(value.c_str());
    } else if (flag == "--rest-sigma") {
      rest_sigma = std::atof(value.c_str());
    } else if (flag == "--material-std") {
      material_std = std::atof(value.c_str());
    } else if (flag == "--threads") {
      threads = std::atoi(value.c_str());
    } else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  if (ropes < 1) {
    fmt::print(stderr, "--ropes must be at least 1\n");
    return 2;
  }
  const std::string file =
      name.ends_with(".json") ? name : std::string(DLOPLAN_SOURCE_DIR) + "/examples/" + name + ".json";
  const Task task = loadTask(file);
  EnsembleOptions held_out = task.ensemble;
  held_out.seed = seed;
  held_out.perturbation_std = sigma;
  if (rest_sigma) held_out.rest_perturbation_std = *rest_sigma;
  held_out.bending_std = held_out.friction_std = material_std;
  fmt::print(
      "machine: {}; {} held-out ropes of {} (seed {}, σ {:g} rad, rest shape {:g} rad, material std {:g}), "
      "each planned for alone\n",
      bench::cpuModel(), ropes, name, seed, sigma, held_out.restStd(), material_std);
  const auto start = std::chrono::steady_clock::now();
  std::vector<double> rms;
  for (int i = 0; i < ropes; ++i) {
    const NominalRope rope = perturbedRope(task.rope(), held_out, EnsemblePurpose::kEvaluation, i);
    PlanningTask own = task.planningTask();
    own.material = perturbedMaterial(task.material, held_out, EnsemblePurpose::kEvaluation, i);
    own.nominal = rope.shape;
    own.rest = rope.rest;
    own.ensemble.systems = 1;
    own.refine_systems = 0;
    own.validation_systems = 0;
    own.growth_rounds = 0;
    const PlannerSummary summary = plan(own, task.plannerOptions(threads));
    const SequenceOutcome& best = summary.best();
    const EvaluationResult e =
        evaluateSystems(task.dynamics(), {nominalSystem(own.material, rope)}, task.target, task.weights.goal,
                        task.schedule(best.sequence, best.durations), best.theta, 0.01, threads);
    rms.push_back(e.rms.front());
    fmt::print("rope {:2}: α ×{:.2f}, μ ×{:.2f}, its own plan's RMS {:.1f} mm\n", i,
               own.material.bending_stiffness / task.material.bending_stiffness,
               own.material.friction / task.material.friction, 1e3 * rms.back());
  }
  std::vector<double> sorted = rms;
  std::sort(sorted.begin(), sorted.end());
  const auto within = std::count_if(sorted.begin(), sorted.end(), [](double r) { return r <= 0.01; });
  const auto at = [&](double q) {
    return sorted[static_cast<std::size_t>(std::lround(q * static_cast<double>(sorted.size() - 1)))];
  };
  fmt::print("own plans: {} of {} within 1 cm, median {:.1f} mm, p90 {:.1f} mm, max {:.1f} mm ({:.0f} s)\n",
             within, ropes, 1e3 * at(0.5), 1e3 * at(0.9), 1e3 * sorted.back(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}
