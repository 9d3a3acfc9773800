#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "dloplan/model/rod.hpp"

namespace dloplan {

// The robust ensemble of the paper (Sec. IV-B): N_ξ systems that share a material and a
// control; system 0 is the nominal one, the others start with every edge's absolute angle
// offset by ξ_e ~ N(0, σ²), rebuilt from mass 0 with the rest lengths. Every system rests
// in its own initial shape (its rest curvature is that shape's curvature).
struct EnsembleOptions {
  int systems = 8;                // N_ξ, the nominal one included
  double perturbation_std = 0.2;  // σ_ξ, rad
  std::uint64_t seed = 1;
};

// Which random draws a set of systems uses. Optimization and evaluation use disjoint
// streams, so evaluation systems are never the ones optimized over.
enum class EnsemblePurpose : std::uint32_t { kOptimization = 1, kEvaluation = 2 };

struct RodSystem {
  Rod rod;
  RodState initial;  // at rest: zero velocity
};

// The nominal rope's shape: `initial` rebuilt from mass 0 with its own edge directions and
// the given uniform rest length (so every system, nominal included, is built the same way).
Eigen::Matrix2Xd nominalShape(const Eigen::Matrix2Xd& initial, double rest_length);

// A system resting in `shape`.
RodSystem restingSystem(const RodMaterial& material, const Eigen::Matrix2Xd& shape);

// The perturbed copy `index` (>= 1 for optimization; any for evaluation) of `nominal`.
Eigen::Matrix2Xd perturbedShape(const Eigen::Matrix2Xd& nominal, const EnsembleOptions& options,
                                EnsemblePurpose purpose, int index);

// Optimization: nominal + systems − 1 perturbed. Evaluation: `options.systems` perturbed.
std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const Eigen::Matrix2Xd& nominal,
                                    const EnsembleOptions& options, EnsemblePurpose purpose);

}  // namespace dloplan
