#include "dloplan/problem/objective.hpp"

#include "dloplan/common/error.hpp"

namespace dloplan {

Objective::Objective(const ObjectiveWeights& weights, Eigen::Matrix2Xd target, double dt)
    : weights_(weights), target_(std::move(target)), dt_(dt) {
  DLOPLAN_ASSERT(dt > 0.0, "objective needs a positive dt");
}

Eigen::Matrix<double, 6, 1> foldCosineGradient(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const double la = a.norm();
  const double lb = b.norm();
  const Eigen::Vector2d ua = a / la;
  const Eigen::Vector2d ub = b / lb;
  const double c = ua.dot(ub);
  const Eigen::Vector2d dc_da = (ub - c * ua) / la;
  const Eigen::Vector2d dc_db = (ua - c * ub) / lb;
  Eigen::Matrix<double, 6, 1> g;
  g.segment<2>(0) = -dc_da;
  g.segment<2>(2) = dc_da - dc_db;
  g.segment<2>(4) = dc_db;
  return g;
}

void Objective::addRunning(const RodState& before, const RodState& after,
                           std::span<const GripperCommand> commands, CostTerms& terms) const {
  const RunningWeights r = runningWeights(weights_, dt_);
  terms.velocity += r.velocity * after.v.squaredNorm();
  terms.acceleration += r.acceleration * (after.v - before.v).squaredNorm();
  double control = 0.0;
  for (const GripperCommand& c : commands) control += c.twist.squaredNorm();
  terms.control += r.control * control;
  if (weights_.fold > 0.0) {
    double fold = 0.0;
    forEachFold(after.x, [&](int, double rho, double, double, const auto&) { fold += rho; });
    terms.fold += r.fold * fold;
  }
}

void Objective::addTerminal(const RodState& final_state, CostTerms& terms) const {
  terms.goal += weights_.goal * (final_state.x - target_).squaredNorm();
}

void Objective::runningDerivatives(const RodState& before, const RodState& after,
                                   std::span<const GripperCommand> commands, Eigen::VectorXd& gradient,
                                   Eigen::MatrixXd& hessian) const {
  const int n = after.numMasses();
  const int m = 2 * n;
  const int nu = 3 * static_cast<int>(commands.size());
  // z = (x^t [0, m), v^t [m, 2m), v^{t−1} [2m, 3m), u [3m, 3m + nu)).
  gradient = Eigen::VectorXd::Zero(3 * m + nu);
  hessian = Eigen::MatrixXd::Zero(3 * m + nu, 3 * m + nu);
  const RunningWeights r = runningWeights(weights_, dt_);
  const Eigen::Map<const Eigen::VectorXd> v(after.v.data(), m);
  const Eigen::Map<const Eigen::VectorXd> v_prev(before.v.data(), m);
  const double cv = 2.0 * r.velocity;
  const double ca = 2.0 * r.acceleration;
  gradient.segment(m, m) += cv * v + ca * (v - v_prev);
  gradient.segment(2 * m, m) -= ca * (v - v_prev);
  hessian.block(m, m, m, m).diagonal().array() += cv + ca;
  hessian.block(2 * m, 2 * m, m, m).diagonal().array() += ca;
  hessian.block(m, 2 * m, m, m).diagonal().array() -= ca;
  hessian.block(2 * m, m, m, m).diagonal().array() -= ca;
  const double cu = 2.0 * r.control;
  for (std::size_t k = 0; k < commands.size(); ++k) {
    const auto offset = static_cast<Eigen::Index>(3 * m + 3 * k);
    gradient.segment<3>(offset) += cu * commands[k].twist;
    hessian.block<3, 3>(offset, offset).diagonal().array() += cu;
  }
  if (weights_.fold <= 0.0) return;
  // Exact: ρ'' ∇c ∇cᵀ + ρ' ∇²c, with ∇²c of c = â·b̂ in (a, b):
  //   ∂²c/∂a² = −(â g_aᵀ + g_a âᵀ)/|a| − c P_a/|a|²,   ∂²c/∂a∂b = P_a P_b / (|a||b|),
  // g_a = ∂c/∂a, P the projector orthogonal to the edge.
  const double wf = r.fold;
  forEachFold(
      after.x, [&](int s, double, double d_rho, double d2_rho, const Eigen::Matrix<double, 6, 1>& dc) {
        gradient.segment<6>(2 * s) += wf * d_rho * dc;
        const Eigen::Vector2d a = after.x.col(s + 1) - after.x.col(s);
        const Eigen::Vector2d b = after.x.col(s + 2) - after.x.col(s + 1);
        const double la = a.norm();
        const double lb = b.norm();
        const Eigen::Vector2d ua = a / la;
        const Eigen::Vector2d ub = b / lb;
        const double c = ua.dot(ub);
        const Eigen::Matrix2d pa = Eigen::Matrix2d::Identity() - ua * ua.transpose();
        const Eigen::Matrix2d pb = Eigen::Matrix2d::Identity() - ub * ub.transpose();
        const Eigen::Vector2d ga = (ub - c * ua) / la;
        const Eigen::Vector2d gb = (ua - c * ub) / lb;
        const Eigen::Matrix2d haa = -(ua * ga.transpose() + ga * ua.transpose()) / la - c * pa / (la * la);
        const Eigen::Matrix2d hbb = -(ub * gb.transpose() + gb * ub.transpose()) / lb - c * pb / (lb * lb);
        const Eigen::Matrix2d hab = pa * pb / (la * lb);
        // Map (a, b) to masses (s, s+1, s+2): a = x1 − x0, b = x2 − x1.
        Eigen::Matrix<double, 4, 6> map = Eigen::Matrix<double, 4, 6>::Zero();
        map.block<2, 2>(0, 0) = -Eigen::Matrix2d::Identity();
        map.block<2, 2>(0, 2) = Eigen::Matrix2d::Identity();
        map.block<2, 2>(2, 2) = -Eigen::Matrix2d::Identity();
        map.block<2, 2>(2, 4) = Eigen::Matrix2d::Identity();
        Eigen::Matrix4d hc;
        hc.block<2, 2>(0, 0) = haa;
        hc.block<2, 2>(0, 2) = hab;
        hc.block<2, 2>(2, 0) = hab.transpose();
        hc.block<2, 2>(2, 2) = hbb;
        const Eigen::Matrix<double, 6, 6> second = map.transpose() * hc * map;
        hessian.block<6, 6>(2 * s, 2 * s) += wf * (d2_rho * dc * dc.transpose() + d_rho * second);
      });
}

}  // namespace dloplan
