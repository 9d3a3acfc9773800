#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <numbers>
#include <utility>
#include <vector>

#include "dloplan/common/range.hpp"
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
// ξ_e = σ z_e, z_e ~ N(0, 1) (rebuilt from mass 0 with the rest lengths, then placed), and
// with the bending stiffness and friction scaled by log-normal factors exp(s z), z ~ N(0, 1).
// Each system's rest shape is the nominal rope's with the same draws at the rest shape's own
// std, σ_ρ z_e: at σ_ρ = σ a relaxed rope's copy rests where it lies (the paper's ensemble).
// New fields go last: the first three are often aggregate-initialized.
struct EnsembleOptions {
  int systems = 8;                // N_ξ, the nominal one included
  double perturbation_std = 0.2;  // σ_ξ, rad
  std::uint64_t seed = 1;
  double bending_std = 0.2;   // s of α's factor (about ±20 % at 1σ); 0: the paper's ensemble
  double friction_std = 0.2;  // s of μ's factor
  Placement placement = Placement::kRigidFit;  // kFromStart: the paper's
  // σ_ρ, rad: the rest shape's std; negative: σ_ξ, every copy of a relaxed rope rests where it
  // lies. A stiff rope does (put down off its rest shape it springs back at once), so its rest
  // shape is known as well as its place; a soft one creeps back over seconds, so it may lie
  // off the shape it rests in (docs/robustness.md, "Shape and rest shape"). Kept when σ_ξ is
  // overridden (evaluate, its sweep, a replan).
  double rest_perturbation_std = -1.0;

  [[nodiscard]] double restStd() const {
    return rest_perturbation_std < 0.0 ? perturbation_std : rest_perturbation_std;
  }

  // Valid ranges (the task file's robust.*, evaluate's options).
  static constexpr Range<int> kSystemsRange{1, 4096};
  static constexpr Range<double> kPerturbationStdRange{0.0, std::numbers::pi};  // rad
  static constexpr Range<double> kMaterialStdRange{0.0, 2.0};                   // bending_std, friction_std
};

// Which random draws a set of systems uses. Optimization, validation (held-out systems the
// planner ranks on) and evaluation use disjoint streams, so `evaluate` never meets a system
// that the planner optimized over or ranked on.
enum class EnsemblePurpose : std::uint32_t { kOptimization = 1, kEvaluation = 2, kValidation = 3 };

struct RodSystem {
  Rod rod;
  RodState initial;  // zero velocity unless the nominal rope was observed moving
};

// The rope a plan starts from: where it lies, and the shape it rests in. A relaxed rope (the
// default) rests where it lies; one already moved by earlier grasp steps does not (the task's
// `rest`, docs/closed_loop.md). Implicit from a shape: a relaxed rope lying there.
struct NominalRope {
  Eigen::Matrix2Xd shape;     // positions now, one column per mass
  Eigen::Matrix2Xd rest;      // rest shape (same size); empty: rests in `shape`
  Eigen::Matrix2Xd velocity;  // m/s per mass; empty: at rest

  NominalRope(Eigen::Matrix2Xd shape_now,
              Eigen::Matrix2Xd rest_shape = {},  // NOLINT(google-explicit-constructor)
              Eigen::Matrix2Xd velocity_now = {})
      : shape(std::move(shape_now)), rest(std::move(rest_shape)), velocity(std::move(velocity_now)) {}
  [[nodiscard]] bool relaxed() const { return rest.size() == 0; }
  [[nodiscard]] const Eigen::Matrix2Xd& restShape() const { return relaxed() ? shape : rest; }
};

// The nominal system: a rod resting in the rope's rest shape, lying in its current shape.
RodSystem nominalSystem(const RodMaterial& material, const NominalRope& rope);

// The nominal rope's shape: `initial` rebuilt from mass 0 with its own edge directions and
// the given uniform rest length (so every system, nominal included, is built the same way).
Eigen::Matrix2Xd nominalShape(const Eigen::Matrix2Xd& initial, double rest_length);

// A system resting in `shape`.
RodSystem restingSystem(const RodMaterial& material, const Eigen::Matrix2Xd& shape);

// The shape of perturbed copy `index` (>= 1 for optimization; any for the other purposes).
Eigen::Matrix2Xd perturbedShape(const Eigen::Matrix2Xd& nominal, const EnsembleOptions& options,
                                EnsemblePurpose purpose, int index);
// The rope of perturbed copy `index`: its current shape as perturbedShape's, its rest shape the
// nominal rest shape rebuilt with the same draws at restStd() (at restStd() = σ_ξ a relaxed
// rope's copy is relaxed too, and a moved one's keeps the same strain), its velocity the
// nominal one's.
NominalRope perturbedRope(const NominalRope& rope, const EnsembleOptions& options, EnsemblePurpose purpose,
                          int index);
// Perturbed copy `index` of a rope: perturbedRope's, of perturbedMaterial's material.
RodSystem perturbedSystem(const RodMaterial& material, const NominalRope& rope,
                          const EnsembleOptions& options, EnsemblePurpose purpose, int index);
// The material of perturbed copy `index`: α and μ times their drawn factors.
RodMaterial perturbedMaterial(const RodMaterial& material, const EnsembleOptions& options,
                              EnsemblePurpose purpose, int index);

// Optimization: nominal + systems − 1 perturbed. Evaluation and validation: `options.systems`
// perturbed.
std::vector<RodSystem> makeEnsemble(const RodMaterial& material, const NominalRope& rope,
                                    const EnsembleOptions& options, EnsemblePurpose purpose);

}  // namespace dloplan
