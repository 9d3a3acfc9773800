#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "dloplan/model/rod.hpp"

namespace dloplan {

// Where a perturbed copy lies on the table (docs/robustness.md).
enum class Placement {
  kRigidFit,   // moved by the rigid motion that fits it best onto the nominal rope: a camera
               // sees where the rope lies, the uncertainty is in its shape
  kFromStart,  // rebuilt from mass 0 with the perturbed directions (the paper's Sec. IV-B)
};
const char* toString(Placement placement);

// The robust ensemble of the paper (Sec. IV-B) and beyond: N_ξ systems that share a control;
// system 0 is the nominal one, the others start with every edge's absolute angle offset by
// ξ_e ~ N(0, σ²) (rebuilt from mass 0 with the rest lengths, then placed), and with the
// bending stiffness and friction scaled by log-normal factors exp(s z), z ~ N(0, 1). Every
// system rests in its own initial shape (its rest curvature is that shape's curvature).
// New fields go last: the first three are often aggregate-initialized.
struct EnsembleOptions {
  int systems = 8;                // N_ξ, the nominal one included
  double perturbation_std = 0.2;  // σ_ξ, rad
  std::uint64_t seed = 1;
  double bending_std = 0.2;   // s of α's factor (about ±20 % at 1σ); 0: the paper's ensemble
  double friction_std = 0.2;  // s of μ's factor
  Placement placement = Placement::kRigidFit;  // kFromStart: the paper's
};

// Which random draws a set of systems uses. Optimization, validation (held-out systems the
// planner ranks on) and evaluation use disjoint streams, so `evaluate` never meets a system
// that the planner optimized over or ranked on.
enum class EnsemblePurpose : std::uint32_t { kOptimization = 1, kEvaluation = 2, kValidation = 3 };

struct RodSystem {
  Rod rod;
  RodState initial;  // at rest: zero velocity
};

// The nominal rope's shape: `initial` rebuilt from mass 0 with its own edge directions and
// the given uniform rest length (so every system, nominal included, is built the same way).
Eigen::Matrix2Xd nominalShape(const Eigen::Matrix2Xd& initial, double rest_length);

// A system resting in `shape`.
RodSystem restingSystem(const RodMaterial& material, const Eigen::Matrix2Xd& shape);

// The shape of perturbed copy `index` (>= 1 for optimization; any for the other purposes).
Eigen::Matrix2Xd perturbedShape(const Eigen::Matrix2Xd& nominal, const EnsembleOptions& options,
                                EnsemblePurpose purpose, int index);
// The material of perturbed copy `index`: α and μ times their drawn factors.
RodMaterial perturbedMaterial(const RodMaterial& material, const EnsembleOptions& options,
                              EnsemblePurpose purpose, int index);

// Optimization: nominal + systems − 1 perturbed. Evaluation and validation: `options.systems`
// perturbed.
std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const Eigen::Matrix2Xd& nominal,
                                    const EnsembleOptions& options, EnsemblePurpose purpose);

}  // namespace dloplan
