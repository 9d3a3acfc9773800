#include "dloplan/refine/sensitivity.hpp"

#include <cmath>
#include <limits>
#include <optional>

#include "common/distributed.hpp"
#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"
#include "refine/derivative_rows.hpp"

namespace dloplan {

namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Rows of Gauss–Newton residual Jacobians waiting to be added to H as one rank update (one
// large product is much faster than one per step).
class HessianAccumulator {
 public:
  HessianAccumulator(int rows, int parameters)
      : rows_(RowMatrix::Zero(rows, parameters)), hessian_(Eigen::MatrixXd::Zero(parameters, parameters)) {}

  // Room for `count` more rows; flushes first when needed.
  void reserve(int count) {
    if (used_ + count > rows_.rows()) flush();
    DLOPLAN_ASSERT(count <= rows_.rows(), "Hessian buffer too small");
  }
  auto row(int cols) { return rows_.row(used_++).head(cols); }
  auto rows(int count, int cols) {
    auto block = rows_.block(used_, 0, count, cols);
    used_ += count;
    return block;
  }
  void setActiveColumns(int cols) { cols_ = std::max(cols_, cols); }
  Eigen::MatrixXd& lower() { return hessian_; }  // direct additions go to the lower triangle

  void flush() {
    if (used_ == 0) return;
    hessian_.topLeftCorner(cols_, cols_)
        .selfadjointView<Eigen::Lower>()
        .rankUpdate(rows_.topLeftCorner(used_, cols_).transpose());
    used_ = 0;
  }
  Eigen::MatrixXd symmetric() {
    flush();
    return hessian_.selfadjointView<Eigen::Lower>();
  }

 private:
  RowMatrix rows_;
  Eigen::MatrixXd hessian_;
  int used_ = 0;
  int cols_ = 0;
};

struct SystemDerivatives {
  CostTerms terms;
  Eigen::VectorXd gradient;
  Eigen::MatrixXd hessian;       // whole (kAll), terminal part (kSplit, kTerminal)
  Eigen::MatrixXd step_hessian;  // kSplit: the time steps' part
  bool diverged = false;
};

// The velocity and acceleration terms' Gauss–Newton Hessian, Σ_s c_v V_sᵀV_s + c_a (V_s −
// V_{s−1})ᵀ(V_s − V_{s−1}) over the velocity sensitivities V_1..V_T (V_0 = 0), is Vᵀ(K ⊗ I)V
// with K = c_v I + c_a DᵀD tridiagonal. Its Cholesky factor L (K = LLᵀ) is bidiagonal, so
// the sum is the Gram matrix of one block of rows per step, L_ss V_s + L_{s+1,s} V_{s+1}: half
// the rows of the two terms taken apart (docs/refine.md).
struct RunningFactor {
  std::vector<double> diagonal;  // L_ss, s = 1..T at index s − 1
  std::vector<double> below;     // L_{s+1,s}

  RunningFactor(int steps, double c_vel, double c_acc)
      : diagonal(static_cast<std::size_t>(steps), 0.0), below(static_cast<std::size_t>(steps), 0.0) {
    if (!(c_vel > 0.0 || c_acc > 0.0)) return;  // no running terms: K = 0, no rows
    double previous = 0.0;                      // L_{s−1,s−1}
    for (int s = 0; s < steps; ++s) {
      const double k = c_vel + (s + 1 < steps ? 2.0 : 1.0) * c_acc;  // K_ss
      const double l_sub = s > 0 ? -c_acc / previous : 0.0;          // L_{s,s−1}
      if (s > 0) below[static_cast<std::size_t>(s) - 1] = l_sub;
      previous = std::sqrt(k - l_sub * l_sub);
      diagonal[static_cast<std::size_t>(s)] = previous;
    }
  }
};

// Columns of θ that can be nonzero in S during time step t: those of grasp steps up to the
// current one (causality), all while settling.
int activeColumns(const ControlSchedule& schedule, int t) {
  const int step = schedule.at(t).step;
  if (step < 0 || step + 1 >= schedule.numSteps()) return schedule.parameterCount();
  return schedule.offset(step + 1, 0, 0, 0);
}

SystemDerivatives systemDerivatives(const RobustProblem& problem, int index, const Eigen::VectorXd& theta,
                                    const RunningFactor& factor, HessianParts parts) {
  const RodSystem& system = problem.systems()[static_cast<std::size_t>(index)];
  const ControlSchedule& schedule = problem.schedule();
  const Objective& objective = problem.objective();
  const ObjectiveWeights& w = objective.weights();
  const int n = system.rod.numMasses();
  const int m = 2 * n;
  const int params = schedule.parameterCount();
  const double h = problem.integrator().dt();

  // Coefficients of the quadratic terms' gradients (c · r) and Hessians (c · ∂rᵀ∂r).
  const RunningWeights r = runningWeights(w, h);
  const double c_vel = 2.0 * r.velocity;
  const double c_acc = 2.0 * r.acceleration;
  const double c_u = 2.0 * r.control;
  const double w_fold = r.fold;

  SystemDerivatives out;
  out.gradient = Eigen::VectorXd::Zero(params);
  // Rows per step: velocities (2N), folds (< N) and, with limits, the grasp frames' residuals.
  const LimitTerms& limits = problem.limits();
  const int limit_rows = limits.hasPositionTerms() ? kMaxPositionResiduals : 0;
  // The time steps' rows go to `hessian`, the terminal ones to `terminal`: one and the same
  // accumulator unless the parts are wanted apart; none for the steps' rows with kTerminal.
  const bool steps = parts != HessianParts::kTerminal;
  HessianAccumulator hessian(steps ? detail::rankUpdateRows(n, limit_rows) : 0, steps ? params : 0);
  std::optional<HessianAccumulator> separate;
  if (parts != HessianParts::kAll) separate.emplace(detail::terminalRows(n), params);
  HessianAccumulator& terminal = separate ? *separate : hessian;
  std::vector<LimitTerms::PositionResidual> position_residuals;
  Eigen::RowVectorXd limit_row(params);
  const bool with_running = c_vel > 0.0 || c_acc > 0.0;

  // S_t = ∂X_t/∂θ, propagated through each step's derivatives (StepDerivatives).
  StateTangent sens(n, params);
  StateTangent sens_next(n, params);
  RodState current = system.initial;
  RodState next(n);
  DynamicsData data(n);
  StepDerivatives derivatives(n);
  std::array<GripperCommand, kMaxGrippers> commands{};
  // Per-step temporaries, allocated once.
  Eigen::VectorXd dv(m);
  Eigen::VectorXd weighted_v(m);
  Eigen::RowVectorXd fold_row(params);

  for (int t = 0; t < schedule.numTimeSteps(); ++t) {
    const int count = schedule.commands(t, theta, commands);
    const std::span<const GripperCommand> active(commands.data(), static_cast<std::size_t>(count));
    const int cols = activeColumns(schedule, t);
    if (problem.integrator().step(system.rod, current, active, next, data, &derivatives) != StepStatus::kOk) {
      out.diverged = true;
      return out;
    }
    objective.addRunning(current, next, active, out.terms);

    // S_{t+1} from S_t: the grasped pairs' rigid motion, its control term (du/dθ of the schedule's
    // pieces), then the rest, which may depend on the grasped pairs (an implicit step's free masses).
    derivatives.propagateGrasped(sens, sens_next, cols);
    const ControlSchedule::Instant instant = schedule.at(t);
    const auto powers = ControlSchedule::powers(instant.s);
    const std::span<const GraspJacobians::Gripper> grippers = derivatives.grippers();
    for (int g = 0; g < count; ++g) {
      const GraspJacobians::Gripper& grip = grippers[static_cast<std::size_t>(g)];
      auto xp = sens_next.x.middleRows<2>(2 * grip.point).leftCols(cols);
      auto xq = sens_next.x.middleRows<2>(2 * (grip.point + 1)).leftCols(cols);
      for (int c = 0; c < ControlSchedule::kChannels; ++c) {
        const int a0 = schedule.offset(instant.step, g, c, instant.piece);
        for (int k = 0; k < ControlSchedule::kCoefficients; ++k) {
          xp.col(a0 + k) += grip.dp_du.col(c) * powers[static_cast<std::size_t>(k)];
          xq.col(a0 + k) += grip.dq_du.col(c) * powers[static_cast<std::size_t>(k)];
        }
        // Control term: gradient c_u u and Hessian c_u (du/dθ)ᵀ(du/dθ), lower triangle.
        for (int k = 0; k < ControlSchedule::kCoefficients; ++k) {
          const double pk = powers[static_cast<std::size_t>(k)];
          out.gradient(a0 + k) += c_u * commands[static_cast<std::size_t>(g)].twist(c) * pk;
          if (!steps) continue;
          for (int l = 0; l <= k; ++l) {
            hessian.lower()(a0 + k, a0 + l) += c_u * pk * powers[static_cast<std::size_t>(l)];
          }
        }
      }
    }
    derivatives.propagateRest(sens, sens_next, cols);

    // Velocity and acceleration terms: r_v = v^{t+1}, r_a = v^{t+1} − v^t.
    const Eigen::Map<const Eigen::VectorXd> v_next(next.v.data(), m);
    const Eigen::Map<const Eigen::VectorXd> v_now(current.v.data(), m);
    dv = v_next - v_now;
    weighted_v = c_vel * v_next + c_acc * dv;
    out.gradient.head(cols).noalias() += sens_next.v.leftCols(cols).transpose() * weighted_v;
    dv *= c_acc;
    out.gradient.head(cols).noalias() -= sens.v.leftCols(cols).transpose() * dv;
    if (steps) {
      hessian.reserve(m + n + limit_rows);
      hessian.setActiveColumns(cols);
    }
    if (steps && with_running && t > 0) {  // the rows of V_t = sens.v (V_0 = 0 contributes none)
      const auto s = static_cast<std::size_t>(t) - 1;
      hessian.rows(m, cols) =
          factor.diagonal[s] * sens.v.leftCols(cols) + factor.below[s] * sens_next.v.leftCols(cols);
    }
    if (w_fold > 0.0) {
      objective.forEachFold(next.x, [&](int s, double, double d_rho, double d2_rho,
                                        const Eigen::Matrix<double, 6, 1>& dc) {
        const Eigen::RowVectorXd dc_dtheta = dc.transpose() * sens_next.x.middleRows<6>(2 * s).leftCols(cols);
        out.gradient.head(cols) += (w_fold * d_rho) * dc_dtheta.transpose();
        if (steps) hessian.row(cols) = std::sqrt(w_fold * d2_rho) * dc_dtheta;
      });
    }
    if (limit_rows > 0 && count > 0 && limits.positionsAt(t)) {
      // The grasp frames' residuals: ∂r/∂θ = Σ_g ∂r/∂p_g (S_p + S_q)/2 of the frame's masses.
      std::array<Eigen::Vector2d, kMaxGrippers> at;
      for (int g = 0; g < count; ++g)
        at[static_cast<std::size_t>(g)] =
            graspFramePosition(next.x, commands[static_cast<std::size_t>(g)].point);
      limits.positionResiduals(instant.step,
                               std::span<const Eigen::Vector2d>(at.data(), static_cast<std::size_t>(count)),
                               position_residuals);
      DLOPLAN_ASSERT(static_cast<int>(position_residuals.size()) <= limit_rows, "too many limit residuals");
      for (const LimitTerms::PositionResidual& res : position_residuals) {
        auto row = limit_row.head(cols);
        row.setZero();
        for (int g = 0; g < count; ++g) {
          const int p = commands[static_cast<std::size_t>(g)].point;
          const Eigen::RowVector2d d = 0.5 * res.d[static_cast<std::size_t>(g)].transpose();
          row.noalias() += d * sens_next.x.middleRows<2>(2 * p).leftCols(cols);
          row.noalias() += d * sens_next.x.middleRows<2>(2 * p + 2).leftCols(cols);
        }
        out.terms.limits += res.r * res.r;
        out.gradient.head(cols) += (2.0 * res.r) * row.transpose();
        if (steps) hessian.row(cols) = std::sqrt(2.0) * row;
      }
    }
    std::swap(current, next);
    std::swap(sens, sens_next);
  }

  objective.addTerminal(current, out.terms);
  out.terms.limits += limits.addRateDerivatives(theta, out.gradient, terminal.lower());
  const double c_goal = 2.0 * w.goal;
  const Eigen::Map<const Eigen::VectorXd> x_final(current.x.data(), m);
  const Eigen::Map<const Eigen::VectorXd> x_target(objective.target().data(), m);
  out.gradient.noalias() += sens.x.transpose() * (c_goal * (x_final - x_target));
  terminal.reserve(2 * m);
  terminal.setActiveColumns(params);
  if (with_running && !factor.diagonal.empty())
    terminal.rows(m, params) = factor.diagonal.back() * sens.v;  // V_T
  terminal.rows(m, params) = std::sqrt(c_goal) * sens.x;
  out.hessian = terminal.symmetric();
  if (parts == HessianParts::kSplit) out.step_hessian = hessian.symmetric();
  return out;
}

// One system's part as a message between processes. H is symmetric (symmetric() above), so
// its lower triangle travels and is mirrored back exactly.
void packSymmetric(detail::ByteWriter& out, const Eigen::MatrixXd& matrix) {
  const Eigen::Index n = matrix.rows();
  out.put(static_cast<long long>(n));
  for (Eigen::Index j = 0; j < n; ++j) out.put(matrix.col(j).data() + j, static_cast<std::size_t>(n - j));
}

void unpackSymmetric(detail::ByteReader& in, Eigen::MatrixXd& matrix) {
  long long n = 0;
  in.get(n);
  matrix.resize(n, n);
  for (Eigen::Index j = 0; j < n; ++j) in.get(matrix.col(j).data() + j, static_cast<std::size_t>(n - j));
  matrix.triangularView<Eigen::StrictlyUpper>() = matrix.transpose();
}

void packDerivatives(detail::ByteWriter& out, const SystemDerivatives& part) {
  out.put(part.diverged);
  if (part.diverged) return;
  out.put(part.terms);
  out.put(part.gradient);
  packSymmetric(out, part.hessian);
  packSymmetric(out, part.step_hessian);  // empty unless kSplit
}

void unpackDerivatives(detail::ByteReader& in, SystemDerivatives& part) {
  in.get(part.diverged);
  if (part.diverged) return;
  in.get(part.terms);
  in.get(part.gradient);
  unpackSymmetric(in, part.hessian);
  unpackSymmetric(in, part.step_hessian);
}

}  // namespace

RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     int threads) {
  Execution alone;
  alone.threads = threads;
  return computeDerivatives(problem, theta, alone);
}

RobustDerivatives computeDerivatives(const RobustProblem& problem, const Eigen::VectorXd& theta,
                                     const Execution& execution, HessianParts hessian_parts) {
  DLOPLAN_ASSERT(theta.size() == problem.parameterCount(), "θ does not fit the problem");
  std::vector<SystemDerivatives> parts(static_cast<std::size_t>(problem.numSystems()));
  const RunningWeights r = runningWeights(problem.objective().weights(), problem.integrator().dt());
  const RunningFactor factor(problem.schedule().numTimeSteps(), 2.0 * r.velocity, 2.0 * r.acceleration);
  // Under several processes each computes its share of the systems and gets the others'
  // (common/distributed.hpp); the sum below stays in system order, so the result is the same.
  const detail::Share share = detail::localShare(problem.numSystems(), execution.processes);
#pragma omp parallel for schedule(dynamic) num_threads(resolveThreads(execution.threads))
  for (int i = share.begin; i < share.end; ++i)
    parts[static_cast<std::size_t>(i)] = systemDerivatives(problem, i, theta, factor, hessian_parts);
  detail::shareResults(execution.processes, parts, share, packDerivatives, unpackDerivatives);

  RobustDerivatives out;
  const int params = problem.parameterCount();
  out.gradient = Eigen::VectorXd::Zero(params);
  out.hessian = Eigen::MatrixXd::Zero(params, params);
  const bool split = hessian_parts == HessianParts::kSplit;
  if (split) out.step_hessian = Eigen::MatrixXd::Zero(params, params);
  for (const SystemDerivatives& part : parts) {  // fixed order: independent of threads
    if (part.diverged) {
      out.diverged = true;
      out.cost = std::numeric_limits<double>::infinity();
      return out;
    }
    out.terms += part.terms;
    out.gradient += part.gradient;
    out.hessian += part.hessian;
    if (split) out.step_hessian += part.step_hessian;
  }
  const double scale = 1.0 / problem.numSystems();
  out.terms *= scale;
  out.gradient *= scale;
  out.hessian *= scale;
  if (split) {
    out.step_hessian *= scale;
    out.hessian += out.step_hessian;
  }
  out.cost = out.terms.total();
  return out;
}

Eigen::VectorXd adjointGradient(const RobustProblem& problem, const Eigen::VectorXd& theta) {
  const ControlSchedule& schedule = problem.schedule();
  const int steps = schedule.numTimeSteps();
  Eigen::VectorXd gradient = Eigen::VectorXd::Zero(problem.parameterCount());
  for (const RodSystem& system : problem.systems()) {
    const int n = system.rod.numMasses();
    const int m = 2 * n;
    std::vector<RodState> states(static_cast<std::size_t>(steps) + 1, RodState(n));
    states[0] = system.initial;
    DynamicsData data(n);
    std::array<GripperCommand, kMaxGrippers> commands{};
    for (int t = 0; t < steps; ++t) {
      const int count = schedule.commands(t, theta, commands);
      const StepStatus status = problem.integrator().step(
          system.rod, states[static_cast<std::size_t>(t)],
          std::span<const GripperCommand>(commands.data(), static_cast<std::size_t>(count)),
          states[static_cast<std::size_t>(t) + 1], data);
      DLOPLAN_ASSERT(status == StepStatus::kOk, "adjoint gradient of a diverged rollout");
    }
    // λ = dJ/dX_t in the packed per-mass order (x, y, vx, vy) of the dense Jacobians.
    const auto packPositions = [n](const Eigen::VectorXd& gx, const Eigen::VectorXd& gv) {
      Eigen::VectorXd packed(4 * n);
      for (int i = 0; i < n; ++i) packed.segment<4>(4 * i) << gx.segment<2>(2 * i), gv.segment<2>(2 * i);
      return packed;
    };
    const RodState& final_state = states.back();
    const Eigen::Map<const Eigen::VectorXd> x_final(final_state.x.data(), m);
    const Eigen::Map<const Eigen::VectorXd> x_target(problem.objective().target().data(), m);
    Eigen::VectorXd lambda = packPositions(2.0 * problem.objective().weights().goal * (x_final - x_target),
                                           Eigen::VectorXd::Zero(m));
    RodState scratch(n);
    Eigen::MatrixXd state_jacobian;
    Eigen::MatrixXd control_jacobian;
    Eigen::VectorXd z_gradient;
    for (int t = steps - 1; t >= 0; --t) {
      const int count = schedule.commands(t, theta, commands);
      const std::span<const GripperCommand> active(commands.data(), static_cast<std::size_t>(count));
      // Running cost of step t → t+1: direct terms in x^{t+1}, v^{t+1}, v^t and u^t.
      Eigen::MatrixXd unused;
      problem.objective().runningDerivatives(states[static_cast<std::size_t>(t)],
                                             states[static_cast<std::size_t>(t) + 1], active, z_gradient,
                                             unused);
      lambda += packPositions(z_gradient.head(m), z_gradient.segment(m, m));
      (void)problem.integrator().stepDense(system.rod, states[static_cast<std::size_t>(t)], active, scratch,
                                           data, state_jacobian, control_jacobian);
      Eigen::VectorXd du = z_gradient.tail(3 * count);
      if (count > 0) du += control_jacobian.transpose() * lambda;
      gradient += schedule.twistJacobian(t).transpose() * du;
      lambda = state_jacobian.transpose() * lambda;
      lambda += packPositions(Eigen::VectorXd::Zero(m), z_gradient.segment(2 * m, m));
    }
  }
  return gradient / problem.numSystems();
}

}  // namespace dloplan
