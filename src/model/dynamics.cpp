#include "dloplan/model/dynamics.hpp"

namespace dloplan {

const char* toString(ModelKind kind) {
  return kind == ModelKind::kFull ? "full" : "abstracted";
}

StepDerivatives::StepDerivatives(int num_masses)
    : num_masses_(num_masses), jacobians_(std::in_place_type<StepJacobians>, num_masses) {}

template <class Jacobians>
Jacobians& StepDerivatives::hold() {
  if (!std::holds_alternative<Jacobians>(jacobians_)) jacobians_.emplace<Jacobians>(num_masses_);
  return std::get<Jacobians>(jacobians_);
}

const GraspJacobians& StepDerivatives::grasp() const {
  return std::visit([](const auto& jacobians) -> const GraspJacobians& { return jacobians; }, jacobians_);
}

std::span<const GraspJacobians::Gripper> StepDerivatives::grippers() const {
  return grasp().active();
}

void StepDerivatives::propagateGrasped(const StateTangent& tangent, StateTangent& next, int cols) const {
  grasp().propagateGraspedPositions(tangent, next, cols);
}

void StepDerivatives::propagateRest(const StateTangent& tangent, StateTangent& next, int cols) {
  grasp().propagateGraspedVelocities(tangent, next, cols);
  // The implicit step's free masses depend on the grasped ones' new positions (complete now).
  if (const auto* implicit = std::get_if<ImplicitStepJacobians>(&jacobians_))
    implicit->propagateFree(tangent, next, cols, rhs_);
  else
    std::get<StepJacobians>(jacobians_).propagateFree(tangent, next, cols);
}

Eigen::MatrixXd StepDerivatives::denseStateJacobian() const {
  return std::visit([](const auto& jacobians) { return jacobians.denseStateJacobian(); }, jacobians_);
}

Eigen::MatrixXd StepDerivatives::denseControlJacobian() const {
  return std::visit([](const auto& jacobians) { return jacobians.denseControlJacobian(); }, jacobians_);
}

Dynamics::Dynamics(SymplecticEuler integrator) : integrator_(std::move(integrator)) {}
Dynamics::Dynamics(ImplicitEuler integrator) : integrator_(std::move(integrator)) {}

Dynamics Dynamics::make(const ModelSettings& model, double dt) {
  if (model.kind == ModelKind::kFull) return SymplecticEuler(dt);
  return ImplicitEuler::abstracted(dt, model.damping, model.implicit);
}

double Dynamics::dt() const {
  return std::visit([](const auto& integrator) { return integrator.dt(); }, integrator_);
}

std::optional<ModelKind> Dynamics::kind() const {
  if (const auto* symplectic = std::get_if<SymplecticEuler>(&integrator_))
    return symplectic->isFullModel() ? std::optional(ModelKind::kFull) : std::nullopt;
  return std::get<ImplicitEuler>(integrator_).isAbstractedModel() ? std::optional(ModelKind::kAbstracted)
                                                                  : std::nullopt;
}

StepStatus Dynamics::step(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers,
                          RodState& out, DynamicsData& data, StepDerivatives* derivatives) const {
  if (const auto* implicit = std::get_if<ImplicitEuler>(&integrator_)) {
    return implicit->step(rod, in, grippers, out, data.implicit,
                          derivatives != nullptr ? &derivatives->hold<ImplicitStepJacobians>() : nullptr);
  }
  std::get<SymplecticEuler>(integrator_)
      .step(rod, in, grippers, out, data.symplectic,
            derivatives != nullptr ? &derivatives->hold<StepJacobians>() : nullptr);
  return out.x.allFinite() && out.v.allFinite() ? StepStatus::kOk : StepStatus::kNonFinite;
}

StepStatus Dynamics::stepDense(const Rod& rod, const RodState& in, std::span<const GripperCommand> grippers,
                               RodState& out, DynamicsData& data, Eigen::MatrixXd& state_jacobian,
                               Eigen::MatrixXd& control_jacobian) const {
  StepDerivatives derivatives(rod.numMasses());
  const StepStatus status = step(rod, in, grippers, out, data, &derivatives);
  if (status != StepStatus::kOk) return status;
  state_jacobian = derivatives.denseStateJacobian();
  control_jacobian = derivatives.denseControlJacobian();
  return status;
}

}  // namespace dloplan
