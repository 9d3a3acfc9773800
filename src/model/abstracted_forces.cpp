#include "dloplan/model/abstracted_forces.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "dloplan/common/error.hpp"
#include "model/vector2.hpp"

namespace dloplan {

double TensionOnlyStretchForce::energy(const Rod& rod, const Eigen::Matrix2Xd& x) const {
  const double k = rod.material().stretch_stiffness;
  double energy = 0.0;
  for (int e = 0; e < rod.numEdges(); ++e) {
    const double extension = (x.col(e + 1) - x.col(e)).norm() - rod.restLengths()(e);
    if (extension > 0.0) energy += 0.5 * k * extension * extension;
  }
  return energy;
}

void TensionOnlyStretchForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                                       ForceJacobians* jacobians) const {
  const double k = rod.material().stretch_stiffness;
  for (int e = 0; e < rod.numEdges(); ++e) {
    const Eigen::Vector2d d = state.x.col(e + 1) - state.x.col(e);
    const double length = d.norm();
    const double rest = rod.restLengths()(e);
    if (!(length > rest)) continue;
    const Eigen::Vector2d u = d / length;
    const Eigen::Vector2d f = k * (length - rest) * u;
    force.col(e) += f;
    force.col(e + 1) -= f;
    if (jacobians != nullptr) {
      const Eigen::Matrix2d uu = u * u.transpose();
      const Eigen::Matrix2d hessian = k * uu + k * (1.0 - rest / length) * (Eigen::Matrix2d::Identity() - uu);
      jacobians->dx(e, e) -= hessian;
      jacobians->dx(e + 1, e + 1) -= hessian;
      jacobians->dx(e, e + 1) += hessian;
      jacobians->dx(e + 1, e) += hessian;
    }
  }
}

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Energy, gradient and Hessian of node i (masses i−1, i, i+1) of AbstractedBendingForce.
struct NodeBending {
  double energy = 0.0;
  Vector6d gradient;
  Matrix6d hessian;
};

NodeBending nodeBending(const Rod& rod, const Eigen::Matrix2Xd& x, int i, bool derivatives) {
  const Eigen::Vector2d a = x.col(i) - x.col(i - 1);
  const Eigen::Vector2d b = x.col(i + 1) - x.col(i);
  const double weight = rod.material().bending_stiffness / rod.nodeLengths()(i - 1);
  const double rest = rod.restLengths()(i - 1) * rod.restLengths()(i);
  const double cross = a.x() * b.y() - a.y() * b.x();
  const double denominator = rest + a.dot(b);
  const double kappa = 2.0 * cross / denominator;
  const double excess = kappa - rod.restCurvature()(i - 1);
  NodeBending out;
  out.energy = weight * excess * excess;
  if (!derivatives) return out;
  // In z = (a, b): ∇c = (−J b, J a), ∇d = (b, a) for c = a × b, d = a · b; both bilinear.
  Eigen::Vector4d gc;
  gc.head<2>() = -perp(b);
  gc.tail<2>() = perp(a);
  Eigen::Vector4d gd;
  gd.head<2>() = b;
  gd.tail<2>() = a;
  Eigen::Matrix4d hc = Eigen::Matrix4d::Zero();
  hc(0, 3) = hc(3, 0) = 1.0;
  hc(1, 2) = hc(2, 1) = -1.0;
  Eigen::Matrix4d hd = Eigen::Matrix4d::Zero();
  hd.block<2, 2>(0, 2) = hd.block<2, 2>(2, 0) = Eigen::Matrix2d::Identity();
  const double inv = 1.0 / denominator;
  const Eigen::Vector4d dkappa = 2.0 * inv * gc - 2.0 * cross * inv * inv * gd;
  const Eigen::Matrix4d d2kappa =
      2.0 * inv * hc - 2.0 * inv * inv * (gc * gd.transpose() + gd * gc.transpose()) +
      4.0 * cross * inv * inv * inv * gd * gd.transpose() - 2.0 * cross * inv * inv * hd;
  const Eigen::Vector4d gz = 2.0 * weight * excess * dkappa;
  const Eigen::Matrix4d hz = 2.0 * weight * (dkappa * dkappa.transpose() + excess * d2kappa);
  // a = x_i − x_{i−1}, b = x_{i+1} − x_i.
  Eigen::Matrix<double, 4, 6> map = Eigen::Matrix<double, 4, 6>::Zero();
  map.block<2, 2>(0, 0) = -Eigen::Matrix2d::Identity();
  map.block<2, 2>(0, 2) = Eigen::Matrix2d::Identity();
  map.block<2, 2>(2, 2) = -Eigen::Matrix2d::Identity();
  map.block<2, 2>(2, 4) = Eigen::Matrix2d::Identity();
  out.gradient = map.transpose() * gz;
  out.hessian = map.transpose() * hz * map;
  return out;
}

}  // namespace

double AbstractedBendingForce::energy(const Rod& rod, const Eigen::Matrix2Xd& x) const {
  double energy = 0.0;
  for (int i = 1; i + 1 < rod.numMasses(); ++i) energy += nodeBending(rod, x, i, false).energy;
  return energy;
}

void AbstractedBendingForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                                      ForceJacobians* jacobians) const {
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const NodeBending node = nodeBending(rod, state.x, i, true);
    for (int m = 0; m < 3; ++m) force.col(i - 1 + m) -= node.gradient.segment<2>(2 * m);
    if (jacobians == nullptr) continue;
    for (int m = 0; m < 3; ++m) {
      for (int n = 0; n < 3; ++n)
        jacobians->dx(i - 1 + m, i - 1 + n) -= node.hessian.block<2, 2>(2 * m, 2 * n);
    }
  }
}

bool AbstractedBendingForce::addProjectedEnergyHessian(const Rod& rod, const Eigen::Matrix2Xd& x,
                                                       BlockBandMatrix<2>& hessian) const {
  for (int i = 1; i + 1 < rod.numMasses(); ++i) {
    const NodeBending node = nodeBending(rod, x, i, true);
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(node.hessian);
    const Matrix6d projected = eigen.eigenvectors() * eigen.eigenvalues().cwiseMax(0.0).asDiagonal() *
                               eigen.eigenvectors().transpose();
    for (int m = 0; m < 3; ++m) {
      for (int n = 0; n < 3; ++n) hessian(i - 1 + m, i - 1 + n) += projected.block<2, 2>(2 * m, 2 * n);
    }
  }
  return true;
}

ViscousDampingForce::ViscousDampingForce(double damping) : damping_(damping) {
  DLOPLAN_ASSERT(damping >= 0.0 && std::isfinite(damping), "damping must be finite and >= 0");
}

void ViscousDampingForce::addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                                   ForceJacobians* jacobians) const {
  force -= damping_ * state.v;
  if (jacobians == nullptr) return;
  for (int i = 0; i < rod.numMasses(); ++i) jacobians->dv(i, i) -= damping_ * Eigen::Matrix2d::Identity();
}

}  // namespace dloplan
