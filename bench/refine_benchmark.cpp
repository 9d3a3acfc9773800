// Speed and memory of the Gauss-Newton refinement at the paper's settings (N_xi = 8,
// dt = 1e-3, 3 grasps of 1 s): one derivative evaluation (forward sensitivities), one
// iteration, the whole refinement from a zero control, and peak memory for 3 s and 30 s.
// Usage: dloplan_bench_refine [TASK.json] [--max-iterations N] [--threads N] [--sequence K]

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "common/threads.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/refine/gauss_newton.hpp"
#include "dloplan/refine/sensitivity.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double peakMegabytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

// Peak memory of one derivative evaluation over a horizon of `seconds`: this program run again
// with --memory-only (a fresh process, so its peak is that evaluation's alone).
double derivativePeakMegabytes(const char* self, const std::string& task, double seconds, int threads) {
  const std::string command =
      fmt::format("'{}' '{}' --threads {} --memory-only {}", self, task, threads, seconds);
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return -1.0;
  double mb = -1.0;
  if (std::fscanf(pipe, "%lf", &mb) != 1) mb = -1.0;
  pclose(pipe);
  return mb;
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = std::string(DLOPLAN_SOURCE_DIR) + "/examples/s_shape.json";
  int max_iterations = 200;
  int threads = 0;
  // Into the task's sequences; -1: [[12], [18], [0]], the S task's choice of the exhaustive
  // coarse search at seed 1 (docs/results.md), so that "from zero" means the paper's "for the
  // same grasp sequence".
  int sequence_index = -1;
  double memory_only = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--max-iterations" && i + 1 < argc) {
      max_iterations = std::atoi(argv[++i]);
    } else if (arg == "--sequence" && i + 1 < argc) {
      sequence_index = std::atoi(argv[++i]);
    } else if (arg == "--threads" && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else if (arg == "--memory-only" && i + 1 < argc) {
      memory_only = std::atof(argv[++i]);
    } else {
      path = arg;
    }
  }
  const dloplan::Task task = dloplan::loadTask(path);
  dloplan::PlanningTask planning = task.planningTask();
  const dloplan::GraspSequence sequence =
      sequence_index >= 0 ? planning.sequences.at(static_cast<std::size_t>(sequence_index))
                          : dloplan::GraspSequence{dloplan::GraspStep{{12}}, dloplan::GraspStep{{18}},
                                                   dloplan::GraspStep{{0}}};
  std::string sequence_text;
  for (const dloplan::GraspStep& step : sequence) {
    sequence_text += fmt::format("{}[{}]", sequence_text.empty() ? "" : ", ", fmt::join(step.points, ", "));
  }
  if (memory_only > 0.0) {
    planning.duration = memory_only / static_cast<double>(sequence.size());
    const dloplan::RobustProblem longer = planning.problem(sequence);
    (void)dloplan::computeDerivatives(longer, Eigen::VectorXd::Constant(longer.parameterCount(), 1e-3),
                                      threads);
    fmt::print("{:.2f}\n", peakMegabytes());
    return 0;
  }
  const dloplan::RobustProblem problem = planning.problem(sequence);
  const int used_threads = dloplan::resolveThreads(threads);

  fmt::print("machine: {}, {} hardware threads, {} used\n", dloplan::bench::cpuModel(),
             std::thread::hardware_concurrency(), used_threads);
  fmt::print("task: {} sequence [{}], N_xi = {}, dt = {:g} s, {} steps, {} masses, {} parameters\n", path,
             sequence_text, problem.numSystems(), planning.schedule_settings.dt,
             problem.schedule().numTimeSteps(), planning.nominal.cols(), problem.parameterCount());

  const Eigen::VectorXd theta = Eigen::VectorXd::Constant(problem.parameterCount(), 1e-3);
  std::vector<double> cost_times;
  std::vector<double> derivative_times;
  for (int r = 0; r < 5; ++r) {
    Clock::time_point t = Clock::now();
    (void)problem.cost(theta, nullptr, threads);
    cost_times.push_back(since(t));
    t = Clock::now();
    (void)dloplan::computeDerivatives(problem, theta, threads);
    derivative_times.push_back(since(t));
  }
  std::sort(cost_times.begin(), cost_times.end());
  std::sort(derivative_times.begin(), derivative_times.end());
  const double cost_s = cost_times[2];
  const double derivative_s = derivative_times[2];
  fmt::print("robust cost (8 rollouts, double): median {:.4f} s\n", cost_s);
  fmt::print("cost + gradient + Gauss-Newton Hessian: median {:.4f} s = {:.1f} cost evaluations\n",
             derivative_s, derivative_s / cost_s);
  // The second, independent gradient (docs/refine.md): backwards through the stored trajectory.
  const Eigen::VectorXd forward = dloplan::computeDerivatives(problem, theta, threads).gradient;
  const Eigen::VectorXd adjoint = dloplan::adjointGradient(problem, theta);
  fmt::print("forward against adjoint gradient: |difference| / |adjoint| = {:.2g}\n",
             (forward - adjoint).norm() / adjoint.norm());

  // One run without the function tolerance, to the iteration limit; where the task's function
  // tolerance would have stopped follows from its costs (the iterates do not depend on it).
  dloplan::GaussNewtonOptions options = task.refine;
  options.max_iterations = max_iterations;
  options.function_tolerance = 0.0;
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(problem.parameterCount());
  const dloplan::GaussNewtonSummary summary =
      dloplan::solveGaussNewton(problem, zero, options, {}, {.threads = threads, .stop = {}});
  const double per_iteration = summary.total_seconds / std::max<std::size_t>(1, summary.iterations.size());
  fmt::print("refinement from zero, function tolerance off: {}\n", summary.briefReport());
  std::vector<double> costs{summary.initial_cost};
  for (const dloplan::GaussNewtonIteration& it : summary.iterations) costs.push_back(it.cost);
  const int window = task.refine.function_window;
  std::size_t stop = 0;
  for (std::size_t i = 1; i < costs.size() && stop == 0; ++i) {
    if (dloplan::costStoppedMoving(std::span(costs).first(i + 1), task.refine.function_tolerance, window))
      stop = i;
  }
  if (stop > 0) {
    fmt::print(
        "  with the task's function tolerance ({:g} over {} iterations) it stops at iteration {}: cost "
        "{:.6g}, "
        "{:.2f} s\n",
        task.refine.function_tolerance, window, stop, costs[stop], summary.iterations[stop - 1].seconds);
  } else {
    fmt::print("  the task's function tolerance ({:g} over {} iterations) would not have stopped it\n",
               task.refine.function_tolerance, window);
  }
  fmt::print("  {:.3f} s per iteration: derivatives {:.1f} s, trial costs {:.1f} s, linear solves {:.3f} s\n",
             per_iteration, summary.derivative_seconds, summary.trial_seconds, summary.linear_solver_seconds);
  fmt::print(
      "peak memory: this process {:.1f} MB; one derivative evaluation alone: {:.1f} MB for 3 s, {:.1f} MB "
      "for 30 s\n",
      peakMegabytes(), derivativePeakMegabytes(argv[0], path, 3.0, threads),
      derivativePeakMegabytes(argv[0], path, 30.0, threads));
  return 0;
}
