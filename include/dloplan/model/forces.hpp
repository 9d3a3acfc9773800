#pragma once

#include <Eigen/Core>

#include "dloplan/common/block_band.hpp"
#include "dloplan/model/rod.hpp"

namespace dloplan {

// ∂f/∂x and ∂f/∂v of the stacked forces, 2×2 blocks per pair of masses.
struct ForceJacobians {
  BlockBandMatrix<2> dx;
  BlockBandMatrix<2> dv;

  ForceJacobians() = default;
  explicit ForceJacobians(int num_masses) : dx(num_masses), dv(num_masses) {}
  void setZero() {
    dx.setZero();
    dv.setZero();
  }
};

// One force term of the rod model. Each term is stateless: everything it needs is in the
// Rod (immutable) and the state. `addForce` accumulates into `force` (2×N) and, if
// `jacobians` is non-null, into its blocks; nothing is allocated.
class ForceTerm {
 public:
  virtual ~ForceTerm() = default;
  [[nodiscard]] virtual const char* name() const = 0;
  // Potential energy whose negative gradient is this force; 0 for dissipative terms.
  [[nodiscard]] virtual double energy(const Rod& rod, const Eigen::Matrix2Xd& x) const = 0;
  [[nodiscard]] virtual bool isConservative() const = 0;
  virtual void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                        ForceJacobians* jacobians) const = 0;
  // Adds to `hessian` the energy's Hessian with each element's part projected onto the positive
  // semidefinite matrices (projected Newton, for the implicit integrator's search directions);
  // returns false, adding nothing, for terms whose Hessian needs no projection.
  virtual bool addProjectedEnergyHessian(const Rod& /*rod*/, const Eigen::Matrix2Xd& /*x*/,
                                         BlockBandMatrix<2>& /*hessian*/) const {
    return false;
  }
};

// Hookean springs along the edges: E = Σ_e ½ k (|e| − l_e)².
class StretchForce final : public ForceTerm {
 public:
  [[nodiscard]] const char* name() const override { return "stretch"; }
  [[nodiscard]] double energy(const Rod& rod, const Eigen::Matrix2Xd& x) const override;
  [[nodiscard]] bool isConservative() const override { return true; }
  void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                ForceJacobians* jacobians) const override;
};

// Discrete-elastic-rod bending (Bergou et al. 2008) in the plane:
// E = Σ_i α (κ_i − κ̄_i)² / l̄_i, κ_i = curvatureBinormal(e_{i−1}, e_i).
class BendingForce final : public ForceTerm {
 public:
  [[nodiscard]] const char* name() const override { return "bending"; }
  [[nodiscard]] double energy(const Rod& rod, const Eigen::Matrix2Xd& x) const override;
  [[nodiscard]] bool isConservative() const override { return true; }
  void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                ForceJacobians* jacobians) const override;
  bool addProjectedEnergyHessian(const Rod& rod, const Eigen::Matrix2Xd& x,
                                 BlockBandMatrix<2>& hessian) const override;
};

// Smooth Coulomb friction on every mass: f = −μ v / sqrt(|v|² + d²). The integrator drops
// it on grasped masses, which move kinematically.
class FrictionForce final : public ForceTerm {
 public:
  [[nodiscard]] const char* name() const override { return "friction"; }
  [[nodiscard]] double energy(const Rod& /*rod*/, const Eigen::Matrix2Xd& /*x*/) const override {
    return 0.0;
  }
  [[nodiscard]] bool isConservative() const override { return false; }
  void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                ForceJacobians* jacobians) const override;
};

// Internal damping of bending (a viscous rod, Rayleigh dissipation D = Σ_i β φ̇_i² / l̄_i, the
// rate analogue of the bending energy): f = −(2β / l̄_i) φ̇_i ∇φ_i per interior node. It damps
// the rope's own bending motion and nothing else: a rigid motion has φ̇ = 0 (docs/model.md).
class BendingDampingForce final : public ForceTerm {
 public:
  [[nodiscard]] const char* name() const override { return "bending damping"; }
  [[nodiscard]] double energy(const Rod& /*rod*/, const Eigen::Matrix2Xd& /*x*/) const override {
    return 0.0;
  }
  [[nodiscard]] bool isConservative() const override { return false; }
  void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                ForceJacobians* jacobians) const override;
};

// Internal damping of stretch (a dashpot beside each spring, D = Σ_e ½ c (d|e|/dt)²):
// f = c ((v_{e+1} − v_e) · û) û on mass e and its opposite on mass e + 1.
class StretchDampingForce final : public ForceTerm {
 public:
  [[nodiscard]] const char* name() const override { return "stretch damping"; }
  [[nodiscard]] double energy(const Rod& /*rod*/, const Eigen::Matrix2Xd& /*x*/) const override {
    return 0.0;
  }
  [[nodiscard]] bool isConservative() const override { return false; }
  void addForce(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
                ForceJacobians* jacobians) const override;
};

}  // namespace dloplan
