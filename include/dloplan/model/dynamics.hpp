#pragma once

#include <Eigen/Core>
#include <optional>
#include <span>
#include <string>
#include <variant>

#include "dloplan/model/implicit_euler.hpp"
#include "dloplan/model/step.hpp"

namespace dloplan {

// Which rod model a task plans with (docs/abstracted.md).
enum class ModelKind {
  kFull,        // the paper's: Hookean springs, bending, smooth Coulomb friction; symplectic Euler
  kAbstracted,  // prior work [16]: tension-only springs, bending, viscous damping; implicit Euler
};
const char* toString(ModelKind kind);

// The model part of a task: which model, and the abstracted model's own parameters.
struct ModelSettings {
  ModelKind kind = ModelKind::kFull;
  double damping = 5.0;  // c, N·s/m per mass; abstracted only (the task's default is μ/d)
  ImplicitEulerOptions implicit;
};

// Scratch for either integrator; one per thread.
struct DynamicsData {
  StepData symplectic;
  ImplicitStepData implicit;
  explicit DynamicsData(int num_masses) : symplectic(num_masses), implicit(num_masses) {}
};

// Derivatives of one step X' = f(X, u) of whichever integrator took it (Dynamics::step fills
// them), as the tangent propagation T' = ∂f/∂X T + ∂f/∂u U that the sensitivity pass needs.
// The control part U = du/d(directions) is the caller's parametrization, so the propagation
// comes in two halves around it:
//   derivatives.propagateGrasped(t, next, cols);  // grasped pairs' position rows, state part
//   for each of grippers(): next.x's rows of its pair += dp_du, dq_du · U
//   derivatives.propagateRest(t, next, cols);     // grasped velocities, then every free mass
// Both act on the first `cols` columns. Scratch, one per thread; sized once.
class StepDerivatives {
 public:
  explicit StepDerivatives(int num_masses);

  // The grasp blocks of the step, one per gripper in command order.
  [[nodiscard]] std::span<const GraspJacobians::Gripper> grippers() const;
  void propagateGrasped(const StateTangent& tangent, StateTangent& next, int cols) const;
  void propagateRest(const StateTangent& tangent, StateTangent& next, int cols);
  // ∂X'/∂X (4N × 4N) and ∂X'/∂u (4N × 3G), state packed per mass as (x, y, vx, vy).
  [[nodiscard]] Eigen::MatrixXd denseStateJacobian() const;
  [[nodiscard]] Eigen::MatrixXd denseControlJacobian() const;

 private:
  friend class Dynamics;
  template <class Jacobians>
  Jacobians& hold();  // the integrator's own form, made current
  [[nodiscard]] const GraspJacobians& grasp() const;

  int num_masses_;
  std::variant<StepJacobians, ImplicitStepJacobians> jacobians_;
  StateTangent::Rows rhs_;  // scratch of the implicit step's solve
};

// The integrator a problem or a rollout uses: symplectic Euler on the full model or implicit
// Euler on the abstracted one. Immutable, cheap to copy; share it between threads. Implicitly
// constructible from either integrator. Callers step it and propagate its derivatives without
// asking which one it holds.
class Dynamics {
 public:
  Dynamics(SymplecticEuler integrator);  // NOLINT(google-explicit-constructor)
  Dynamics(ImplicitEuler integrator);    // NOLINT(google-explicit-constructor)
  static Dynamics make(const ModelSettings& model, double dt);

  [[nodiscard]] double dt() const;
  // The task model it integrates; none when built from force terms chosen in code.
  [[nodiscard]] std::optional<ModelKind> kind() const;

  // One step; anything but kOk (a non-finite state included) means the rollout diverged. With
  // `derivatives`, also the step's derivatives (in one call: they share the forces).
  StepStatus step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers, RodState& out,
                  DynamicsData& data, StepDerivatives* derivatives = nullptr) const;
  // One step with its dense Jacobians ∂X'/∂X (4N × 4N) and ∂X'/∂u (4N × 3G), for tests and the
  // adjoint check; unchanged unless kOk.
  StepStatus stepDense(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers,
                       RodState& out, DynamicsData& data, Eigen::MatrixXd& state_jacobian,
                       Eigen::MatrixXd& control_jacobian) const;

 private:
  std::variant<SymplecticEuler, ImplicitEuler> integrator_;
};

}  // namespace dloplan
