#pragma once

#include <Eigen/Core>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "dloplan/common/fields.hpp"
#include "dloplan/common/termination.hpp"
#include "dloplan/problem/robust_problem.hpp"
#include "dloplan/refine/sensitivity.hpp"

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
  // Stop, without a trial, when the Gauss–Newton model of an iterate expects its step to lower
  // the cost by less than this fraction (0: never). For a warm start near the optimum, as a
  // replan's, the few iterations that matter are the ones before this (docs/refine.md).
  double expected_decrease_tolerance = 0.0;
  // The time steps' part of the Gauss–Newton Hessian (refine/sensitivity.hpp: nearly all of a
  // derivative pass's rank updates) is evaluated at every this-many-th derivative evaluation,
  // the first included, and kept in between; the gradient and the terminal part are always
  // the iterate's own. 1: every evaluation (one accumulation, as always before).
  int step_hessian_interval = 1;
  int max_iterations = 200;              // derivative evaluations
  double initial_damping = 1e-4;         // λ relative to diag(H) (Marquardt scaling)
  double max_damping = 1e12;             // λ above which no descent step exists: no progress
  double min_relative_decrease = 1e-12;  // accepted steps that gain less stop the solve
  // On how many threads and until when the solver runs is not an option of the solve but the
  // caller's Execution (common/termination.hpp), given to the solver.

  // Every option with the values it may take, as the task file's refine.* (common/fields.hpp).
  // isValid also asks for initial_damping below max_damping.
  template <class Self, class Visit>
  static void fields(Self& o, Visit&& visit) {
    visit("gradient_tolerance", o.gradient_tolerance, kPositive);
    visit("function_tolerance", o.function_tolerance, Range<double>{0.0, 1.0});
    visit("function_window", o.function_window, Range<int>{1, 1000000});
    visit("expected_decrease_tolerance", o.expected_decrease_tolerance, Range<double>{0.0, 1.0});
    visit("step_hessian_interval", o.step_hessian_interval, Range<int>{1, 1000000});
    visit("max_iterations", o.max_iterations, Range<int>{0, 1000000});
    visit("initial_damping", o.initial_damping, kPositive);
    visit("max_damping", o.max_damping, kPositive);
    visit("min_relative_decrease", o.min_relative_decrease, atLeast(0.0));
  }

  // Returns false and sets `error` (naming the field) when an option is out of range.
  bool isValid(std::string* error) const;
};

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
  // kGradientTolerance, kFunctionTolerance (converged), kMaxIterations, kNoProgress, kDiverged,
  // kPaused (run() again goes on), or the termination condition's stop.
  Termination termination = Termination::kMaxIterations;
  std::string message = "Solve was not called.";
  double initial_cost = 0.0;
  double final_cost = 0.0;
  // At the last iterate whose derivatives were evaluated: a solve that stops on its iteration
  // count, a pause, a clock or the cost's own stops does not evaluate them at its final iterate.
  double final_gradient_norm = 0.0;
  CostTerms final_terms;
  std::vector<GaussNewtonIteration> iterations;
  double total_seconds = 0.0;
  double derivative_seconds = 0.0;  // sensitivities
  double trial_seconds = 0.0;       // cost evaluations of trial steps
  double linear_solver_seconds = 0.0;
  int derivative_evaluations = 0;  // sensitivity passes: the start and each iteration's
  int trials = 0;                  // trial steps evaluated
  int diverged_trials = 0;         // of those, how many diverged (+inf cost, rejected: a step back)

  [[nodiscard]] bool converged() const { return dloplan::converged(termination); }
  [[nodiscard]] std::string briefReport() const;
};

// The function-tolerance rule: given the cost before the first iteration and after each one,
// whether the last fell by less than `tolerance` of its value `window` iterations earlier.
[[nodiscard]] bool costStoppedMoving(std::span<const double> costs, double tolerance, int window);

// Called after every iteration, e.g. for a progress line.
using GaussNewtonCallback = std::function<void(const GaussNewtonIteration&)>;

// One solve as an object that can pause after some iterations and go on exactly as one
// uninterrupted solve would (same iterates, damping and stops): the planner screens several
// sequences for a few iterations and continues the best. `problem` must outlive the solver.
class GaussNewtonSolver {
 public:
  // Evaluates the derivatives at `theta`; a diverged rollout there finishes the solve. The
  // execution's termination condition is asked before every iteration; its reason finishes
  // the solve (kTimeLimit, kInterrupted, kIterationLimit).
  GaussNewtonSolver(const RobustProblem& problem, Eigen::VectorXd theta, const GaussNewtonOptions& options,
                    const Execution& execution = {});
  GaussNewtonSolver(RobustProblem&& problem, Eigen::VectorXd theta, const GaussNewtonOptions& options,
                    const Execution& execution = {}) = delete;
  // Iterates until a stop or until `iterations` iterations in all (at most max_iterations).
  void run(int iterations, const GaussNewtonCallback& callback = {});
  // A stop was reached (not only a pause); run() then does nothing.
  [[nodiscard]] bool finished() const { return summary_.termination != Termination::kPaused; }
  [[nodiscard]] const Eigen::VectorXd& theta() const { return theta_; }
  // So far; total_seconds counts the time spent inside the constructor and run().
  [[nodiscard]] const GaussNewtonSummary& summary() const { return summary_; }

 private:
  RobustDerivatives derivativesAt(const Eigen::VectorXd& theta);
  void finish(Termination termination, std::string message);

  const RobustProblem& problem_;
  GaussNewtonOptions options_;
  Execution execution_;
  Eigen::VectorXd theta_;
  RobustDerivatives current_;
  std::vector<double> costs_;  // before the first iteration and after each, for the function tolerance
  double damping_;
  double growth_ = 2.0;
  bool stale_ = false;            // current_'s gradient and Hessian are not yet those of theta_ (its cost is)
  Eigen::MatrixXd step_hessian_;  // the kept time steps' part, with step_hessian_interval > 1
  GaussNewtonSummary summary_;    // its termination is kPaused until a stop
};

// Minimizes the robust cost over θ, starting from and overwriting `theta`.
GaussNewtonSummary solveGaussNewton(const RobustProblem& problem, Eigen::VectorXd& theta,
                                    const GaussNewtonOptions& options,
                                    const GaussNewtonCallback& callback = {},
                                    const Execution& execution = {});

}  // namespace dloplan
