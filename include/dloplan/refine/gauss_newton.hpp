#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "dloplan/problem/robust_problem.hpp"

namespace dloplan {

// Levenberg–Marquardt-globalized Gauss–Newton on a robust problem (the paper's "newton",
// Sec. IV-E). A trial step that does not lower the cost is never accepted.
struct GaussNewtonOptions {
  double gradient_tolerance = 1e-3;  // stop when |g|₂ falls below
  // Stop when the cost fell by less than this fraction over the last `function_window`
  // iterations (0: never). On a rough landscape |g| may never reach its tolerance while the
  // cost has long stopped moving (docs/refine.md).
  double function_tolerance = 1e-3;
  int function_window = 10;
  int max_iterations = 200;              // derivative evaluations
  double initial_damping = 1e-4;         // λ relative to diag(H) (Marquardt scaling)
  double max_damping = 1e12;             // λ above which no descent step exists: no progress
  double min_relative_decrease = 1e-12;  // accepted steps that gain less stop the solve
  double time_limit_seconds = std::numeric_limits<double>::infinity();
  int threads = 0;                               // 0: OpenMP's default
  const std::atomic<bool>* interrupt = nullptr;  // set to stop at the next check

  // Returns false and sets `error` (naming the field) when an option is out of range.
  bool isValid(std::string* error) const;
};

enum class GaussNewtonTermination {
  kGradientTolerance,  // converged
  kFunctionTolerance,  // converged: the cost stopped moving
  kMaxIterations,
  kNoProgress,  // no cost-lowering step could be found, or steps gain nothing
  kTimeLimit,
  kInterrupted,
  kDiverged,  // the initial control's rollout diverged
};
const char* toString(GaussNewtonTermination termination);

struct GaussNewtonIteration {
  int iteration = 0;
  double cost = 0.0;           // after this iteration
  double gradient_norm = 0.0;  // at the iterate this iteration started from
  double step_norm = 0.0;      // |δ| of the last trial step
  double damping = 0.0;        // λ after this iteration
  int trials = 0;              // cost evaluations for the step
  double seconds = 0.0;        // since the solve started
};

struct GaussNewtonSummary {
  GaussNewtonTermination termination = GaussNewtonTermination::kMaxIterations;
  std::string message = "Solve was not called.";
  double initial_cost = 0.0;
  double final_cost = 0.0;
  double final_gradient_norm = 0.0;
  CostTerms final_terms;
  std::vector<GaussNewtonIteration> iterations;
  double total_seconds = 0.0;
  double derivative_seconds = 0.0;  // sensitivities
  double trial_seconds = 0.0;       // cost evaluations of trial steps
  double linear_solver_seconds = 0.0;
  int trials = 0;           // trial steps evaluated
  int diverged_trials = 0;  // of those, how many diverged (+inf cost, rejected: a step back)

  [[nodiscard]] bool converged() const {
    return termination == GaussNewtonTermination::kGradientTolerance ||
           termination == GaussNewtonTermination::kFunctionTolerance;
  }
  [[nodiscard]] std::string briefReport() const;
};

// The function-tolerance rule: given the cost before the first iteration and after each one,
// whether the last fell by less than `tolerance` of its value `window` iterations earlier.
[[nodiscard]] bool costStoppedMoving(std::span<const double> costs, double tolerance, int window);

// Called after every iteration, e.g. for a progress line.
using GaussNewtonCallback = std::function<void(const GaussNewtonIteration&)>;

// Minimizes the robust cost over θ, starting from and overwriting `theta`.
GaussNewtonSummary solveGaussNewton(const RobustProblem& problem, Eigen::VectorXd& theta,
                                    const GaussNewtonOptions& options,
                                    const GaussNewtonCallback& callback = {});

}  // namespace dloplan
