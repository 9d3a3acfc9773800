#include "dloplan/problem/ensemble.hpp"

#include <cmath>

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

Eigen::Matrix2Xd perturbedShape(const Eigen::Matrix2Xd& nominal, const EnsembleOptions& options,
                                EnsemblePurpose purpose, int index) {
  DLOPLAN_ASSERT(index >= 0, "system index must be non-negative");
  const NormalStream stream(options.seed, static_cast<std::uint32_t>(purpose),
                            static_cast<std::uint32_t>(index), kShapeStream);
  Eigen::VectorXd angles = edgeAngles(nominal);
  Eigen::VectorXd lengths(angles.size());
  for (Eigen::Index e = 0; e < angles.size(); ++e) {
    angles(e) += options.perturbation_std * stream.normal(static_cast<std::uint32_t>(e));
    lengths(e) = (nominal.col(e + 1) - nominal.col(e)).norm();
  }
  const Eigen::Matrix2Xd rebuilt = polylineFromAngles(nominal.col(0), angles, lengths);
  if (options.placement == Placement::kFromStart) return rebuilt;
  return bestRigidFit(rebuilt, nominal).apply(rebuilt);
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

std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const Eigen::Matrix2Xd& nominal,
                                    const EnsembleOptions& options, EnsemblePurpose purpose) {
  DLOPLAN_ASSERT(options.systems >= 1, "an ensemble needs at least one system");
  std::vector<RodSystem> systems;
  systems.reserve(static_cast<std::size_t>(options.systems));
  const bool with_nominal = purpose == EnsemblePurpose::kOptimization;
  for (int i = 0; i < options.systems; ++i) {
    if (with_nominal && i == 0) {
      systems.push_back(restingSystem(material, nominal));
    } else {
      systems.push_back(restingSystem(perturbedMaterial(material, options, purpose, i),
                                      perturbedShape(nominal, options, purpose, i)));
    }
  }
  return systems;
}

}  // namespace dloplan
