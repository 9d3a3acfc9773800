#include "dloplan/problem/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/problem/robust_problem.hpp"

namespace dloplan {

namespace {

// Linear interpolation between the order statistics of `sorted` (numpy's default, type 7).
double quantile(const std::vector<double>& sorted, double q) {
  DLOPLAN_ASSERT(!sorted.empty(), "quantile of nothing");
  const double at = q * static_cast<double>(sorted.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(at));
  const std::size_t above = std::min(below + 1, sorted.size() - 1);
  return sorted[below] + (at - static_cast<double>(below)) * (sorted[above] - sorted[below]);
}

}  // namespace

EvaluationResult evaluateSystems(const Dynamics& integrator, const std::vector<RodSystem>& systems,
                                 const Eigen::Matrix2Xd& target, double goal_weight,
                                 const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                 double tolerance, int threads) {
  DLOPLAN_ASSERT(!systems.empty(), "evaluation needs at least one system");
  EvaluationResult result;
  result.systems = static_cast<int>(systems.size());
  result.tolerance = tolerance;
  result.terminal_costs.resize(systems.size());
  result.rms.resize(systems.size());
  result.final_positions.resize(systems.size());
  std::vector<char> diverged(systems.size(), 0);
  std::vector<RolloutHealth> health(systems.size());
  const double masses = static_cast<double>(target.cols());
#pragma omp parallel for schedule(dynamic) num_threads(resolveThreads(threads))
  for (int i = 0; i < result.systems; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const RolloutResult r =
        simulateRollout(integrator, systems[k].rod, systems[k].initial, schedule, theta, {}, &health[k]);
    diverged[k] = r.diverged ? 1 : 0;
    result.final_positions[k] = r.final_state.x;
    const double squared = (r.final_state.x - target).squaredNorm();
    result.terminal_costs[k] = r.diverged ? std::numeric_limits<double>::infinity() : goal_weight * squared;
    result.rms[k] = r.diverged ? std::numeric_limits<double>::infinity() : std::sqrt(squared / masses);
  }
  // Fixed order, so that the sums do not depend on the thread count.
  double sum = 0.0;
  double rms_sum = 0.0;
  int successes = 0;
  std::vector<double> sorted_rms;
  for (std::size_t k = 0; k < systems.size(); ++k) {
    result.diverged += diverged[k];
    result.health.merge(health[k]);
    if (diverged[k] != 0) continue;
    sum += result.terminal_costs[k];
    rms_sum += result.rms[k];
    sorted_rms.push_back(result.rms[k]);
    if (result.rms[k] < tolerance) ++successes;
  }
  result.success_rate = static_cast<double>(successes) / result.systems;
  const double n = result.systems - result.diverged;
  if (n == 0) {
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    result.mean_terminal_cost = result.std_terminal_cost = result.mean_position_std = kNaN;
    result.mean_rms = result.median_rms = result.p90_rms = result.max_rms = kNaN;
    return result;
  }
  std::sort(sorted_rms.begin(), sorted_rms.end());
  result.mean_rms = rms_sum / n;
  result.median_rms = quantile(sorted_rms, 0.5);
  result.p90_rms = quantile(sorted_rms, 0.9);
  result.max_rms = sorted_rms.back();
  result.mean_terminal_cost = sum / n;
  double var = 0.0;
  Eigen::Matrix2Xd mean = Eigen::Matrix2Xd::Zero(2, target.cols());
  for (std::size_t k = 0; k < systems.size(); ++k) {
    if (diverged[k] != 0) continue;
    const double c = result.terminal_costs[k];
    var += (c - result.mean_terminal_cost) * (c - result.mean_terminal_cost);
    mean += result.final_positions[k];
  }
  result.std_terminal_cost = std::sqrt(var / n);
  mean /= n;
  Eigen::Matrix2Xd second = Eigen::Matrix2Xd::Zero(2, target.cols());
  for (std::size_t k = 0; k < systems.size(); ++k) {
    if (diverged[k] == 0) second += (result.final_positions[k] - mean).cwiseAbs2();
  }
  result.mean_position_std = (second / n).cwiseSqrt().mean();
  return result;
}

EvaluationResult evaluateControl(const Dynamics& integrator, const RodMaterial& material,
                                 const NominalRope& rope, const Eigen::Matrix2Xd& target, double goal_weight,
                                 const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                 const EvaluationOptions& options) {
  const auto systems = makeEnsemble(material, rope, options.systems, EnsemblePurpose::kEvaluation);
  return evaluateSystems(integrator, systems, target, goal_weight, schedule, theta, options.tolerance,
                         options.threads);
}

std::vector<SweepPoint> evaluateSweep(const Dynamics& integrator, const RodMaterial& material,
                                      const NominalRope& rope, const Eigen::Matrix2Xd& target,
                                      double goal_weight, const ControlSchedule& schedule,
                                      const Eigen::VectorXd& theta, const EvaluationOptions& options,
                                      std::span<const double> perturbation_stds) {
  std::vector<SweepPoint> points;
  for (const double std : perturbation_stds) {
    EvaluationOptions at = options;
    at.systems.perturbation_std = std;
    points.push_back(
        {std, evaluateControl(integrator, material, rope, target, goal_weight, schedule, theta, at)});
  }
  return points;
}

}  // namespace dloplan
