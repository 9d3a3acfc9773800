#pragma once

#include <Eigen/Core>
#include <vector>

#include "dloplan/common/termination.hpp"
#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/limits.hpp"
#include "dloplan/problem/objective.hpp"

namespace dloplan {

// The robust problem of the paper's Eq. (2) for one grasp sequence: one control θ for all
// systems of the ensemble, objective = mean over systems. Immutable; evaluation is
// thread-safe and its result does not depend on the thread count.
class RobustProblem {
 public:
  RobustProblem(std::vector<RodSystem> systems, ControlSchedule schedule, Objective objective,
                Dynamics dynamics, LimitTerms limits = {});

  [[nodiscard]] const std::vector<RodSystem>& systems() const { return systems_; }
  [[nodiscard]] int numSystems() const { return static_cast<int>(systems_.size()); }
  [[nodiscard]] const ControlSchedule& schedule() const { return schedule_; }
  [[nodiscard]] const Objective& objective() const { return objective_; }
  // The integrator of the problem's model (symplectic Euler for the full model, implicit Euler
  // for the abstracted one).
  [[nodiscard]] const Dynamics& integrator() const { return integrator_; }
  // The robot's limits as terms of every system's cost (empty: none).
  [[nodiscard]] const LimitTerms& limits() const { return limits_; }
  [[nodiscard]] int parameterCount() const { return schedule_.parameterCount(); }

  // One system's rollout cost; +inf when its rollout diverges (non-finite state, or an implicit
  // step that did not converge: `status` says which).
  struct SystemResult {
    CostTerms terms;
    RodState final_state;
    bool diverged = false;
    StepStatus status = StepStatus::kOk;  // of the step that ended a diverged rollout
    [[nodiscard]] double cost() const;
  };
  [[nodiscard]] SystemResult evaluateSystem(int system, const Eigen::VectorXd& theta) const;

  // Mean cost over the ensemble (+inf if any system diverges); `terms` gets the mean terms.
  [[nodiscard]] double cost(const Eigen::VectorXd& theta, CostTerms* terms = nullptr, int threads = 0) const;
  // The same, collective over `execution.processes` when there are several: each rolls out its
  // share of the systems and they exchange the terms; every process gets the same cost.
  [[nodiscard]] double cost(const Eigen::VectorXd& theta, const Execution& execution,
                            CostTerms* terms = nullptr) const;

 private:
  std::vector<RodSystem> systems_;
  ControlSchedule schedule_;
  Objective objective_;
  Dynamics integrator_;
  LimitTerms limits_;
};

}  // namespace dloplan
