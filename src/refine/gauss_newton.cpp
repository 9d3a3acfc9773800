#include "dloplan/refine/gauss_newton.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "common/distributed.hpp"
#include "common/field_check.hpp"
#include "common/option_check.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/refine/sensitivity.hpp"

namespace dloplan {

bool GaussNewtonOptions::isValid(std::string* error) const {
  if (!validFields(*this, error)) return false;
  if (!(max_damping > initial_damping))
    return detail::invalidOption(error, "initial_damping", "must be below max_damping");
  return true;
}

std::string GaussNewtonSummary::briefReport() const {
  return fmt::format("Gauss-Newton: {} after {} iterations, cost {:.6g} -> {:.6g}, |g| {:.3g}, {:.2f} s ({})",
                     toString(termination), iterations.size(), initial_cost, final_cost, final_gradient_norm,
                     total_seconds, message);
}

bool costStoppedMoving(std::span<const double> costs, double tolerance, int window) {
  const auto w = static_cast<std::size_t>(window);
  if (!(tolerance > 0.0) || window < 1 || costs.size() <= w) return false;
  const double before = costs[costs.size() - 1 - w];
  return before - costs.back() < tolerance * before;
}

GaussNewtonSolver::GaussNewtonSolver(const RobustProblem& problem, Eigen::VectorXd theta,
                                     const GaussNewtonOptions& options, const Execution& execution)
    : problem_(problem),
      options_(options),
      execution_(execution),
      theta_(std::move(theta)),
      damping_(options.initial_damping) {
  std::string error;
  DLOPLAN_ASSERT(options_.isValid(&error), "invalid Gauss-Newton options");
  const Stopwatch watch;
  theta_ = problem_.schedule().parametrization().project(theta_);
  current_ = derivativesAt(theta_);
  summary_.initial_cost = summary_.final_cost = current_.cost;
  summary_.final_terms = current_.terms;
  summary_.final_gradient_norm = current_.gradient.norm();
  summary_.termination = Termination::kPaused;
  summary_.message = "paused after 0 iterations";
  costs_.push_back(current_.cost);
  if (current_.diverged) {
    finish(Termination::kDiverged, "the rollout of the initial control diverged");
  }
  summary_.total_seconds = watch.seconds();
}

RobustDerivatives GaussNewtonSolver::derivativesAt(const Eigen::VectorXd& theta) {
  const Stopwatch watch;
  const int every = options_.step_hessian_interval;
  const HessianParts parts = every <= 1                                     ? HessianParts::kAll
                             : summary_.derivative_evaluations % every == 0 ? HessianParts::kSplit
                                                                            : HessianParts::kTerminal;
  RobustDerivatives d = computeDerivatives(problem_, theta, execution_, parts);
  if (!d.diverged && parts == HessianParts::kSplit) step_hessian_ = std::move(d.step_hessian);
  if (!d.diverged && parts == HessianParts::kTerminal) d.hessian += step_hessian_;
  // The solver works on φ (θ = B φ): the gradient Bᵀ g and the Hessian Bᵀ H B.
  const ControlParametrization& parametrization = problem_.schedule().parametrization();
  d.gradient = parametrization.gradient(std::move(d.gradient));
  d.hessian = parametrization.hessian(std::move(d.hessian));
  summary_.derivative_seconds += watch.seconds();
  ++summary_.derivative_evaluations;
  return d;
}

void GaussNewtonSolver::finish(Termination termination, std::string message) {
  summary_.termination = termination;
  summary_.message = std::move(message);
}

void GaussNewtonSolver::run(int iterations, const GaussNewtonCallback& callback) {
  if (finished()) return;
  const Stopwatch watch;
  const double elapsed_before = summary_.total_seconds;
  const auto seconds = [&] {
    return elapsed_before + watch.seconds();
  };
  const int cap = std::min(iterations, options_.max_iterations);

  for (int iteration = static_cast<int>(summary_.iterations.size()) + 1;; ++iteration) {
    // A stop that needs no derivatives comes first: the derivatives at an accepted iterate are
    // evaluated only when an iteration starts from it (the costliest part of an iteration,
    // wasted on the last one otherwise).
    if (iteration > options_.max_iterations) {
      finish(Termination::kMaxIterations, fmt::format("{} iterations", options_.max_iterations));
      break;
    }
    if (iteration > cap) {  // paused: run() again goes on from here
      summary_.termination = Termination::kPaused;
      summary_.message = fmt::format("paused after {} iterations", summary_.iterations.size());
      break;
    }
    // The stops that depend on a clock or a signal; under several processes (the planner's,
    // common/distributed.hpp) they agree on the largest reason, so that every process stops
    // together.
    const auto stop = static_cast<StopReason>(
        detail::agree(static_cast<int>(execution_.stop.check()), execution_.processes));
    if (stop == StopReason::kTimeLimit) {
      finish(Termination::kTimeLimit, "time limit");
      break;
    }
    if (stop == StopReason::kInterrupted) {
      finish(Termination::kInterrupted, "interrupted");
      break;
    }
    if (stop == StopReason::kIterationLimit) {
      finish(Termination::kIterationLimit, "the termination condition's iteration count");
      break;
    }
    if (stale_) {
      current_ = derivativesAt(theta_);
      stale_ = false;
      if (current_.diverged) {  // cannot happen after an accepted finite cost; keep the invariant visible
        finish(Termination::kNoProgress, "derivatives diverged at an accepted point");
        break;
      }
    }
    const double gradient_norm = current_.gradient.norm();
    summary_.final_gradient_norm = gradient_norm;
    if (gradient_norm < options_.gradient_tolerance) {
      finish(Termination::kGradientTolerance,
             fmt::format("|g| = {:.3g} < {:.3g}", gradient_norm, options_.gradient_tolerance));
      break;
    }

    // Marquardt's scaling: damp each coordinate in proportion to its curvature.
    const Eigen::VectorXd diagonal =
        current_.hessian.diagonal().cwiseMax(1e-12 * current_.hessian.diagonal().maxCoeff());
    GaussNewtonIteration record;
    record.iteration = iteration;
    record.gradient_norm = gradient_norm;
    bool accepted = false;
    bool stalled = false;
    bool expected_small = false;
    bool tried = false;
    while (damping_ <= options_.max_damping) {
      Eigen::MatrixXd system = current_.hessian;
      system.diagonal() += damping_ * diagonal;
      const Stopwatch t_solve;
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(system);
      const Eigen::VectorXd step = ldlt.solve(-current_.gradient);
      summary_.linear_solver_seconds += t_solve.seconds();
      record.step_norm = step.norm();
      ++record.trials;
      if (!step.allFinite()) {
        damping_ *= growth_;
        growth_ *= 2.0;
        continue;
      }
      const double predicted = -(current_.gradient.dot(step) + 0.5 * step.dot(current_.hessian * step));
      if (options_.expected_decrease_tolerance > 0.0 && !tried &&
          predicted < options_.expected_decrease_tolerance * current_.cost) {
        expected_small = true;  // the model of this iterate expects little more: no trial
        break;
      }
      tried = true;  // the first finite step of the iteration is the one the stop above judges
      const Eigen::VectorXd candidate = theta_ + problem_.schedule().parametrization().controls(step);
      const Stopwatch t_trial;
      CostTerms terms;
      const double cost = problem_.cost(candidate, execution_, &terms);
      summary_.trial_seconds += t_trial.seconds();
      ++summary_.trials;
      if (!std::isfinite(cost)) ++summary_.diverged_trials;
      if (cost < current_.cost) {
        const double rho = (current_.cost - cost) / std::max(predicted, 1e-300);
        // Nielsen's update: shrink λ after good agreement, keep it after poor agreement.
        damping_ *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3.0));
        damping_ = std::max(damping_, 1e-12);
        growth_ = 2.0;
        stalled = (current_.cost - cost) <= options_.min_relative_decrease * current_.cost;
        theta_ = candidate;
        current_.cost = cost;  // the derivatives there when the next iteration starts
        current_.terms = terms;
        stale_ = true;
        accepted = true;
        break;
      }
      damping_ *= growth_;
      growth_ *= 2.0;
    }
    if (expected_small) {
      finish(Termination::kFunctionTolerance,
             fmt::format("the model expects the cost to fall by less than {:g} % of it",
                         100.0 * options_.expected_decrease_tolerance));
      break;
    }
    record.cost = current_.cost;
    record.damping = damping_;
    record.seconds = seconds();
    summary_.iterations.push_back(record);
    if (callback) callback(record);
    if (!accepted) {
      finish(Termination::kNoProgress,
             fmt::format("no step lowers the cost (damping above {:g})", options_.max_damping));
      break;
    }
    if (stalled) {
      finish(Termination::kNoProgress,
             fmt::format("relative decrease below {:g}", options_.min_relative_decrease));
      break;
    }
    costs_.push_back(current_.cost);
    if (costStoppedMoving(costs_, options_.function_tolerance, options_.function_window)) {
      const double before = costs_[costs_.size() - 1 - static_cast<std::size_t>(options_.function_window)];
      finish(Termination::kFunctionTolerance,
             fmt::format("cost fell by {:.2g} % over the last {} iterations (< {:g} %)",
                         100.0 * (before - current_.cost) / before, options_.function_window,
                         100.0 * options_.function_tolerance));
      break;
    }
  }
  summary_.final_cost = current_.cost;
  summary_.final_terms = current_.terms;
  summary_.total_seconds = seconds();
}

GaussNewtonSummary solveGaussNewton(const RobustProblem& problem, Eigen::VectorXd& theta,
                                    const GaussNewtonOptions& options, const GaussNewtonCallback& callback,
                                    const Execution& execution) {
  GaussNewtonSolver solver(problem, theta, options, execution);
  solver.run(options.max_iterations, callback);
  theta = solver.theta();
  return solver.summary();
}

}  // namespace dloplan
