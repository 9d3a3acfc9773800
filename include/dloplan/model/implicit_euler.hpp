#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dloplan/common/band_cholesky.hpp"
#include "dloplan/common/range.hpp"
#include "dloplan/model/forces.hpp"
#include "dloplan/model/rod.hpp"
#include "dloplan/model/step.hpp"

namespace dloplan {

// How an integration step ended. Anything but kOk means the step has no valid result: the
// rollout counts as diverged (infinite cost).
enum class StepStatus {
  kOk,
  kNonFinite,         // a position, velocity or the potential became non-finite
  kMaxIterations,     // Newton did not reach the tolerance
  kLineSearchFailed,  // no step along the Newton direction lowered the potential
  kNotMinimum,        // converged to a point where the potential's Hessian is not positive definite
};
const char* toString(StepStatus status);

struct ImplicitEulerOptions {
  // Newton stops when max |∇Φ| <= tolerance · (m/Δt² + c/Δt) · l̄ (l̄ the mean rest length):
  // the position error that the inertia term alone would give, relative to an edge.
  double tolerance = 1e-9;
  int max_iterations = 50;
  int max_line_search = 40;  // halvings of the step

  // The range isValid checks (and the task file's abstracted.newton_max_iterations); the
  // tolerance is positive, max_line_search at least 1.
  static constexpr Range<int> kMaxIterationsRange{1, 10000};

  bool isValid(std::string* error) const;
};

// Derivatives of one implicit step through the implicit function theorem (docs/abstracted.md):
// the free masses' new positions y solve ∇Φ(y; X, u) = 0, so dy = −A⁻¹ (∂∇Φ/∂X dX + ∂∇Φ/∂u du)
// with A = ∇²Φ the potential's Hessian over the free coordinates at the solution.
struct ImplicitStepJacobians : GraspJacobians {
  ForceJacobians force;         // ∂F/∂x at the new positions (∂F/∂v unused)
  BandCholesky hessian_factor;  // of A, free coordinates in mass order
  std::vector<int> free_index;  // per mass: its index among the free masses, −1 if grasped
  int free_masses = 0;
  double damping = 0.0;

  ImplicitStepJacobians() = default;
  explicit ImplicitStepJacobians(int num_masses);
  [[nodiscard]] int numMasses() const { return force.dx.blockRows(); }
  // ∂X'/∂X (4N × 4N) and ∂X'/∂u (4N × 3G) in the dense order of StepJacobians.
  [[nodiscard]] Eigen::MatrixXd denseStateJacobian() const;
  [[nodiscard]] Eigen::MatrixXd denseControlJacobian() const;
  // The free masses' rows of `next` from `tangent` and the grasped position rows of `next`
  // (complete, control part included), by the implicit function theorem; `rhs` is scratch.
  void propagateFree(const StateTangent& tangent, StateTangent& next, int cols,
                     StateTangent::Rows& rhs) const;
};

// Scratch for one implicit step; one per thread. Sized once.
struct ImplicitStepData {
  RodState iterate;        // Newton iterate x' (all masses; velocities unused)
  Eigen::Matrix2Xd trial;  // line-search point
  Eigen::Matrix2Xd force;
  ForceJacobians jacobians;        // exact, of all terms
  ForceJacobians projected_exact;  // the exact part of the terms that have a projected Hessian
  BlockBandMatrix<2> projected;    // their projected Hessians (ForceTerm)
  Eigen::Matrix2Xd scratch_force;
  std::vector<char> grasped;
  std::vector<int> free_index;
  Eigen::MatrixXd band;  // lower band of A
  BandCholesky factor;
  Eigen::VectorXd gradient;
  Eigen::MatrixXd direction;  // one column
  // Of the last step: Newton iterations, final max |∇Φ| and the tolerance it was held to.
  int iterations = 0;
  double residual = 0.0;
  double residual_tolerance = 0.0;

  explicit ImplicitStepData(int num_masses);
};

// Optimization-based implicit Euler (the prior work's integrator): the free masses' new
// positions minimize the incremental potential
//   Φ(x') = Σ_free [ m/(2Δt²) |x' − x − Δt v|² + c/(2Δt) |x' − x|² ] + E(x'),
// E the conservative terms' energy and c a viscous damping, by Newton's method with a
// backtracking line search on the banded Hessian; grasped pairs move rigidly as in
// SymplecticEuler, and every velocity becomes (x' − x)/Δt. Immutable; share between threads.
class ImplicitEuler {
 public:
  // `terms` must all be conservative; damping c >= 0 in N·s/m per mass.
  ImplicitEuler(double dt, std::vector<std::shared_ptr<const ForceTerm>> terms, double damping,
                ImplicitEulerOptions options = {});
  // The prior work's abstracted model: tension-only springs, bending, viscous damping.
  static ImplicitEuler abstracted(double dt, double damping, ImplicitEulerOptions options = {});

  [[nodiscard]] double dt() const { return dt_; }
  [[nodiscard]] double damping() const { return damping_; }
  // Built by abstracted(), not from terms chosen in code.
  [[nodiscard]] bool isAbstractedModel() const { return abstracted_model_; }
  [[nodiscard]] const ImplicitEulerOptions& options() const { return options_; }
  [[nodiscard]] const std::vector<std::shared_ptr<const ForceTerm>>& terms() const { return terms_; }

  // Advances `in` into `out` (not aliasing). On anything but kOk, `out` is unspecified.
  StepStatus step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers, RodState& out,
                  ImplicitStepData& data, ImplicitStepJacobians* jacobians = nullptr) const;

  // Φ(x_next) for the step from `in` with the masses `grasped` fixed (for tests).
  [[nodiscard]] double incrementalPotential(const Rod& rod, const RodState& in,
                                            const Eigen::Matrix2Xd& x_next,
                                            const std::vector<char>& grasped) const;
  // Energy of the conservative terms.
  [[nodiscard]] double potentialEnergy(const Rod& rod, const Eigen::Matrix2Xd& x) const;

 private:
  double dt_;
  std::vector<std::shared_ptr<const ForceTerm>> terms_;
  double damping_;
  ImplicitEulerOptions options_;
  bool abstracted_model_ = false;
};

}  // namespace dloplan
