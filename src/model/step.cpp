#include "dloplan/model/step.hpp"

#include <cmath>

#include "dloplan/common/error.hpp"
#include "model/vector2.hpp"

namespace dloplan {

namespace {

using Eigen::Matrix2d;
using Eigen::Vector2d;

Matrix2d rotation(double angle) {
  const double c = std::cos(angle);
  const double s = std::sin(angle);
  Matrix2d r;
  r << c, -s, s, c;
  return r;
}

}  // namespace

void moveGraspedPair(const Vector2d& xp, const Vector2d& xq, const Eigen::Vector3d& twist, double dt,
                     Vector2d& xp_next, Vector2d& xq_next) {
  const Vector2d centre = 0.5 * (xp + xq) + dt * twist.head<2>();
  const Vector2d half = rotation(dt * twist.z()) * (0.5 * (xp - xq));
  xp_next = centre + half;
  xq_next = centre - half;
}

SymplecticEuler::SymplecticEuler(double dt)
    : SymplecticEuler(dt, {std::make_shared<StretchForce>(), std::make_shared<BendingForce>(),
                           std::make_shared<FrictionForce>(), std::make_shared<BendingDampingForce>(),
                           std::make_shared<StretchDampingForce>()}) {
  full_model_ = true;
}

SymplecticEuler::SymplecticEuler(double dt, std::vector<std::shared_ptr<const ForceTerm>> terms)
    : dt_(dt), terms_(std::move(terms)) {
  DLOPLAN_ASSERT(dt > 0.0 && std::isfinite(dt), "time step must be positive");
}

void SymplecticEuler::forces(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                             ForceJacobians* jacobians) const {
  force.setZero();
  if (jacobians != nullptr) jacobians->setZero();
  for (const auto& term : terms_) term->addForce(rod, state, force, jacobians);
}

void SymplecticEuler::step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers,
                           RodState& out, StepData& data, StepJacobians* jacobians) const {
  const int n = rod.numMasses();
  DLOPLAN_ASSERT(in.numMasses() == n && out.numMasses() == n, "state size differs from rod");
  DLOPLAN_ASSERT(&in != &out, "step: in and out must differ");
  DLOPLAN_ASSERT(grippers.size() <= static_cast<std::size_t>(kMaxGrippers), "too many grippers");

  std::fill(data.grasped.begin(), data.grasped.end(), 0);
  for (const GripperCommand& g : grippers) {
    DLOPLAN_ASSERT(g.point >= 0 && g.point + 1 < n, "grasp point outside the rod");
    DLOPLAN_ASSERT(!data.grasped[g.point] && !data.grasped[g.point + 1], "grasps overlap");
    data.grasped[g.point] = data.grasped[g.point + 1] = 1;
  }

  ForceJacobians* force_jacobians = jacobians != nullptr ? &jacobians->force : nullptr;
  forces(rod, in, data.force, force_jacobians);

  const double h = dt_;
  const double inv_mass = 1.0 / rod.material().mass;
  for (int i = 0; i < n; ++i) {
    if (data.grasped[i]) continue;
    out.v.col(i) = in.v.col(i) + (h * inv_mass) * data.force.col(i);
    out.x.col(i) = in.x.col(i) + h * out.v.col(i);
  }

  for (const GripperCommand& g : grippers) {
    const int p = g.point;
    const int q = p + 1;
    Vector2d xp_next;
    Vector2d xq_next;
    moveGraspedPair(in.x.col(p), in.x.col(q), g.twist, h, xp_next, xq_next);
    out.x.col(p) = xp_next;
    out.x.col(q) = xq_next;
    out.v.col(p) = (xp_next - in.x.col(p)) / h;
    out.v.col(q) = (xq_next - in.x.col(q)) / h;
  }

  if (jacobians == nullptr) return;
  jacobians->dt = h;
  jacobians->mass = rod.material().mass;
  jacobians->grasped = data.grasped;
  jacobians->num_grippers = static_cast<int>(grippers.size());
  for (std::size_t k = 0; k < grippers.size(); ++k) {
    const GripperCommand& g = grippers[k];
    jacobians->grippers[k] = graspJacobian(g, in.x.col(g.point), in.x.col(g.point + 1), h);
  }
}

GraspJacobians::Gripper graspJacobian(const GripperCommand& g, const Vector2d& xp, const Vector2d& xq,
                                      double dt) {
  GraspJacobians::Gripper blocks;
  const Matrix2d r = rotation(dt * g.twist.z());
  const Matrix2d half_identity = 0.5 * Matrix2d::Identity();
  blocks.point = g.point;
  blocks.dpp = blocks.dqq = half_identity + 0.5 * r;
  blocks.dpq = blocks.dqp = half_identity - 0.5 * r;
  const Vector2d half_next = r * (0.5 * (xp - xq));
  blocks.dp_du.leftCols<2>() = dt * Matrix2d::Identity();
  blocks.dq_du.leftCols<2>() = dt * Matrix2d::Identity();
  blocks.dp_du.col(2) = dt * perp(half_next);
  blocks.dq_du.col(2) = -dt * perp(half_next);
  return blocks;
}

void GraspJacobians::propagateGraspedPositions(const StateTangent& tangent, StateTangent& next,
                                               int cols) const {
  for (const Gripper& grip : active()) {
    const int p = grip.point;
    const int q = p + 1;
    auto xp = next.x.middleRows<2>(2 * p).leftCols(cols);
    auto xq = next.x.middleRows<2>(2 * q).leftCols(cols);
    xp.noalias() = grip.dpp * tangent.x.middleRows<2>(2 * p).leftCols(cols);
    xp.noalias() += grip.dpq * tangent.x.middleRows<2>(2 * q).leftCols(cols);
    xq.noalias() = grip.dqp * tangent.x.middleRows<2>(2 * p).leftCols(cols);
    xq.noalias() += grip.dqq * tangent.x.middleRows<2>(2 * q).leftCols(cols);
  }
}

void GraspJacobians::propagateGraspedVelocities(const StateTangent& tangent, StateTangent& next,
                                                int cols) const {
  const double h = dt;
  for (const Gripper& grip : active()) {
    for (const int a : {grip.point, grip.point + 1}) {
      next.v.middleRows<2>(2 * a).leftCols(cols) =
          (next.x.middleRows<2>(2 * a).leftCols(cols) - tangent.x.middleRows<2>(2 * a).leftCols(cols)) / h;
    }
  }
}

void StepJacobians::propagateFree(const StateTangent& tangent, StateTangent& next, int cols) const {
  const int n = numMasses();
  const double h = dt;
  const double h_m = dt / mass;
  for (int i = 0; i < n; ++i) {
    if (grasped[static_cast<std::size_t>(i)]) continue;
    // v'_i = v_i + h/m F_i;  x'_i = x_i + h v'_i. Zero blocks (a term's idle coupling) skipped.
    auto v_row = next.v.middleRows<2>(2 * i).leftCols(cols);
    v_row = tangent.v.middleRows<2>(2 * i).leftCols(cols);
    for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
      const Matrix2d& fx = force.dx(i, j);
      const Matrix2d& fv = force.dv(i, j);
      if (!fx.isZero(0.0)) v_row.noalias() += (h_m * fx) * tangent.x.middleRows<2>(2 * j).leftCols(cols);
      if (!fv.isZero(0.0)) v_row.noalias() += (h_m * fv) * tangent.v.middleRows<2>(2 * j).leftCols(cols);
    }
    next.x.middleRows<2>(2 * i).leftCols(cols) = tangent.x.middleRows<2>(2 * i).leftCols(cols) + h * v_row;
  }
}

Eigen::MatrixXd StepJacobians::denseStateJacobian() const {
  const int n = numMasses();
  const double h = dt;
  const double h_m = dt / mass;
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4 * n, 4 * n);
  for (int i = 0; i < n; ++i) {
    if (grasped[static_cast<std::size_t>(i)]) continue;
    for (int j = std::max(0, i - 2); j <= std::min(n - 1, i + 2); ++j) {
      // v'_i = v_i + h/m F_i;  x'_i = x_i + h v'_i.
      Matrix2d dv_dx = h_m * force.dx(i, j);
      Matrix2d dv_dv = h_m * force.dv(i, j);
      if (i == j) dv_dv += Matrix2d::Identity();
      Matrix2d dx_dx = h * dv_dx;
      if (i == j) dx_dx += Matrix2d::Identity();
      jac.block<2, 2>(4 * i, 4 * j) = dx_dx;
      jac.block<2, 2>(4 * i, 4 * j + 2) = h * dv_dv;
      jac.block<2, 2>(4 * i + 2, 4 * j) = dv_dx;
      jac.block<2, 2>(4 * i + 2, 4 * j + 2) = dv_dv;
    }
  }
  for (int k = 0; k < num_grippers; ++k) {
    const Gripper& g = grippers[static_cast<std::size_t>(k)];
    const int p = g.point;
    const int q = p + 1;
    const Matrix2d blocks[2][2] = {{g.dpp, g.dpq}, {g.dqp, g.dqq}};
    const int masses[2] = {p, q};
    for (int a = 0; a < 2; ++a) {
      for (int b = 0; b < 2; ++b) {
        jac.block<2, 2>(4 * masses[a], 4 * masses[b]) = blocks[a][b];
        Matrix2d dv_dx = blocks[a][b];
        if (a == b) dv_dx -= Matrix2d::Identity();
        jac.block<2, 2>(4 * masses[a] + 2, 4 * masses[b]) = dv_dx / h;
      }
    }
  }
  return jac;
}

Eigen::MatrixXd StepJacobians::denseControlJacobian() const {
  const int n = numMasses();
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(4 * n, 3 * num_grippers);
  for (int k = 0; k < num_grippers; ++k) {
    const Gripper& g = grippers[static_cast<std::size_t>(k)];
    jac.block<2, 3>(4 * g.point, 3 * k) = g.dp_du;
    jac.block<2, 3>(4 * g.point + 2, 3 * k) = g.dp_du / dt;
    jac.block<2, 3>(4 * (g.point + 1), 3 * k) = g.dq_du;
    jac.block<2, 3>(4 * (g.point + 1) + 2, 3 * k) = g.dq_du / dt;
  }
  return jac;
}

}  // namespace dloplan
