#include "dloplan/problem/ensemble.hpp"

#include <cmath>
#include <utility>

#include "dloplan/common/error.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/model/polyline.hpp"

namespace dloplan {

namespace {
// Sub-streams of one system's draws: its edge angles, and its material factors.
constexpr std::uint32_t kShapeStream = 0;
constexpr std::uint32_t kMaterialStream = 1;
}  // namespace

const char* toString(Placement placement) {
  switch (placement) {
    case Placement::kRigidFit:
      return "rigid_fit";
    case Placement::kFromStart:
      return "from_start";
  }
  return "?";
}

Eigen::Matrix2Xd nominalShape(const Eigen::Matrix2Xd& initial, double rest_length) {
  const Eigen::VectorXd lengths = Eigen::VectorXd::Constant(initial.cols() - 1, rest_length);
  return polylineFromAngles(initial.col(0), edgeAngles(initial), lengths);
}

RodSystem restingSystem(const RodMaterial& material, const Eigen::Matrix2Xd& shape) {
  RodSystem system{Rod::restingIn(material, shape), RodState(static_cast<int>(shape.cols()))};
  system.initial.x = shape;
  return system;
}

RodSystem nominalSystem(const RodMaterial& material, const NominalRope& rope) {
  if (rope.relaxed() && rope.velocity.size() == 0) return restingSystem(material, rope.shape);
  DLOPLAN_ASSERT(rope.restShape().cols() == rope.shape.cols(), "rest and current shape differ in size");
  RodSystem system{Rod::restingIn(material, rope.restShape()), RodState(static_cast<int>(rope.shape.cols()))};
  system.initial.x = rope.shape;
  if (rope.velocity.size() != 0) {
    DLOPLAN_ASSERT(rope.velocity.cols() == rope.shape.cols(), "velocity and shape differ in size");
    system.initial.v = rope.velocity;
  }
  return system;
}

namespace {

// `shape` rebuilt from mass 0 with every edge angle offset by the draws of `stream`.
Eigen::Matrix2Xd offsetAngles(const Eigen::Matrix2Xd& shape, double std, const NormalStream& stream) {
  Eigen::VectorXd angles = edgeAngles(shape);
  Eigen::VectorXd lengths(angles.size());
  for (Eigen::Index e = 0; e < angles.size(); ++e) {
    angles(e) += std * stream.normal(static_cast<std::uint32_t>(e));
    lengths(e) = (shape.col(e + 1) - shape.col(e)).norm();
  }
  return polylineFromAngles(shape.col(0), angles, lengths);
}

NormalStream shapeStream(const EnsembleOptions& options, EnsemblePurpose purpose, int index) {
  DLOPLAN_ASSERT(index >= 0, "system index must be non-negative");
  return {options.seed, static_cast<std::uint32_t>(purpose), static_cast<std::uint32_t>(index), kShapeStream};
}

}  // namespace

Eigen::Matrix2Xd perturbedShape(const Eigen::Matrix2Xd& nominal, const EnsembleOptions& options,
                                EnsemblePurpose purpose, int index) {
  Eigen::Matrix2Xd rebuilt =
      offsetAngles(nominal, options.perturbation_std, shapeStream(options, purpose, index));
  if (options.placement == Placement::kFromStart) return rebuilt;
  return bestRigidFit(rebuilt, nominal).apply(rebuilt);
}

NominalRope perturbedRope(const NominalRope& rope, const EnsembleOptions& options, EnsemblePurpose purpose,
                          int index) {
  Eigen::Matrix2Xd shape = perturbedShape(rope.shape, options, purpose, index);
  if (rope.relaxed() && options.restStd() == options.perturbation_std)
    return {std::move(shape), {}, rope.velocity};
  // Only the rest shape's curvature and lengths matter, so it needs no placement.
  Eigen::Matrix2Xd rest =
      offsetAngles(rope.restShape(), options.restStd(), shapeStream(options, purpose, index));
  return {std::move(shape), std::move(rest), rope.velocity};
}

RodSystem perturbedSystem(const RodMaterial& material, const NominalRope& rope,
                          const EnsembleOptions& options, EnsemblePurpose purpose, int index) {
  return nominalSystem(perturbedMaterial(material, options, purpose, index),
                       perturbedRope(rope, options, purpose, index));
}

RodMaterial perturbedMaterial(const RodMaterial& material, const EnsembleOptions& options,
                              EnsemblePurpose purpose, int index) {
  DLOPLAN_ASSERT(index >= 0, "system index must be non-negative");
  const NormalStream stream(options.seed, static_cast<std::uint32_t>(purpose),
                            static_cast<std::uint32_t>(index), kMaterialStream);
  RodMaterial perturbed = material;
  perturbed.bending_stiffness *= std::exp(options.bending_std * stream.normal(0));
  perturbed.friction *= std::exp(options.friction_std * stream.normal(1));
  return perturbed;
}

std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const NominalRope& rope,
                                    const EnsembleOptions& options, EnsemblePurpose purpose) {
  DLOPLAN_ASSERT(options.systems >= 1, "an ensemble needs at least one system");
  std::vector<RodSystem> systems;
  systems.reserve(static_cast<std::size_t>(options.systems));
  const bool with_nominal = purpose == EnsemblePurpose::kOptimization;
  for (int i = 0; i < options.systems; ++i) {
    systems.push_back(with_nominal && i == 0 ? nominalSystem(material, rope)
                                             : perturbedSystem(material, rope, options, purpose, i));
  }
  return systems;
}

}  // namespace dloplan
