#pragma once

#include <Eigen/Core>
#include <span>

#include "dloplan/common/fields.hpp"
#include "dloplan/model/step.hpp"

namespace dloplan {

// Objective weights (paper Table I). docs/objective.md gives the terms.
struct ObjectiveWeights {
  double goal = 100.0;
  double control = 1.0;
  double velocity = 0.1;
  double acceleration = 1e-4;
  double fold = 100.0;
  // Cost per second of the plan's total grasp duration, when the planner decides durations
  // (PlanningTask::timeCost; docs/limits.md): the shortest plan that reaches the target wins.
  double time = 0.05;

  // As the task file's weights.* (common/fields.hpp).
  template <class Self, class Visit>
  static void fields(Self& w, Visit&& visit) {
    visit("goal", w.goal, atLeast(0.0));
    visit("control", w.control, atLeast(0.0));
    visit("velocity", w.velocity, atLeast(0.0));
    visit("acceleration", w.acceleration, atLeast(0.0));
    visit("fold", w.fold, atLeast(0.0));
    visit("time", w.time, atLeast(0.0));
  }
};

// The running terms' weights per time step of length dt: the integral below as a sum over
// steps gives Δt w_v, w_a/Δt (the acceleration is a difference quotient), Δt w_u and
// Δt w_fold. The one place this scaling is written: the double-precision objective, the batch
// kernel's cost and the refinement's derivatives all take it from here.
struct RunningWeights {
  double velocity = 0.0;
  double acceleration = 0.0;
  double control = 0.0;
  double fold = 0.0;
};
[[nodiscard]] inline RunningWeights runningWeights(const ObjectiveWeights& w, double dt) {
  return {dt * w.velocity, w.acceleration / dt, dt * w.control, dt * w.fold};
}

// The objective's terms for one trajectory (or their mean over an ensemble).
struct CostTerms {
  double goal = 0.0;
  double velocity = 0.0;
  double acceleration = 0.0;
  double control = 0.0;
  double fold = 0.0;
  double limits = 0.0;  // the robot's limits (problem/limits.hpp); 0 without

  [[nodiscard]] double total() const { return goal + velocity + acceleration + control + fold + limits; }
  CostTerms& operator+=(const CostTerms& o) {
    goal += o.goal;
    velocity += o.velocity;
    acceleration += o.acceleration;
    control += o.control;
    fold += o.fold;
    limits += o.limits;
    return *this;
  }
  CostTerms& operator*=(double s) {
    goal *= s;
    velocity *= s;
    acceleration *= s;
    control *= s;
    fold *= s;
    limits *= s;
    return *this;
  }
};

// The paper's objective (Sec. IV-C) with running terms integrated over time:
//   J = w_goal |x^T − x̃|² + Σ_{t=1..T} Δt [ w_v |v^t|² + w_a |(v^t − v^{t−1})/Δt|²
//                                          + w_u |u^{t−1}|² + w_fold Σ_s ρ(d_s·d_{s+1}) ],
// ρ(c) = −min(c, 0)³. Immutable; the derivative pieces are what the refiner accumulates.
class Objective {
 public:
  Objective(const ObjectiveWeights& weights, Eigen::Matrix2Xd target, double dt);

  [[nodiscard]] const ObjectiveWeights& weights() const { return weights_; }
  [[nodiscard]] const Eigen::Matrix2Xd& target() const { return target_; }
  [[nodiscard]] double dt() const { return dt_; }

  // Running cost of one step: `before` → `after` under `commands`. Adds to `terms`.
  void addRunning(const RodState& before, const RodState& after, std::span<const GripperCommand> commands,
                  CostTerms& terms) const;
  void addTerminal(const RodState& final_state, CostTerms& terms) const;

  // Fold term pieces at positions x: for each spring pair s (springs s, s+1; masses s..s+2)
  // with c_s = d_s · d_{s+1} < 0, calls visit(s, ρ(c), ρ'(c), ρ''(c), ∂c/∂(x_s, x_{s+1}, x_{s+2})).
  template <class Visit>
  void forEachFold(const Eigen::Matrix2Xd& x, Visit&& visit) const;

  // Exact Hessian of the running cost with respect to z = (x^t, v^t, v^{t−1}, u) (for tests;
  // dense), and its gradient.
  void runningDerivatives(const RodState& before, const RodState& after,
                          std::span<const GripperCommand> commands, Eigen::VectorXd& gradient,
                          Eigen::MatrixXd& hessian) const;

 private:
  ObjectiveWeights weights_;
  Eigen::Matrix2Xd target_;
  double dt_;
};

// ∂c/∂(x_s, x_{s+1}, x_{s+2}) of c = d_s · d_{s+1} for edges a = x_{s+1} − x_s, b = x_{s+2} − x_{s+1}.
Eigen::Matrix<double, 6, 1> foldCosineGradient(const Eigen::Vector2d& a, const Eigen::Vector2d& b);

template <class Visit>
void Objective::forEachFold(const Eigen::Matrix2Xd& x, Visit&& visit) const {
  for (Eigen::Index s = 0; s + 2 < x.cols(); ++s) {
    const Eigen::Vector2d a = x.col(s + 1) - x.col(s);
    const Eigen::Vector2d b = x.col(s + 2) - x.col(s + 1);
    const double c = a.dot(b) / (a.norm() * b.norm());
    if (!(c < 0.0)) continue;
    visit(static_cast<int>(s), -c * c * c, -3.0 * c * c, -6.0 * c, foldCosineGradient(a, b));
  }
}

}  // namespace dloplan
