#pragma once

#include <Eigen/Core>

#include "dloplan/problem/robust_problem.hpp"

namespace dloplan {

// Cost, exact gradient and Gauss–Newton Hessian of a robust problem at θ, from forward
// sensitivities S_t = dX_t/dθ (paper Sec. IV-E) propagated step by step with the banded step
// Jacobians and accumulated into
//   g = Σ_t (∂J/∂X_t) S_t + ∂J/∂U,   H = Σ_t S_tᵀ J_XX S_t + 2 S_tᵀ J_XU + J_UU
// as they go (docs/refine.md). Memory per thread is O(N · size(θ)), whatever the horizon.
// J_XX is exact for the quadratic terms; for the fold term its positive semidefinite part
// ρ''(c) ∇c ∇cᵀ is used, so H is positive semidefinite.
//
// The Hessian's rows come in two parts: those of every time step (velocities, accelerations,
// folds, the grasp frames' limits, the controls), which are nearly all of a pass's rank-update
// work, and the terminal ones (the goal, the last velocity, the rate limits). A caller that
// keeps the step part of an earlier pass can ask for the terminal part alone (HessianParts).
enum class HessianParts {
  kAll,       // `hessian` whole (one accumulation, as the plan's refinement uses)
  kSplit,     // `hessian` whole, and `step_hessian` its step part (a different sum: last bits)
  kTerminal,  // `hessian` the terminal part alone; the gradient and cost are still exact
};

struct RobustDerivatives {
  double cost = 0.0;  // mean over systems; +inf when a rollout diverged
  CostTerms terms;    // mean terms
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;       // symmetric
  Eigen::MatrixXd step_hessian;  // with HessianParts::kSplit: the time steps' part of `hessian`
  bool diverged = false;
};

RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     int threads = 0);
// The same, collective over `execution.processes` when there are several: each computes its share
// of the systems and they exchange them; every process gets the same derivatives.
RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     const Execution& execution, HessianParts parts = HessianParts::kAll);

// The gradient by the adjoint method, an independent second path for tests: stores the
// trajectory (O(T · N) memory) and runs backwards with the dense step Jacobians.
Eigen::VectorXd adjointGradient(const RobustProblem& problem, const Eigen::VectorXd& theta);

}  // namespace dloplan
