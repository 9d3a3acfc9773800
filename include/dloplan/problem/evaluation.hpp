#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/model/health.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/objective.hpp"

namespace dloplan {

// How a control is judged: on new perturbed systems (never those optimized over: the
// evaluation purpose's own draws), by what a user of the rope cares about.
struct EvaluationOptions {
  EnsembleOptions systems;  // how many new systems, their perturbations and placement
  double tolerance = 0.01;  // m: a system succeeds when its RMS distance to the target is below
  int threads = 0;
};

// The paper's Table II and beyond. Per system: the terminal cost j_f = w_goal |x^T − x̃|² and
// the RMS distance sqrt(|x^T − x̃|² / N) to the target. Standard deviations are over systems,
// with divisor N (population); quantiles interpolate linearly between order statistics.
// Systems whose rollout diverged are counted, not averaged: the statistics are over the others
// (all of them +inf/NaN-free), and are NaN only when every system diverged; the success rate is
// over all systems, a diverged one failing.
struct EvaluationResult {
  int systems = 0;
  int diverged = 0;                    // systems whose rollout diverged or failed a step (cost +inf)
  std::vector<double> terminal_costs;  // per system, +inf where diverged
  std::vector<double> rms;             // per system, m; +inf where diverged
  double tolerance = 0.01;             // m
  double success_rate = 0.0;           // fraction of all systems with rms < tolerance
  double mean_terminal_cost = 0.0;
  double std_terminal_cost = 0.0;
  double mean_rms = 0.0;
  double median_rms = 0.0;
  double p90_rms = 0.0;
  double max_rms = 0.0;
  double mean_position_std = 0.0;  // mean over masses and axes of the std of x^T, m
  std::vector<Eigen::Matrix2Xd> final_positions;
  RolloutHealth health;  // the worst of every system's record
};

// A control applied to the given systems (any purpose).
EvaluationResult evaluateSystems(const Dynamics& dynamics, const std::vector<RodSystem>& systems,
                                 const Eigen::Matrix2Xd& target, double goal_weight,
                                 const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                 double tolerance, int threads = 0);

// A control applied to `options.systems.systems` new perturbed copies of the rope (the
// evaluation purpose). The dynamics' dt must be the schedule's.
EvaluationResult evaluateControl(const Dynamics& dynamics, const RodMaterial& material,
                                 const NominalRope& rope, const Eigen::Matrix2Xd& target, double goal_weight,
                                 const ControlSchedule& schedule, const Eigen::VectorXd& theta,
                                 const EvaluationOptions& options);

// The same at several perturbation scales σ_ξ (everything else as in `options`): how the plan
// degrades from tiny (chaos) to large (robustness) differences of the initial shape.
struct SweepPoint {
  double perturbation_std = 0.0;
  EvaluationResult result;
};
inline constexpr double kDefaultSweep[] = {1e-4, 1e-3, 1e-2, 0.1, 0.2};
std::vector<SweepPoint> evaluateSweep(const Dynamics& dynamics, const RodMaterial& material,
                                      const NominalRope& rope, const Eigen::Matrix2Xd& target,
                                      double goal_weight, const ControlSchedule& schedule,
                                      const Eigen::VectorXd& theta, const EvaluationOptions& options,
                                      std::span<const double> perturbation_stds);

}  // namespace dloplan
