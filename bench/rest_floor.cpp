// The floor that the shape perturbation alone sets: what a perturbed rope costs when it simply
// lies in its own rest shape (docs/robustness.md, docs/results.md "Robustness study" item 2).
// No simulation: a perturbed copy rests in its perturbed shape, so this is where it lies.
//
// Usage: dloplan_bench_floor [--tasks a.json,b.json] [--samples N] [--sigmas 0.05,0.1,0.2]
//
// Per task and σ, over N perturbed copies (the evaluation stream, seed of the task):
//   - "vs nominal": a copy of the measured rope against the nominal rope, cost w_goal |x − x_nom|²
//     and RMS over the masses, placed by rigid fit and rebuilt from mass 0 (`from_start`);
//   - "target shape": the target itself perturbed and laid onto the target by the best rigid
//     motion, the lowest cost of a relaxed rope whose rest shape is the target's.

#include <fmt/core.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace {

struct Floor {
  double cost = 0.0;  // mean w_goal |x − reference|²
  double rms = 0.0;   // mean RMS distance over the masses, m
};

Floor floorOf(const Eigen::Matrix2Xd& reference, double goal_weight, dloplan::EnsembleOptions options,
              dloplan::Placement placement, int samples) {
  options.placement = placement;
  Floor floor;
  for (int i = 0; i < samples; ++i) {
    const Eigen::Matrix2Xd shape =
        dloplan::perturbedShape(reference, options, dloplan::EnsemblePurpose::kEvaluation, i);
    const double squared = (shape - reference).squaredNorm();
    floor.cost += goal_weight * squared / samples;
    floor.rms += std::sqrt(squared / static_cast<double>(reference.cols())) / samples;
  }
  return floor;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string examples = std::string(DLOPLAN_SOURCE_DIR) + "/examples/";
  std::vector<std::string> tasks = {examples + "line.json", examples + "curve.json",
                                    examples + "s_shape.json", examples + "pretzel.json"};
  std::vector<double> sigmas = {0.05, 0.1, 0.2};
  int samples = 500;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const std::string value = argv[a + 1];
    if (flag == "--tasks") {
      tasks = dloplan::bench::splitList(value);
    } else if (flag == "--samples") {
      samples = std::atoi(value.c_str());
    } else if (flag == "--sigmas") {
      sigmas.clear();
      for (const std::string& s : dloplan::bench::splitList(value)) sigmas.push_back(std::atof(s.c_str()));
    } else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  if (samples < 1) {
    fmt::print(stderr, "--samples must be at least 1\n");
    return 2;
  }
  fmt::print("{} perturbed copies per task and σ (evaluation stream); cost = w_goal |x − reference|²\n",
             samples);
  fmt::print(
      "| task | σ (rad) | vs nominal, rigid fit: cost, RMS (mm) | vs nominal, from start | target shape, "
      "rigid fit onto the target |\n|---|---|---|---|---|\n");
  for (const std::string& path : tasks) {
    const dloplan::Task task = dloplan::loadTask(path);
    const Eigen::Matrix2Xd target = dloplan::nominalShape(task.target, task.rest_length);
    for (const double sigma : sigmas) {
      dloplan::EnsembleOptions options = task.ensemble;
      options.perturbation_std = sigma;
      const double w = task.weights.goal;
      const Floor fit = floorOf(task.nominal, w, options, dloplan::Placement::kRigidFit, samples);
      const Floor start = floorOf(task.nominal, w, options, dloplan::Placement::kFromStart, samples);
      const Floor onto = floorOf(target, w, options, dloplan::Placement::kRigidFit, samples);
      const std::string name = path.substr(path.find_last_of('/') + 1);
      fmt::print("| {} | {:g} | {:.3g}, {:.2f} | {:.3g}, {:.2f} | {:.3g}, {:.2f} |\n", name, sigma, fit.cost,
                 1e3 * fit.rms, start.cost, 1e3 * start.rms, onto.cost, 1e3 * onto.rms);
    }
  }
  return 0;
}
