#include "dloplan/model/forces.hpp"
#include "model/vector2.hpp"

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>

namespace dloplan {

namespace {

using Eigen::Matrix2d;
using Eigen::Vector2d;

// Hessian of the polar angle of a, ∂(J a / |a|²)/∂a; symmetric.
Matrix2d angleHessian(const Vector2d& a) {
  const double inv_sq = 1.0 / a.squaredNorm();
  Matrix2d rot90;
  rot90 << 0.0, -1.0, 1.0, 0.0;
  return inv_sq * (rot90 - 2.0 * inv_sq * perp(a) * a.transpose());
}

}  // namespace

double StretchForce::energy(const Rod& rod, const Eigen::Matrix2Xd& x) const {
  const double k = rod.material().stretch_stiffness;
  double energy = 0.0;
  for (int e = 0; e < rod.numEdges(); ++e) {
    const double strain = (x.col(e + 1) - x.col(e)).norm() - rod.restLengths()(e);
    energy += 0.5 * k * strain * strain;
  }
  return energy;
}

void StretchForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                            ForceJacobians* jacobians) const {
  const double k = rod.material().stretch_stiffness;
  for (int e = 0; e < rod.numEdges(); ++e) {
    const Vector2d d = state.x.col(e + 1) - state.x.col(e);
    const double length = d.norm();
    const Vector2d u = d / length;
    const double rest = rod.restLengths()(e);
    const Vector2d f = k * (length - rest) * u;
    force.col(e) += f;
    force.col(e + 1) -= f;
    if (jacobians != nullptr) {
      // Hessian of the spring energy with respect to the edge vector.
      const Matrix2d uu = u * u.transpose();
      const Matrix2d hessian = k * uu + k * (1.0 - rest / length) * (Matrix2d::Identity() - uu);
      jacobians->dx(e, e) -= hessian;
      jacobians->dx(e + 1, e + 1) -= hessian;
      jacobians->dx(e, e + 1) += hessian;
      jacobians->dx(e + 1, e) += hessian;
    }
  }
}

double BendingForce::energy(const Rod& rod, const Eigen::Matrix2Xd& x) const {
  const double alpha = rod.material().bending_stiffness;
  double energy = 0.0;
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const double kappa = curvatureBinormal(x.col(i) - x.col(i - 1), x.col(i + 1) - x.col(i));
    const double excess = kappa - rod.restCurvature()(i - 1);
    energy += alpha * excess * excess / rod.nodeLengths()(i - 1);
  }
  return energy;
}

void BendingForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                            ForceJacobians* jacobians) const {
  const double alpha = rod.material().bending_stiffness;
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const Vector2d a = state.x.col(i) - state.x.col(i - 1);
    const Vector2d b = state.x.col(i + 1) - state.x.col(i);
    const double kappa = curvatureBinormal(a, b);
    // Everything goes through the turning angle φ: κ = 2 tan(φ/2), so dκ/dφ = 1 + κ²/4 and
    // d²κ/dφ² = (κ/2)(1 + κ²/4); ∂φ/∂a = −J a/|a|², ∂φ/∂b = J b/|b|².
    const double dkappa = 1.0 + 0.25 * kappa * kappa;
    const double d2kappa = 0.5 * kappa * dkappa;
    const double weight = alpha / rod.nodeLengths()(i - 1);
    const double excess = kappa - rod.restCurvature()(i - 1);
    const double de_dkappa = 2.0 * weight * excess;
    const double de_dphi = de_dkappa * dkappa;
    const Vector2d dphi_da = -perp(a) / a.squaredNorm();
    const Vector2d dphi_db = perp(b) / b.squaredNorm();
    // ∂φ/∂x for masses i−1, i, i+1.
    const Vector2d q[3] = {-dphi_da, dphi_da - dphi_db, dphi_db};
    for (int m = 0; m < 3; ++m) force.col(i - 1 + m) -= de_dphi * q[m];
    if (jacobians != nullptr) {
      const double d2e_dphi2 = 2.0 * weight * dkappa * dkappa + de_dkappa * d2kappa;
      for (int m = 0; m < 3; ++m) {
        for (int n = 0; n < 3; ++n) {
          jacobians->dx(i - 1 + m, i - 1 + n) -= d2e_dphi2 * q[m] * q[n].transpose();
        }
      }
      // de/dφ · ∂²φ/∂x²; ∂²φ/∂a² = −H(a), ∂²φ/∂b² = H(b), no a–b cross term.
      const Matrix2d ha = -de_dphi * angleHessian(a);
      const Matrix2d hb = de_dphi * angleHessian(b);
      jacobians->dx(i - 1, i - 1) -= ha;
      jacobians->dx(i - 1, i) += ha;
      jacobians->dx(i, i - 1) += ha;
      jacobians->dx(i, i) -= ha + hb;
      jacobians->dx(i, i + 1) += hb;
      jacobians->dx(i + 1, i) += hb;
      jacobians->dx(i + 1, i + 1) -= hb;
    }
  }
}

bool BendingForce::addProjectedEnergyHessian(const Rod& rod, const Eigen::Matrix2Xd& x,
                                             BlockBandMatrix<2>& hessian) const {
  const double alpha = rod.material().bending_stiffness;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const Vector2d a = x.col(i) - x.col(i - 1);
    const Vector2d b = x.col(i + 1) - x.col(i);
    const double kappa = curvatureBinormal(a, b);
    const double dkappa = 1.0 + 0.25 * kappa * kappa;
    const double d2kappa = 0.5 * kappa * dkappa;
    const double weight = alpha / rod.nodeLengths()(i - 1);
    const double de_dkappa = 2.0 * weight * (kappa - rod.restCurvature()(i - 1));
    const double de_dphi = de_dkappa * dkappa;
    const double d2e_dphi2 = 2.0 * weight * dkappa * dkappa + de_dkappa * d2kappa;
    Eigen::Matrix<double, 6, 1> q;
    q.segment<2>(0) = perp(a) / a.squaredNorm();
    q.segment<2>(4) = perp(b) / b.squaredNorm();
    q.segment<2>(2) = -q.segment<2>(0) - q.segment<2>(4);
    // The same Hessian as addForce's Jacobian (with the opposite sign), node by node.
    Matrix6d local = d2e_dphi2 * q * q.transpose();
    const Matrix2d ha = -de_dphi * angleHessian(a);
    const Matrix2d hb = de_dphi * angleHessian(b);
    local.block<2, 2>(0, 0) += ha;
    local.block<2, 2>(0, 2) -= ha;
    local.block<2, 2>(2, 0) -= ha;
    local.block<2, 2>(2, 2) += ha + hb;
    local.block<2, 2>(2, 4) -= hb;
    local.block<2, 2>(4, 2) -= hb;
    local.block<2, 2>(4, 4) += hb;
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(0.5 * (local + local.transpose()));
    const Matrix6d projected = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal() *
                               eigen.eigenvectors().transpose();
    for (int m = 0; m < 3; ++m) {
      for (int n = 0; n < 3; ++n) hessian(i - 1 + m, i - 1 + n) += projected.block<2, 2>(2 * m, 2 * n);
    }
  }
  return true;
}

void FrictionForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                             ForceJacobians* jacobians) const {
  const double mu = rod.material().friction;
  const double d2 = rod.material().friction_smoothing * rod.material().friction_smoothing;
  for (int i = 0; i < rod.numMasses(); ++i) {
    const Vector2d v = state.v.col(i);
    const double s2 = v.squaredNorm() + d2;
    const double inv_s = 1.0 / std::sqrt(s2);
    force.col(i) -= mu * inv_s * v;
    if (jacobians != nullptr) {
      jacobians->dv(i, i) -= mu * inv_s * (Matrix2d::Identity() - v * v.transpose() / s2);
    }
  }
}

namespace {

// ∂φ/∂x of the turning angle at node i for masses i − 1, i, i + 1 (a = x_i − x_{i−1},
// b = x_{i+1} − x_i): ∂φ/∂a = −J a/|a|², ∂φ/∂b = J b/|b|².
std::array<Vector2d, 3> turningAngleGradient(const Vector2d& a, const Vector2d& b) {
  const Vector2d dphi_da = -perp(a) / a.squaredNorm();
  const Vector2d dphi_db = perp(b) / b.squaredNorm();
  return {-dphi_da, dphi_da - dphi_db, dphi_db};
}

}  // namespace

void BendingDampingForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                                   ForceJacobians* jacobians) const {
  const double beta = rod.material().bending_damping;
  if (beta == 0.0) return;
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const Vector2d a = state.x.col(i) - state.x.col(i - 1);
    const Vector2d b = state.x.col(i + 1) - state.x.col(i);
    const std::array<Vector2d, 3> q = turningAngleGradient(a, b);
    double rate = 0.0;  // φ̇ = ∇φ · v
    for (int m = 0; m < 3; ++m) rate += q[static_cast<std::size_t>(m)].dot(state.v.col(i - 1 + m));
    const double weight = 2.0 * beta / rod.nodeLengths()(i - 1);
    for (int m = 0; m < 3; ++m) force.col(i - 1 + m) -= weight * rate * q[static_cast<std::size_t>(m)];
    if (jacobians == nullptr) continue;
    // ∂²φ/∂x_m∂x_n = ca_m ca_n Φ_aa + cb_m cb_n Φ_bb with Φ_aa = −H(a), Φ_bb = H(b) (no a–b
    // cross term), a and b entering mass m with the coefficients ca = (−1, 1, 0), cb = (0, −1, 1).
    const Matrix2d phi_aa = -angleHessian(a);
    const Matrix2d phi_bb = angleHessian(b);
    constexpr double ca[3] = {-1.0, 1.0, 0.0};
    constexpr double cb[3] = {0.0, -1.0, 1.0};
    const auto hessian = [&](int m, int n) -> Matrix2d {
      return ca[m] * ca[n] * phi_aa + cb[m] * cb[n] * phi_bb;
    };
    // ∂φ̇/∂x_n = Σ_k ∂²φ/∂x_n∂x_k v_k.
    std::array<Vector2d, 3> drate_dx;
    for (int n = 0; n < 3; ++n) {
      drate_dx[static_cast<std::size_t>(n)] = Vector2d::Zero();
      for (int k = 0; k < 3; ++k)
        drate_dx[static_cast<std::size_t>(n)] += hessian(n, k) * state.v.col(i - 1 + k);
    }
    for (int m = 0; m < 3; ++m) {
      const Vector2d& qm = q[static_cast<std::size_t>(m)];
      for (int n = 0; n < 3; ++n) {
        const Vector2d& qn = q[static_cast<std::size_t>(n)];
        jacobians->dv(i - 1 + m, i - 1 + n) -= weight * qm * qn.transpose();
        jacobians->dx(i - 1 + m, i - 1 + n) -=
            weight * (qm * drate_dx[static_cast<std::size_t>(n)].transpose() + rate * hessian(m, n));
      }
    }
  }
}

void StretchDampingForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                                   ForceJacobians* jacobians) const {
  const double c = rod.material().stretch_damping;
  if (c == 0.0) return;
  for (int e = 0; e < rod.numEdges(); ++e) {
    const Vector2d d = state.x.col(e + 1) - state.x.col(e);
    const double length = d.norm();
    const Vector2d u = d / length;
    const Vector2d w = state.v.col(e + 1) - state.v.col(e);
    const double rate = u.dot(w);  // d|e|/dt
    const Vector2d f = c * rate * u;
    force.col(e) += f;
    force.col(e + 1) -= f;
    if (jacobians == nullptr) continue;
    // ∂f/∂w = c u uᵀ; ∂f/∂d = (c/|d|) (u wᵀ + rate I) P with P = I − u uᵀ.
    const Matrix2d projector = Matrix2d::Identity() - u * u.transpose();
    const Matrix2d df_dd = (c / length) * (u * w.transpose() + rate * Matrix2d::Identity()) * projector;
    const Matrix2d df_dw = c * u * u.transpose();
    jacobians->dx(e, e) -= df_dd;
    jacobians->dx(e, e + 1) += df_dd;
    jacobians->dx(e + 1, e) += df_dd;
    jacobians->dx(e + 1, e + 1) -= df_dd;
    jacobians->dv(e, e) -= df_dw;
    jacobians->dv(e, e + 1) += df_dw;
    jacobians->dv(e + 1, e) += df_dw;
    jacobians->dv(e + 1, e + 1) -= df_dw;
  }
}

}  // namespace dloplan
