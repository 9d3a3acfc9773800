#include "dloplan/model/implicit_euler.hpp"

#include <fmt/format.h>

#include <cmath>

#include "dloplan/common/error.hpp"
#include "dloplan/model/abstracted_forces.hpp"

namespace dloplan {

namespace {

using Eigen::Matrix2d;
using Eigen::Vector2d;

constexpr double kArmijo = 1e-4;
// Near the solution Φ's decrease drops below its rounding; within this factor of the
// tolerance a full Newton step is taken without the Armijo test.
constexpr double kRounding = 1e-13;

// Lower band (half-bandwidth 5: 2×2 blocks two masses apart) of A = (m/h² + c/h) I − ∂F/∂x
// over the free coordinates.
// With `projected`, the terms' exact part `replaced` is swapped for their projected Hessian:
// the matrix of projected Newton.
void assembleHessian(const ForceJacobians& jac, const ForceJacobians* replaced,
                     const BlockBandMatrix<2>* projected, const std::vector<int>& free_index, double diagonal,
                     int free_masses, Eigen::MatrixXd& band) {
  band.setZero(2 * free_masses, 6);
  const int n = static_cast<int>(free_index.size());
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    for (int j = std::max(0, i - 2); j <= i; ++j) {
      const int fj = free_index[static_cast<std::size_t>(j)];
      if (fj < 0) continue;
      Matrix2d block = -jac.dx(i, j);
      if (projected != nullptr) block += replaced->dx(i, j) + (*projected)(i, j);
      if (i == j) block.diagonal().array() += diagonal;
      for (int r = 0; r < 2; ++r) {
        for (int s = 0; s < 2; ++s) {
          const int row = 2 * fi + r;
          const int col = 2 * fj + s;
          if (col <= row) band(row, row - col) = block(r, s);
        }
      }
    }
  }
}

}  // namespace

const char* toString(StepStatus status) {
  switch (status) {
    case StepStatus::kOk:
      return "ok";
    case StepStatus::kNonFinite:
      return "non_finite";
    case StepStatus::kMaxIterations:
      return "newton_max_iterations";
    case StepStatus::kLineSearchFailed:
      return "line_search_failed";
    case StepStatus::kNotMinimum:
      return "not_a_minimum";
  }
  return "unknown";
}

bool ImplicitEulerOptions::isValid(std::string* error) const {
  const auto fail = [&](const char* field, const std::string& what) {
    if (error != nullptr) *error = fmt::format("{}: {}", field, what);
    return false;
  };
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) return fail("tolerance", "must be positive");
  if (!kMaxIterationsRange.contains(max_iterations)) {
    return fail("max_iterations",
                fmt::format("must be between {} and {}", kMaxIterationsRange.min, kMaxIterationsRange.max));
  }
  if (max_line_search < 1) return fail("max_line_search", "must be at least 1");
  return true;
}

ImplicitStepJacobians::ImplicitStepJacobians(int num_masses)
    : GraspJacobians(num_masses), force(num_masses), free_index(static_cast<std::size_t>(num_masses), -1) {}

ImplicitStepData::ImplicitStepData(int num_masses)
    : iterate(num_masses),
      trial(2, num_masses),
      force(2, num_masses),
      jacobians(num_masses),
      projected_exact(num_masses),
      projected(num_masses),
      scratch_force(2, num_masses),
      grasped(static_cast<std::size_t>(num_masses), 0),
      free_index(static_cast<std::size_t>(num_masses), -1),
      band(2 * num_masses, 6),
      gradient(2 * num_masses),
      direction(2 * num_masses, 1) {}

ImplicitEuler::ImplicitEuler(double dt, std::vector<std::shared_ptr<const ForceTerm>> terms, double damping,
                             ImplicitEulerOptions options)
    : dt_(dt), terms_(std::move(terms)), damping_(damping), options_(options) {
  DLOPLAN_ASSERT(dt > 0.0 && std::isfinite(dt), "time step must be positive");
  DLOPLAN_ASSERT(damping >= 0.0 && std::isfinite(damping), "damping must be finite and >= 0");
  DLOPLAN_ASSERT(options.isValid(nullptr), "invalid implicit Euler options");
  for (const auto& term : terms_) {
    DLOPLAN_ASSERT(term->isConservative(), "implicit Euler takes conservative terms; damping is separate");
  }
}

ImplicitEuler ImplicitEuler::abstracted(double dt, double damping, ImplicitEulerOptions options) {
  ImplicitEuler integrator(
      dt, {std::make_shared<TensionOnlyStretchForce>(), std::make_shared<AbstractedBendingForce>()}, damping,
      options);
  integrator.abstracted_model_ = true;
  return integrator;
}

double ImplicitEuler::potentialEnergy(const Rod& rod, const Eigen::Matrix2Xd& x) const {
  double energy = 0.0;
  for (const auto& term : terms_) energy += term->energy(rod, x);
  return energy;
}

double ImplicitEuler::incrementalPotential(const Rod& rod, const RodState& in, const Eigen::Matrix2Xd& x_next,
                                           const std::vector<char>& grasped) const {
  const double h = dt_;
  const double m = rod.material().mass;
  double inertia = 0.0;
  for (int i = 0; i < rod.numMasses(); ++i) {
    if (grasped[static_cast<std::size_t>(i)]) continue;
    const Vector2d dx = x_next.col(i) - in.x.col(i);
    inertia +=
        0.5 * m / (h * h) * (dx - h * in.v.col(i)).squaredNorm() + 0.5 * damping_ / h * dx.squaredNorm();
  }
  return inertia + potentialEnergy(rod, x_next);
}

StepStatus ImplicitEuler::step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers,
                               RodState& out, ImplicitStepData& data,
                               ImplicitStepJacobians* jacobians) const {
  const int n = rod.numMasses();
  DLOPLAN_ASSERT(in.numMasses() == n && out.numMasses() == n, "state size differs from rod");
  DLOPLAN_ASSERT(&in != &out, "step: in and out must differ");
  DLOPLAN_ASSERT(grippers.size() <= static_cast<std::size_t>(kMaxGrippers), "too many grippers");
  const double h = dt_;
  const double m = rod.material().mass;
  const double diagonal = m / (h * h) + damping_ / h;

  std::fill(data.grasped.begin(), data.grasped.end(), 0);
  for (const GripperCommand& g : grippers) {
    DLOPLAN_ASSERT(g.point >= 0 && g.point + 1 < n, "grasp point outside the rod");
    DLOPLAN_ASSERT(!data.grasped[g.point] && !data.grasped[g.point + 1], "grasps overlap");
    data.grasped[g.point] = data.grasped[g.point + 1] = 1;
  }
  int free_masses = 0;
  for (int i = 0; i < n; ++i)
    data.free_index[static_cast<std::size_t>(i)] = data.grasped[i] ? -1 : free_masses++;
  const int dofs = 2 * free_masses;

  // Start from the explicit prediction x + Δt v (or, where Φ is infinite there, from x).
  Eigen::Matrix2Xd& x = data.iterate.x;
  x = in.x;
  for (int i = 0; i < n; ++i) {
    if (!data.grasped[i]) x.col(i) += h * in.v.col(i);
  }
  for (const GripperCommand& g : grippers) {
    Vector2d xp;
    Vector2d xq;
    moveGraspedPair(in.x.col(g.point), in.x.col(g.point + 1), g.twist, h, xp, xq);
    x.col(g.point) = xp;
    x.col(g.point + 1) = xq;
  }
  double phi = incrementalPotential(rod, in, x, data.grasped);
  if (!std::isfinite(phi)) {
    for (int i = 0; i < n; ++i) {
      if (!data.grasped[i]) x.col(i) = in.x.col(i);
    }
    phi = incrementalPotential(rod, in, x, data.grasped);
    if (!std::isfinite(phi)) return StepStatus::kNonFinite;
  }

  const double tolerance = options_.tolerance * diagonal * rod.restLengths().mean();
  data.residual_tolerance = tolerance;
  auto gradient = data.gradient.head(dofs);
  auto direction = data.direction.topRows(dofs);
  bool converged = false;
  data.iterations = 0;
  for (int iteration = 0;; ++iteration) {
    data.force.setZero();
    data.jacobians.setZero();
    for (const auto& term : terms_) term->addForce(rod, data.iterate, data.force, &data.jacobians);
    for (int i = 0; i < n; ++i) {
      const int fi = data.free_index[static_cast<std::size_t>(i)];
      if (fi < 0) continue;
      const Vector2d dx = x.col(i) - in.x.col(i);
      gradient.segment<2>(2 * fi) = diagonal * dx - (m / h) * in.v.col(i) - data.force.col(i);
    }
    if (!gradient.allFinite()) return StepStatus::kNonFinite;
    data.residual = dofs > 0 ? gradient.lpNorm<Eigen::Infinity>() : 0.0;
    data.iterations = iteration;
    if (data.residual <= tolerance) {
      converged = true;
      break;
    }
    if (iteration == options_.max_iterations) break;

    // Newton on the exact Hessian where it is positive definite (quadratic convergence near the
    // solution). Where it is not (bending near buckling and folds), projected Newton: every
    // bending node's Hessian clipped to positive semidefinite; a shift by a multiple of the
    // identity stays as the last resort (Nocedal & Wright, Alg. 3.3).
    assembleHessian(data.jacobians, nullptr, nullptr, data.free_index, diagonal, free_masses, data.band);
    bool factored = data.factor.factorize(data.band);
    if (!factored) {
      data.projected.setZero();
      data.projected_exact.setZero();
      data.scratch_force.setZero();
      for (const auto& term : terms_) {
        if (term->addProjectedEnergyHessian(rod, x, data.projected)) {
          term->addForce(rod, data.iterate, data.scratch_force, &data.projected_exact);
        }
      }
      assembleHessian(data.jacobians, &data.projected_exact, &data.projected, data.free_index, diagonal,
                      free_masses, data.band);
      factored = data.factor.factorize(data.band);
    }
    double shift = 0.0;
    while (!factored) {
      const double next = shift == 0.0 ? 1e-6 * diagonal : 10.0 * shift;
      if (next > 1e8 * diagonal) return StepStatus::kLineSearchFailed;
      data.band.col(0).array() += next - shift;
      shift = next;
      factored = data.factor.factorize(data.band);
    }
    direction.col(0) = -gradient;
    data.factor.solveInPlace(direction);
    const double slope = gradient.dot(direction.col(0));

    bool accepted = false;
    double alpha = 1.0;
    for (int k = 0; k < options_.max_line_search && !accepted; ++k, alpha *= 0.5) {
      data.trial = x;
      for (int i = 0; i < n; ++i) {
        const int fi = data.free_index[static_cast<std::size_t>(i)];
        if (fi >= 0) data.trial.col(i) += alpha * direction.block<2, 1>(2 * fi, 0);
      }
      const double phi_trial = incrementalPotential(rod, in, data.trial, data.grasped);
      if (!std::isfinite(phi_trial)) continue;
      // Near the solution Φ's decrease is lost in its rounding: take the full step when Φ
      // changes by no more than that.
      const bool rounding =
          k == 0 && std::abs(phi_trial - phi) <= kRounding * std::max(std::abs(phi), std::abs(phi_trial));
      if (phi_trial <= phi + kArmijo * alpha * slope || rounding) {
        x = data.trial;
        phi = phi_trial;
        accepted = true;
      }
    }
    if (!accepted) return StepStatus::kLineSearchFailed;
  }
  if (!converged) return StepStatus::kMaxIterations;

  // The step is the potential's minimizer: its exact Hessian must be positive definite there
  // (this is also the matrix the derivatives solve with).
  if (dofs > 0) {
    assembleHessian(data.jacobians, nullptr, nullptr, data.free_index, diagonal, free_masses, data.band);
    if (!data.factor.factorize(data.band)) return StepStatus::kNotMinimum;
  }
  out.x = x;
  out.v = (x - in.x) / h;
  if (!out.x.allFinite() || !out.v.allFinite()) return StepStatus::kNonFinite;

  if (jacobians != nullptr) {
    jacobians->force.dx = data.jacobians.dx;
    jacobians->hessian_factor = data.factor;
    jacobians->free_index = data.free_index;
    jacobians->free_masses = free_masses;
    jacobians->grasped = data.grasped;
    jacobians->num_grippers = static_cast<int>(grippers.size());
    for (std::size_t k = 0; k < grippers.size(); ++k) {
      const GripperCommand& g = grippers[k];
      jacobians->grippers[k] = graspJacobian(g, in.x.col(g.point), in.x.col(g.point + 1), h);
    }
    jacobians->dt = h;
    jacobians->mass = m;
    jacobians->damping = damping_;
  }
  return StepStatus::kOk;
}

Eigen::MatrixXd ImplicitStepJacobians::denseStateJacobian() const {
  const int n = numMasses();
  const double h = dt;
  const double diagonal = mass / (h * h) + damping / h;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4 * n, 4 * n);
  // Grasped rows: the rigid motion; their velocity is the displacement over Δt.
  // gripper_dx[j] holds ∂x'_j/∂x_k for the grasped masses j.
  std::vector<std::array<std::pair<int, Matrix2d>, 2>> gripper_dx(static_cast<std::size_t>(n));
  for (int k = 0; k < num_grippers; ++k) {
    const GraspJacobians::Gripper& g = grippers[static_cast<std::size_t>(k)];
    const int p = g.point;
    const int q = p + 1;
    gripper_dx[static_cast<std::size_t>(p)] = {{{p, g.dpp}, {q, g.dpq}}};
    gripper_dx[static_cast<std::size_t>(q)] = {{{p, g.dqp}, {q, g.dqq}}};
    for (const int a : {p, q}) {
      for (const auto& [b, block] : gripper_dx[static_cast<std::size_t>(a)]) {
        jac.block<2, 2>(4 * a, 4 * b) = block;
        Matrix2d dv = block;
        if (a == b) dv -= Matrix2d::Identity();
        jac.block<2, 2>(4 * a + 2, 4 * b) = dv / h;
      }
    }
  }
  if (free_masses == 0) return jac;
  // Free rows: A dy = a dx_f + (m/h) dv_f + ∂F_f/∂x'_g dx'_g.
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(2 * free_masses, 4 * n);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    rhs.block<2, 2>(2 * fi, 4 * i).diagonal().setConstant(diagonal);
    rhs.block<2, 2>(2 * fi, 4 * i + 2).diagonal().setConstant(mass / h);
    for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
      if (!grasped[static_cast<std::size_t>(j)]) continue;
      for (const auto& [b, block] : gripper_dx[static_cast<std::size_t>(j)]) {
        rhs.block<2, 2>(2 * fi, 4 * b) += force.dx(i, j) * block;
      }
    }
  }
  hessian_factor.solveInPlace(rhs);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    for (int col = 0; col < 4 * n; ++col) {
      jac.block<2, 1>(4 * i, col) = rhs.block<2, 1>(2 * fi, col);
      jac.block<2, 1>(4 * i + 2, col) = rhs.block<2, 1>(2 * fi, col) / h;
    }
    jac.block<2, 2>(4 * i + 2, 4 * i).diagonal().array() -= 1.0 / h;
  }
  return jac;
}

void ImplicitStepJacobians::propagateFree(const StateTangent& tangent, StateTangent& next, int cols,
                                          StateTangent::Rows& rhs) const {
  if (free_masses == 0) return;
  const int n = numMasses();
  const double h = dt;
  const double h_m = dt / mass;
  const double inertia = mass / (h * h) + damping / h;
  // Sized as the tangents once, so the solve's layout (and its rounding) never varies.
  if (rhs.rows() != tangent.x.rows() || rhs.cols() != tangent.x.cols())
    rhs = StateTangent::Rows::Zero(tangent.x.rows(), tangent.x.cols());
  // A T'_f = (m/h² + c/h) T_x,f + (m/h) T_v,f + ∂F_f/∂x'_g T'_x,g (docs/abstracted.md).
  auto r = rhs.topLeftCorner(2 * free_masses, cols);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    auto row = r.middleRows<2>(2 * fi);
    row = inertia * tangent.x.middleRows<2>(2 * i).leftCols(cols) +
          (1.0 / h_m) * tangent.v.middleRows<2>(2 * i).leftCols(cols);
    for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
      if (grasped[static_cast<std::size_t>(j)])
        row.noalias() += force.dx(i, j) * next.x.middleRows<2>(2 * j).leftCols(cols);
    }
  }
  hessian_factor.solveInPlace(r);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    next.x.middleRows<2>(2 * i).leftCols(cols) = r.middleRows<2>(2 * fi);
    next.v.middleRows<2>(2 * i).leftCols(cols) =
        (r.middleRows<2>(2 * fi) - tangent.x.middleRows<2>(2 * i).leftCols(cols)) / h;
  }
}

Eigen::MatrixXd ImplicitStepJacobians::denseControlJacobian() const {
  const int n = numMasses();
  const double h = dt;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4 * n, 3 * num_grippers);
  Eigen::MatrixXd grasped_du = Eigen::MatrixXd::Zero(2 * n, 3 * num_grippers);  // ∂x'_g/∂u
  for (int k = 0; k < num_grippers; ++k) {
    const GraspJacobians::Gripper& g = grippers[static_cast<std::size_t>(k)];
    grasped_du.block<2, 3>(2 * g.point, 3 * k) = g.dp_du;
    grasped_du.block<2, 3>(2 * (g.point + 1), 3 * k) = g.dq_du;
  }
  for (int i = 0; i < n; ++i) {
    if (!grasped[static_cast<std::size_t>(i)]) continue;
    jac.middleRows<2>(4 * i) = grasped_du.middleRows<2>(2 * i);
    jac.middleRows<2>(4 * i + 2) = grasped_du.middleRows<2>(2 * i) / h;
  }
  if (free_masses == 0 || num_grippers == 0) return jac;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(2 * free_masses, 3 * num_grippers);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
      if (grasped[static_cast<std::size_t>(j)])
        rhs.middleRows<2>(2 * fi) += force.dx(i, j) * grasped_du.middleRows<2>(2 * j);
    }
  }
  hessian_factor.solveInPlace(rhs);
  for (int i = 0; i < n; ++i) {
    const int fi = free_index[static_cast<std::size_t>(i)];
    if (fi < 0) continue;
    jac.middleRows<2>(4 * i) = rhs.middleRows<2>(2 * fi);
    jac.middleRows<2>(4 * i + 2) = rhs.middleRows<2>(2 * fi) / h;
  }
  return jac;
}

}  // namespace dloplan
