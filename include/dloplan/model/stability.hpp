#pragma once

#include <Eigen/Core>

#include "dloplan/model/rod.hpp"

namespace dloplan {

// Linear stability of symplectic Euler for the rod about a configuration at rest.
// With stiffness K (Hessian of stretch + bending) and friction linearized at v = 0, every mode
// obeys x'' = −ω² x − c x' with c = μ/(m d), and the step is stable iff
// ω² Δt² + 2 c Δt < 4, i.e. Δt < (−c + sqrt(c² + 4 ω²)) / ω² (ω Δt < 2 when c = 0).
struct StabilityEstimate {
  double omega_max = 0.0;  // rad/s, highest undamped frequency sqrt(λ_max(K)/m)
  double damping = 0.0;    // 1/s, friction's c = μ/(m d)
  double max_dt = 0.0;     // s, largest stable step
  bool exact = true;       // λ_max from an eigen-solver (false: a Gershgorin upper bound)
};

// At `shape` (the rod's rest shape for a rod at rest). Exact eigenvalues up to a few hundred
// masses, a Gershgorin bound (conservative) beyond.
StabilityEstimate estimateStability(const Rod& rod, const Eigen::Matrix2Xd& shape);

}  // namespace dloplan
