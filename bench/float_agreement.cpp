// Same problem in both stages (issue 4): how far the float32 batch kernel's final positions are
// from the double reference's over the full horizon, for random smooth controls of growing
// size, beside how far the double reference itself moves when one mass starts 1e-9 m off (the
// dynamics' own conditioning: where that is large, no float implementation can agree) and
// beside the double reference with only its stored positions rounded to float32 each step
// (the part of the error that storage precision alone explains).
// Usage: dloplan_bench_float_agreement [TASK.json] [--samples N] [--sequence K]

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <string>

#include "dloplan/control/random_controls.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/mppi/batch_rollout.hpp"

namespace {

using namespace dloplan;

// The double reference with its positions rounded to float32 (relative to `origin`, as the
// kernel stores them) after every step.
Eigen::Matrix2Xd roundedPositionRollout(const RobustProblem& problem, const RodSystem& system,
                                        const Eigen::VectorXd& theta, const Eigen::Vector2d& origin) {
  const ControlSchedule& schedule = problem.schedule();
  RodState current = system.initial;
  RodState next(current.numMasses());
  DynamicsData data(current.numMasses());
  std::array<GripperCommand, kMaxGrippers> commands{};
  for (int t = 0; t < schedule.numTimeSteps(); ++t) {
    const int count = schedule.commands(t, theta, commands);
    problem.integrator().step(system.rod, current, std::span<const GripperCommand>(commands.data(), count),
                              next, data);
    std::swap(current, next);
    for (int i = 0; i < current.numMasses(); ++i) {
      for (int d = 0; d < 2; ++d) {
        current.x(d, i) = origin(d) + static_cast<double>(static_cast<float>(current.x(d, i) - origin(d)));
      }
    }
  }
  return current.x;
}

double quantile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json";
  int samples = 16;
  std::size_t index = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--samples" && i + 1 < argc) {
      samples = std::stoi(argv[++i]);
    } else if (arg == "--sequence" && i + 1 < argc) {
      index = std::stoul(argv[++i]);
    } else {
      path = arg;
    }
  }
  const Task task = loadTask(path);
  const PlanningTask planning = task.planningTask();
  const GraspSequence sequence = planning.sequences.at(index);
  const RobustProblem problem = planning.problem(sequence);
  const BatchRollout batch(problem);
  const double length = problem.systems().front().rod.length();
  std::string text;
  for (const GraspStep& step : sequence) text += fmt::format("[{}]", fmt::join(step.points, ","));
  fmt::print("task {}, sequence {} ({}), {} systems, {} steps of {} s, {} random controls per size\n", path,
             index, text, problem.numSystems(), problem.schedule().numTimeSteps(), problem.schedule().dt(),
             samples);
  fmt::print("final-position error, max over masses, relative to the rope's length {:.4g} m:\n", length);
  fmt::print("{:>8} | {:>21} | {:>21} | {:>21}\n", "scale", "float32 kernel", "double, x as float32",
             "double, 1e-9 m nudge");
  fmt::print("{:>8} | {:>10} {:>10} | {:>10} {:>10} | {:>10} {:>10}\n", "m/s", "median", "p99", "median",
             "p99", "median", "p99");
  for (const float scale : {0.0F, 0.003F, 0.01F, 0.02F, 0.05F}) {
    const Eigen::MatrixXf thetas = randomSmoothControls(problem.schedule(), samples, 1, scale);
    std::vector<Eigen::Matrix2Xd> positions;
    batch.finalPositions(thetas, positions);
    std::vector<double> kernel;
    std::vector<double> storage;
    std::vector<double> nudge;
    for (int k = 0; k < samples; ++k) {
      const Eigen::VectorXd theta = thetas.col(k).cast<double>();
      for (int i = 0; i < problem.numSystems(); ++i) {
        const RodSystem& s = problem.systems()[static_cast<std::size_t>(i)];
        const Eigen::Matrix2Xd reference =
            simulateRollout(problem.integrator(), s.rod, s.initial, problem.schedule(), theta).final_state.x;
        RodSystem nudged = s;
        nudged.initial.x(1, s.initial.numMasses() / 2) += 1e-9;
        const Eigen::Matrix2Xd moved =
            simulateRollout(problem.integrator(), nudged.rod, nudged.initial, problem.schedule(), theta)
                .final_state.x;
        const auto error = [&](const Eigen::Matrix2Xd& x) {
          return (x - reference).colwise().norm().maxCoeff() / length;
        };
        kernel.push_back(error(positions[static_cast<std::size_t>(k * problem.numSystems() + i)]));
        storage.push_back(
            error(roundedPositionRollout(problem, s, theta, problem.systems().front().initial.x.col(0))));
        nudge.push_back(error(moved));
      }
    }
    fmt::print("{:>8.3g} | {:>10.2e} {:>10.2e} | {:>10.2e} {:>10.2e} | {:>10.2e} {:>10.2e}\n", scale,
               quantile(kernel, 0.5), quantile(kernel, 0.99), quantile(storage, 0.5), quantile(storage, 0.99),
               quantile(nudge, 0.5), quantile(nudge, 0.99));
  }
  return 0;
}
