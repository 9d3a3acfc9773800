#pragma once

#include <Eigen/Core>

#include "dloplan/model/rod.hpp"

namespace dloplan {

// Linear stability of symplectic Euler for the rod about a configuration at rest.
// With stiffness K (Hessian of stretch + bending) and damping C (friction and the internal
// damping linearized at v = 0), a mode obeys x'' = −ω² x − c x', and the step is stable iff
// ω² Δt² + 2 c Δt < 4, i.e. Δt < (−c + sqrt(c² + 4 ω²)) / ω² (ω Δt < 2 when c = 0). Friction
// alone (C = (μ/d) I) commutes with K and the bound is exact; with internal damping it takes the
// largest ω and the largest c together, which bounds every mode (docs/model.md).
struct StabilityEstimate {
  double omega_max = 0.0;  // rad/s, highest undamped frequency sqrt(λ_max(K)/m)
  double damping = 0.0;    // 1/s, largest damping rate λ_max(C)/m (friction alone: μ/(m d))
  double max_dt = 0.0;     // s, largest stable step
  bool exact = true;       // λ_max from an eigen-solver (false: a Gershgorin upper bound)
};

// At `shape` (the rod's rest shape for a rod at rest). Exact eigenvalues up to a few hundred
// masses, a Gershgorin bound (conservative) beyond.
StabilityEstimate estimateStability(const Rod& rod, const Eigen::Matrix2Xd& shape);

}  // namespace dloplan
