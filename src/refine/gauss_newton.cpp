#include "dloplan/refine/gauss_newton.hpp"

#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/refine/sensitivity.hpp"

namespace dloplan {

bool GaussNewtonOptions::isValid(std::string* error) const {
  const auto fail = [&](const char* field, const char* what) {
    if (error != nullptr) *error = fmt::format("{}: {}", field, what);
    return false;
  };
  if (!(gradient_tolerance > 0.0)) return fail("gradient_tolerance", "must be positive");
  if (max_iterations < 0) return fail("max_iterations", "must be zero or more");
  if (!(function_tolerance >= 0.0 && function_tolerance <= 1.0)) {
    return fail("function_tolerance", "must be between 0 and 1");
  }
  if (function_window < 1) return fail("function_window", "must be at least 1");
  if (!(initial_damping > 0.0) || !(max_damping > initial_damping)) {
    return fail("initial_damping", "must be positive and below max_damping");
  }
  if (!(min_relative_decrease >= 0.0)) return fail("min_relative_decrease", "must be zero or more");
  if (!(time_limit_seconds > 0.0)) return fail("time_limit_seconds", "must be positive");
  return true;
}

const char* toString(GaussNewtonTermination termination) {
  switch (termination) {
    case GaussNewtonTermination::kGradientTolerance:
      return "gradient_tolerance";
    case GaussNewtonTermination::kFunctionTolerance:
      return "function_tolerance";
    case GaussNewtonTermination::kMaxIterations:
      return "max_iterations";
    case GaussNewtonTermination::kNoProgress:
      return "no_progress";
    case GaussNewtonTermination::kTimeLimit:
      return "time_limit";
    case GaussNewtonTermination::kInterrupted:
      return "interrupted";
    case GaussNewtonTermination::kDiverged:
      return "diverged";
  }
  return "unknown";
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

GaussNewtonSummary solveGaussNewton(const RobustProblem& problem, Eigen::VectorXd& theta,
                                    const GaussNewtonOptions& options, const GaussNewtonCallback& callback) {
  std::string error;
  DLOPLAN_ASSERT(options.isValid(&error), "invalid Gauss-Newton options");
  const Stopwatch total;
  GaussNewtonSummary summary;

  const auto derivativesAt = [&](const Eigen::VectorXd& th) {
    const Stopwatch t0;
    RobustDerivatives d = computeDerivatives(problem, th, options.threads);
    summary.derivative_seconds += t0.seconds();
    return d;
  };
  RobustDerivatives current = derivativesAt(theta);
  summary.initial_cost = summary.final_cost = current.cost;
  summary.final_terms = current.terms;
  if (current.diverged) {
    summary.termination = GaussNewtonTermination::kDiverged;
    summary.message = "the rollout of the initial control diverged";
    summary.total_seconds = total.seconds();
    return summary;
  }

  std::vector<double> costs{current.cost};  // after each iteration, for the function tolerance
  double damping = options.initial_damping;
  double growth = 2.0;
  const auto finish = [&](GaussNewtonTermination termination, std::string message) {
    summary.termination = termination;
    summary.message = std::move(message);
  };

  for (int iteration = 1;; ++iteration) {
    const double gradient_norm = current.gradient.norm();
    summary.final_gradient_norm = gradient_norm;
    if (gradient_norm < options.gradient_tolerance) {
      finish(GaussNewtonTermination::kGradientTolerance,
             fmt::format("|g| = {:.3g} < {:.3g}", gradient_norm, options.gradient_tolerance));
      break;
    }
    if (iteration > options.max_iterations) {
      finish(GaussNewtonTermination::kMaxIterations, fmt::format("{} iterations", options.max_iterations));
      break;
    }
    if (total.seconds() > options.time_limit_seconds) {
      finish(GaussNewtonTermination::kTimeLimit, fmt::format("{:g} s", options.time_limit_seconds));
      break;
    }
    if (options.interrupt != nullptr && options.interrupt->load()) {
      finish(GaussNewtonTermination::kInterrupted, "interrupted");
      break;
    }

    // Marquardt's scaling: damp each coordinate in proportion to its curvature.
    const Eigen::VectorXd diagonal =
        current.hessian.diagonal().cwiseMax(1e-12 * current.hessian.diagonal().maxCoeff());
    GaussNewtonIteration record;
    record.iteration = iteration;
    record.gradient_norm = gradient_norm;
    bool accepted = false;
    bool stalled = false;
    while (damping <= options.max_damping) {
      Eigen::MatrixXd system = current.hessian;
      system.diagonal() += damping * diagonal;
      const Stopwatch t_solve;
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(system);
      const Eigen::VectorXd step = ldlt.solve(-current.gradient);
      summary.linear_solver_seconds += t_solve.seconds();
      record.step_norm = step.norm();
      ++record.trials;
      if (!step.allFinite()) {
        damping *= growth;
        growth *= 2.0;
        continue;
      }
      const double predicted = -(current.gradient.dot(step) + 0.5 * step.dot(current.hessian * step));
      const Eigen::VectorXd candidate = theta + step;
      const Stopwatch t_trial;
      const double cost = problem.cost(candidate, nullptr, options.threads);
      summary.trial_seconds += t_trial.seconds();
      ++summary.trials;
      if (!std::isfinite(cost)) ++summary.diverged_trials;
      if (cost < current.cost) {
        const double rho = (current.cost - cost) / std::max(predicted, 1e-300);
        // Nielsen's update: shrink λ after good agreement, keep it after poor agreement.
        damping *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3.0));
        damping = std::max(damping, 1e-12);
        growth = 2.0;
        stalled = (current.cost - cost) <= options.min_relative_decrease * current.cost;
        theta = candidate;
        current = derivativesAt(theta);
        accepted = true;
        break;
      }
      damping *= growth;
      growth *= 2.0;
    }
    record.cost = current.cost;
    record.damping = damping;
    record.seconds = total.seconds();
    summary.iterations.push_back(record);
    if (callback) callback(record);
    if (current.diverged) {  // cannot happen after an accepted finite cost; keep the invariant visible
      finish(GaussNewtonTermination::kNoProgress, "derivatives diverged at an accepted point");
      break;
    }
    if (!accepted) {
      finish(GaussNewtonTermination::kNoProgress,
             fmt::format("no step lowers the cost (damping above {:g})", options.max_damping));
      break;
    }
    if (stalled) {
      finish(GaussNewtonTermination::kNoProgress,
             fmt::format("relative decrease below {:g}", options.min_relative_decrease));
      break;
    }
    costs.push_back(current.cost);
    // A point that also meets the gradient tolerance is reported as such, at the next check.
    if (costStoppedMoving(costs, options.function_tolerance, options.function_window) &&
        !(current.gradient.norm() < options.gradient_tolerance)) {
      const double before = costs[costs.size() - 1 - static_cast<std::size_t>(options.function_window)];
      finish(GaussNewtonTermination::kFunctionTolerance,
             fmt::format("cost fell by {:.2g} % over the last {} iterations (< {:g} %)",
                         100.0 * (before - current.cost) / before, options.function_window,
                         100.0 * options.function_tolerance));
      break;
    }
  }
  summary.final_cost = current.cost;
  summary.final_terms = current.terms;
  summary.final_gradient_norm = current.gradient.norm();
  summary.total_seconds = total.seconds();
  return summary;
}

}  // namespace dloplan
