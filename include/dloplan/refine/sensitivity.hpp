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
struct RobustDerivatives {
  double cost = 0.0;  // mean over systems; +inf when a rollout diverged
  CostTerms terms;    // mean terms
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;  // symmetric
  bool diverged = false;
};

RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     int threads = 0);
// The same, collective over `execution.processes` when there are several: each computes its share
// of the systems and they exchange them; every process gets the same derivatives.
RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     const Execution& execution);

// The gradient by the adjoint method, an independent second path for tests: stores the
// trajectory (O(T · N) memory) and runs backwards with the dense step Jacobians.
Eigen::VectorXd adjointGradient(const RobustProblem& problem, const Eigen::VectorXd& theta);

}  // namespace dloplan
