#include "dloplan/problem/ensemble.hpp"

#include "dloplan/common/error.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/model/polyline.hpp"

namespace dloplan {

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
                            static_cast<std::uint32_t>(index));
  Eigen::VectorXd angles = edgeAngles(nominal);
  Eigen::VectorXd lengths(angles.size());
  for (Eigen::Index e = 0; e < angles.size(); ++e) {
    angles(e) += options.perturbation_std * stream.normal(static_cast<std::uint32_t>(e));
    lengths(e) = (nominal.col(e + 1) - nominal.col(e)).norm();
  }
  return polylineFromAngles(nominal.col(0), angles, lengths);
}

std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const Eigen::Matrix2Xd& nominal,
                                    const EnsembleOptions& options, EnsemblePurpose purpose) {
  DLOPLAN_ASSERT(options.systems >= 1, "an ensemble needs at least one system");
  std::vector<RodSystem> systems;
  systems.reserve(static_cast<std::size_t>(options.systems));
  const bool with_nominal = purpose == EnsemblePurpose::kOptimization;
  for (int i = 0; i < options.systems; ++i) {
    const Eigen::Matrix2Xd shape =
        (with_nominal && i == 0) ? nominal : perturbedShape(nominal, options, purpose, i);
    systems.push_back(restingSystem(material, shape));
  }
  return systems;
}

}  // namespace dloplan
