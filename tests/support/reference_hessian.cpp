#include "support/reference_hessian.hpp"

#include <gtest/gtest.h>

#include <array>
#include <span>

namespace dloplan::test {

// H = Σ_t Zᵀ ∂²ℓ/∂z² Z + fold and goal terms, with Z = dz/dθ from dense sensitivities
// S_{t+1} = A S_t + B du/dθ: the definition, built independently of the banded propagation
// and the factored accumulation in computeDerivatives. For the fold term the Gauss–Newton form
// ρ'' ∇c ∇cᵀ (the exact objective Hessian adds ρ' ∇²c, which Gauss–Newton leaves out).
Eigen::MatrixXd referenceHessian(const RobustProblem& problem, const Eigen::VectorXd& theta) {
  const ControlSchedule& schedule = problem.schedule();
  const Objective& objective = problem.objective();
  ObjectiveWeights quadratic = objective.weights();
  quadratic.fold = 0.0;
  const Objective running(quadratic, objective.target(), objective.dt());
  const int params = problem.parameterCount();
  Eigen::MatrixXd hessian = Eigen::MatrixXd::Zero(params, params);
  for (const RodSystem& system : problem.systems()) {
    const int n = system.rod.numMasses();
    const int m = 2 * n;
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(4 * n, params);  // rows (x, y, vx, vy) per mass
    RodState current = system.initial;
    RodState next(n);
    DynamicsData data(n);
    std::array<GripperCommand, kMaxGrippers> commands{};
    Eigen::MatrixXd a;
    Eigen::MatrixXd b;
    Eigen::VectorXd gradient_z;
    Eigen::MatrixXd hessian_z;
    const auto positions = [n](const Eigen::MatrixXd& packed) {
      Eigen::MatrixXd out(2 * n, packed.cols());
      for (int i = 0; i < n; ++i) out.middleRows<2>(2 * i) = packed.middleRows<2>(4 * i);
      return out;
    };
    const auto velocities = [n](const Eigen::MatrixXd& packed) {
      Eigen::MatrixXd out(2 * n, packed.cols());
      for (int i = 0; i < n; ++i) out.middleRows<2>(2 * i) = packed.middleRows<2>(4 * i + 2);
      return out;
    };
    for (int t = 0; t < schedule.numTimeSteps(); ++t) {
      const int count = schedule.commands(t, theta, commands);
      const std::span<const GripperCommand> active(commands.data(), static_cast<std::size_t>(count));
      EXPECT_EQ(problem.integrator().stepDense(system.rod, current, active, next, data, a, b),
                StepStatus::kOk);
      Eigen::MatrixXd s_next = a * s;
      Eigen::MatrixXd du = Eigen::MatrixXd::Zero(3 * count, params);
      if (count > 0) {
        du = schedule.twistJacobian(t);
        s_next += b * du;
      }
      running.runningDerivatives(current, next, active, gradient_z, hessian_z);
      Eigen::MatrixXd z(3 * m + 3 * count, params);
      z.topRows(m) = positions(s_next);
      z.middleRows(m, m) = velocities(s_next);
      z.middleRows(2 * m, m) = velocities(s);
      z.bottomRows(3 * count) = du;
      hessian += z.transpose() * hessian_z * z;
      const Eigen::MatrixXd sx = positions(s_next);
      objective.forEachFold(
          next.x, [&](int k, double, double, double d2_rho, const Eigen::Matrix<double, 6, 1>& dc) {
            const Eigen::RowVectorXd row = dc.transpose() * sx.middleRows<6>(2 * k);
            hessian += (objective.dt() * objective.weights().fold * d2_rho) * row.transpose() * row;
          });
      s = s_next;
      std::swap(current, next);
    }
    const Eigen::MatrixXd sx = positions(s);
    hessian += 2.0 * objective.weights().goal * sx.transpose() * sx;
  }
  return hessian / problem.numSystems();
}

}  // namespace dloplan::test
