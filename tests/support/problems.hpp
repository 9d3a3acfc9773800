#pragma once

// Small robust problems for solver tests: a straight 8-mass rope dragged by one end, then the
// other, towards a copy of itself shifted sideways.

#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/robust_problem.hpp"

namespace dloplan::test {

struct DragProblem {
  int systems = 3;
  double perturbation_std = 0.2;
  double duration = 0.05;  // s per grasp step
  double shift = 0.01;     // m, sideways offset of the target
  bool from_rest = false;  // each step from rest to rest (ControlSchedule)
};

inline RobustProblem dragProblem(const DragProblem& p) {
  RodMaterial material;
  material.bending_stiffness = 2e-4;
  const Eigen::Matrix2Xd initial = polylineFromAngles(
      Eigen::Vector2d::Zero(), Eigen::VectorXd::Constant(7, 0.1), Eigen::VectorXd::Constant(7, 0.02));
  Eigen::Matrix2Xd target = initial;
  target.row(1).array() += p.shift;
  const auto ensemble = makeEnsemble(material, initial, EnsembleOptions{p.systems, p.perturbation_std, 2},
                                     EnsemblePurpose::kOptimization);
  ControlSchedule schedule({GraspStep{{0}}, GraspStep{{6}}}, p.duration, 2, 1e-3, 0.0, p.from_rest);
  return {ensemble, schedule, Objective(ObjectiveWeights{}, target, 1e-3), SymplecticEuler(1e-3)};
}

}  // namespace dloplan::test
