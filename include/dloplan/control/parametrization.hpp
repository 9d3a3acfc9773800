#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

namespace dloplan {

// The controls the solvers move: θ = B φ. MPPI draws its noise over φ, Gauss–Newton solves for
// φ (gradient Bᵀ g, Hessian Bᵀ H B) and the memory estimate counts φ, all through this one
// object, so none of them asks which kind it is.
//
// Free controls: B is the identity and φ is θ; every call returns its argument. From rest
// (docs/limits.md): every cubic block [piece][a0..a3] starts at the previous piece's end (0 for
// the first), and the block's last piece ends at 0; φ holds each piece's a1..a3 but the last
// piece's a3, 3H − 1 numbers per block of H pieces.
class ControlParametrization {
 public:
  ControlParametrization() = default;  // no controls
  // B the identity on `parameters` coefficients.
  static ControlParametrization free(int parameters);
  // From rest over `blocks` cubic blocks of `pieces` pieces each, one after another in θ.
  static ControlParametrization fromRest(int blocks, int pieces);
  // φ's size per block of `pieces` pieces from rest.
  static constexpr int freePerBlock(int pieces) { return 3 * pieces - 1; }

  [[nodiscard]] bool isIdentity() const { return !from_rest_; }
  [[nodiscard]] int parameterCount() const { return parameters_; }  // θ's size
  [[nodiscard]] int freeParameterCount() const {                    // φ's size
    return isIdentity() ? parameters_ : static_cast<int>(free_index_.size());
  }
  // B (parameterCount() × freeParameterCount()); empty when it is the identity.
  [[nodiscard]] const Eigen::SparseMatrix<double>& basis() const { return basis_; }

  // θ = B φ.
  [[nodiscard]] Eigen::VectorXd controls(const Eigen::VectorXd& phi) const;
  // θ = B φ for every column of `phi`: `phi` itself for the identity (no copy), else written to
  // `scratch` and returned there.
  const Eigen::MatrixXd& controls(const Eigen::MatrixXd& phi, Eigen::MatrixXd& scratch) const;
  // A gradient over θ as one over φ (Bᵀ g), and a Gauss–Newton Hessian (Bᵀ H B).
  [[nodiscard]] Eigen::VectorXd gradient(Eigen::VectorXd theta_gradient) const;
  [[nodiscard]] Eigen::MatrixXd hessian(Eigen::MatrixXd theta_hessian) const;
  // φ of a θ of the subspace (its free coefficients).
  [[nodiscard]] Eigen::VectorXd coordinates(const Eigen::VectorXd& theta) const;
  // θ moved into the subspace: a θ in it to float precision keeps its free coefficients, any
  // other becomes the subspace's twist nearest to its own in L2 over every piece.
  [[nodiscard]] Eigen::VectorXd project(const Eigen::VectorXd& theta) const;

 private:
  int parameters_ = 0;
  bool from_rest_ = false;
  std::vector<int> free_index_;  // from rest: θ index of φ_i
  Eigen::SparseMatrix<double> basis_;
};

}  // namespace dloplan
