#pragma once

#include <Eigen/Core>

namespace dloplan {

// Material of a mass-spring rod in SI units. Defaults: the paper's Table I and line rope,
// and our choices where the paper is silent (docs/model.md gives the reasoning).
struct RodMaterial {
  double mass = 0.1;                  // kg per mass point: its weight, ~1 N, makes μ the Coulomb coefficient
  double stretch_stiffness = 2e4;     // N/m per spring (about 2 % strain under full friction load)
  double bending_stiffness = 1.4e-4;  // α, N·m²; equals the continuum EI (docs/model.md)
  double friction = 0.5;              // μ, N: Coulomb force on a sliding mass point
  double friction_smoothing = 0.1;    // d, m/s: speed below which friction turns viscous
  double bending_damping = 2e-6;      // β, N·m²·s: viscosity of the turning angles' rates
  double stretch_damping = 0.0;       // c, N·s/m: viscosity of the springs' rates of extension
};

// Positions and velocities of all masses; column i is mass i.
struct RodState {
  Eigen::Matrix2Xd x;
  Eigen::Matrix2Xd v;

  RodState() = default;
  explicit RodState(int num_masses)
      : x(Eigen::Matrix2Xd::Zero(2, num_masses)), v(Eigen::Matrix2Xd::Zero(2, num_masses)) {}
  [[nodiscard]] int numMasses() const { return static_cast<int>(x.cols()); }
};

// Immutable description of one rod: material and rest shape. Edge e joins masses e and e+1;
// interior node i (1 <= i <= N−2) joins edges i−1 and i. Rest quantities are indexed by
// edge and by node respectively (rest_curvature(i − 1) belongs to node i).
class Rod {
 public:
  // A rod that rests in `shape`: its rest lengths are the shape's edge lengths and its rest
  // curvature is the shape's curvature, so `shape` is an equilibrium.
  static Rod restingIn(const RodMaterial& material, const Eigen::Matrix2Xd& shape);
  // A rod with the given rest lengths (N−1) and rest curvature (N−2).
  Rod(const RodMaterial& material, Eigen::VectorXd rest_lengths, Eigen::VectorXd rest_curvature);

  [[nodiscard]] const RodMaterial& material() const { return material_; }
  [[nodiscard]] int numMasses() const { return static_cast<int>(rest_lengths_.size()) + 1; }
  [[nodiscard]] int numEdges() const { return static_cast<int>(rest_lengths_.size()); }
  [[nodiscard]] const Eigen::VectorXd& restLengths() const { return rest_lengths_; }
  // κ̄ per interior node (index i − 1 for node i), in the units of curvatureBinormal().
  [[nodiscard]] const Eigen::VectorXd& restCurvature() const { return rest_curvature_; }
  // l̄_i = |ē_{i−1}| + |ē_i| per interior node: twice its Voronoi length.
  [[nodiscard]] const Eigen::VectorXd& nodeLengths() const { return node_lengths_; }
  [[nodiscard]] double length() const { return rest_lengths_.sum(); }

 private:
  RodMaterial material_;
  Eigen::VectorXd rest_lengths_;
  Eigen::VectorXd rest_curvature_;
  Eigen::VectorXd node_lengths_;
};

// The discrete curvature of Bergou et al. at a node between edges a and b, in 2D:
// κ = 2 (a × b) / (|a||b| + a·b) = 2 tan(φ/2), φ the signed turning angle.
double curvatureBinormal(const Eigen::Vector2d& a, const Eigen::Vector2d& b);

// Kinetic + stretch + bending energy (friction has none).
double totalEnergy(const Rod& rod, const RodState& state);

}  // namespace dloplan
