#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <span>
#include <vector>

#include "dloplan/model/forces.hpp"
#include "dloplan/model/rod.hpp"

namespace dloplan {

// At most this many grippers hold the rod at once (bimanual).
inline constexpr int kMaxGrippers = 2;

// One gripper holding masses (point, point + 1), moved by the planar twist
// (vx, vy, ω): world-frame velocity of the pair's midpoint and angular velocity about it.
struct GripperCommand {
  int point = 0;
  Eigen::Vector3d twist = Eigen::Vector3d::Zero();
};

// Tangents of a rod state along a set of directions, one column each (in refine, the
// sensitivities ∂X/∂θ): row 2i + k of x is that of coordinate k of mass i's position, of v
// that of its velocity. Row-major, since a step's derivative blocks act on pairs of rows.
struct StateTangent {
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Rows x;
  Rows v;

  StateTangent() = default;
  StateTangent(int num_masses, int directions)
      : x(Rows::Zero(2 * num_masses, directions)), v(Rows::Zero(2 * num_masses, directions)) {}
};

// The grasped part of one step's derivatives, the same for every integrator: which masses the
// grippers moved rigidly, and the blocks of that motion. The propagations act on the first
// `cols` columns of the tangents.
struct GraspJacobians {
  struct Gripper {
    int point = 0;
    // ∂x'_a/∂x_b for a, b in {p, q = p + 1}.
    Eigen::Matrix2d dpp, dpq, dqp, dqq;
    // ∂x'_p/∂u and ∂x'_q/∂u, u = (vx, vy, ω).
    Eigen::Matrix<double, 2, 3> dp_du, dq_du;
  };

  std::vector<char> grasped;  // per mass: moved kinematically this step
  std::array<Gripper, kMaxGrippers> grippers{};
  int num_grippers = 0;
  double dt = 0.0;
  double mass = 0.0;

  GraspJacobians() = default;
  explicit GraspJacobians(int num_masses) : grasped(static_cast<std::size_t>(num_masses), 0) {}

  [[nodiscard]] std::span<const Gripper> active() const {
    return {grippers.data(), static_cast<std::size_t>(num_grippers)};
  }
  // The grasped pairs' position rows of `next`, ∂x'/∂x · tangent.x. The control part ∂x'/∂u · u̇
  // is the caller's to add (how u depends on its directions is the caller's parametrization).
  void propagateGraspedPositions(const StateTangent& tangent, StateTangent& next, int cols) const;
  // Their velocity rows, (next.x − tangent.x)/Δt, once the position rows are complete.
  void propagateGraspedVelocities(const StateTangent& tangent, StateTangent& next, int cols) const;
};

// Derivatives of one step X' = f(X, u), kept in the structure the step gives them (force
// Jacobians plus the rigid grasp blocks) so that sensitivity propagation can use the band.
// The dense forms order the state per mass as (x, y, vx, vy).
struct StepJacobians : GraspJacobians {
  ForceJacobians force;  // ∂F/∂x, ∂F/∂v at the step's start state

  StepJacobians() = default;
  explicit StepJacobians(int num_masses) : GraspJacobians(num_masses), force(num_masses) {}

  [[nodiscard]] int numMasses() const { return force.dx.blockRows(); }
  // ∂X'/∂X, 4N × 4N.
  [[nodiscard]] Eigen::MatrixXd denseStateJacobian() const;
  // ∂X'/∂u, 4N × 3G, gripper g's twist in columns 3g..3g+2.
  [[nodiscard]] Eigen::MatrixXd denseControlJacobian() const;
  // The free masses' rows of `next` = ∂X'/∂X · tangent (symplectic Euler through the band).
  void propagateFree(const StateTangent& tangent, StateTangent& next, int cols) const;
};

// Scratch for one step; one per thread. Sized once, reused without allocation.
struct StepData {
  Eigen::Matrix2Xd force;
  ForceJacobians jacobians;
  std::vector<char> grasped;

  explicit StepData(int num_masses)
      : force(2, num_masses), jacobians(num_masses), grasped(static_cast<std::size_t>(num_masses)) {}
};

// The paper's integrator: symplectic Euler on free masses (v ← v + Δt F/m, then
// x ← x + Δt v, forces from the step's start state), an exact rigid motion of grasped pairs,
// whose velocity becomes their displacement over Δt. Immutable; share it between threads.
class SymplecticEuler {
 public:
  // The full model: stretch, bending, friction (the paper's) and internal damping of bending and
  // stretch (ours; each term is idle when its coefficient is zero).
  explicit SymplecticEuler(double dt);
  SymplecticEuler(double dt, std::vector<std::shared_ptr<const ForceTerm>> terms);

  [[nodiscard]] double dt() const { return dt_; }
  // Built as the full model (the first constructor), not from terms chosen in code.
  [[nodiscard]] bool isFullModel() const { return full_model_; }
  [[nodiscard]] const std::vector<std::shared_ptr<const ForceTerm>>& terms() const { return terms_; }

  // Advances `in` by one step into `out` (which must not alias `in`). Grippers must hold
  // disjoint pairs inside the rod. With `jacobians`, also the step's derivatives.
  void step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers, RodState& out,
            StepData& data, StepJacobians* jacobians = nullptr) const;

  // Sum of all terms' forces (and Jacobians) at `state`.
  void forces(const Rod& rod, const RodState& state, Eigen::Matrix2Xd& force,
              ForceJacobians* jacobians) const;

 private:
  double dt_;
  std::vector<std::shared_ptr<const ForceTerm>> terms_;
  bool full_model_ = false;
};

// Exact rigid update of a grasped pair (p, q) by a twist over dt; keeps |x_p − x_q|.
void moveGraspedPair(const Eigen::Vector2d& xp, const Eigen::Vector2d& xq, const Eigen::Vector3d& twist,
                     double dt, Eigen::Vector2d& xp_next, Eigen::Vector2d& xq_next);

// Derivatives of moveGraspedPair for gripper `g` holding (p, q) at xp, xq.
GraspJacobians::Gripper graspJacobian(const GripperCommand& g, const Eigen::Vector2d& xp,
                                      const Eigen::Vector2d& xq, double dt);

}  // namespace dloplan
