#pragma once

#include <Eigen/Core>

#include "dloplan/problem/robust_problem.hpp"

namespace dloplan::test {

// The Gauss–Newton Hessian of the robust objective from its definition, with dense
// sensitivities S_{t+1} = A S_t + B du/dθ from the integrator's dense step Jacobians, for either
// model: an independent check of computeDerivatives' banded propagation and factored rows.
Eigen::MatrixXd referenceHessian(const RobustProblem& problem, const Eigen::VectorXd& theta);

}  // namespace dloplan::test
