#include "dloplan/control/parametrization.hpp"

#include <Eigen/SparseCholesky>

#include "dloplan/common/error.hpp"

namespace dloplan {

namespace {
constexpr int kCoefficients = 4;  // a0..a3 of one cubic piece
}  // namespace

ControlParametrization ControlParametrization::free(int parameters) {
  DLOPLAN_ASSERT(parameters >= 0, "a negative number of controls");
  ControlParametrization p;
  p.parameters_ = parameters;
  return p;
}

ControlParametrization ControlParametrization::fromRest(int blocks, int pieces) {
  DLOPLAN_ASSERT(blocks >= 0 && pieces >= 1, "from rest needs whole blocks of at least one piece");
  ControlParametrization p;
  p.from_rest_ = true;
  p.parameters_ = blocks * kCoefficients * pieces;
  // Each free coefficient counts once where it is, once in the a0 of every later piece (the
  // twist at a piece's end is the sum of its coefficients), and −1 in the last piece's a3 (the
  // block's end is the sum of all its free coefficients, and must be 0).
  std::vector<Eigen::Triplet<double>> entries;
  for (int b = 0; b < blocks; ++b) {
    const int base = b * kCoefficients * pieces;
    const int last_a3 = base + kCoefficients * (pieces - 1) + 3;
    for (int j = 0; j < pieces; ++j) {
      for (int k = 1; k < kCoefficients; ++k) {
        const int index = base + kCoefficients * j + k;
        if (index == last_a3) continue;
        const int column = static_cast<int>(p.free_index_.size());
        p.free_index_.push_back(index);
        entries.emplace_back(index, column, 1.0);
        for (int later = j + 1; later < pieces; ++later)
          entries.emplace_back(base + kCoefficients * later, column, 1.0);
        entries.emplace_back(last_a3, column, -1.0);
      }
    }
  }
  DLOPLAN_ASSERT(static_cast<int>(p.free_index_.size()) == blocks * freePerBlock(pieces), "φ's size");
  p.basis_.resize(p.parameters_, static_cast<Eigen::Index>(p.free_index_.size()));
  p.basis_.setFromTriplets(entries.begin(), entries.end());
  return p;
}

Eigen::VectorXd ControlParametrization::controls(const Eigen::VectorXd& phi) const {
  DLOPLAN_ASSERT(phi.size() == freeParameterCount(), "φ does not fit the parametrization");
  if (isIdentity()) return phi;
  return basis_ * phi;
}

const Eigen::MatrixXd& ControlParametrization::controls(const Eigen::MatrixXd& phi,
                                                        Eigen::MatrixXd& scratch) const {
  DLOPLAN_ASSERT(phi.rows() == freeParameterCount(), "φ does not fit the parametrization");
  if (isIdentity()) return phi;
  scratch = basis_ * phi;
  return scratch;
}

Eigen::VectorXd ControlParametrization::gradient(Eigen::VectorXd theta_gradient) const {
  DLOPLAN_ASSERT(theta_gradient.size() == parameters_, "a gradient that does not fit θ");
  if (isIdentity()) return theta_gradient;
  return basis_.transpose() * theta_gradient;
}

Eigen::MatrixXd ControlParametrization::hessian(Eigen::MatrixXd theta_hessian) const {
  DLOPLAN_ASSERT(theta_hessian.rows() == parameters_ && theta_hessian.cols() == parameters_,
                 "a Hessian that does not fit θ");
  if (isIdentity()) return theta_hessian;
  const Eigen::MatrixXd hb = theta_hessian * basis_;
  return basis_.transpose() * hb;
}

Eigen::VectorXd ControlParametrization::coordinates(const Eigen::VectorXd& theta) const {
  DLOPLAN_ASSERT(theta.size() == parameters_, "θ does not fit the parametrization");
  if (isIdentity()) return theta;
  Eigen::VectorXd phi(freeParameterCount());
  for (Eigen::Index i = 0; i < phi.size(); ++i) phi(i) = theta(free_index_[static_cast<std::size_t>(i)]);
  return phi;
}

Eigen::VectorXd ControlParametrization::project(const Eigen::VectorXd& theta) const {
  DLOPLAN_ASSERT(theta.size() == parameters_, "θ does not fit the parametrization");
  if (isIdentity()) return theta;
  // In the subspace to float precision (MPPI's best sample): its free coefficients define it.
  Eigen::VectorXd kept = basis_ * coordinates(theta);
  if ((kept - theta).norm() <= 1e-6 * theta.norm()) return kept;
  // Otherwise (a warm start with jumps) the twist nearest in L2 over every piece, so that a
  // motion is not lost with its a0: φ = (Bᵀ G B)⁻¹ Bᵀ G θ, G the Gram matrix of 1, s, s², s³
  // on [0, 1], one block per piece.
  std::vector<Eigen::Triplet<double>> gram;
  gram.reserve(static_cast<std::size_t>(parameters_) * kCoefficients);
  for (int piece = 0; piece < parameters_ / kCoefficients; ++piece) {
    for (int i = 0; i < kCoefficients; ++i) {
      for (int j = 0; j < kCoefficients; ++j)
        gram.emplace_back(piece * kCoefficients + i, piece * kCoefficients + j, 1.0 / (i + j + 1));
    }
  }
  Eigen::SparseMatrix<double> g(parameters_, parameters_);
  g.setFromTriplets(gram.begin(), gram.end());
  const Eigen::SparseMatrix<double> normal = basis_.transpose() * g * basis_;
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normal);
  DLOPLAN_ASSERT(solver.info() == Eigen::Success, "the subspace's normal equations are singular");
  const Eigen::VectorXd rhs = basis_.transpose() * (g * theta);
  return basis_ * solver.solve(rhs);
}

}  // namespace dloplan
