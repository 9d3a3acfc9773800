#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/model/dynamics.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace dloplan {

// Closing the loop (docs/closed_loop.md): after some grasp steps of a plan have run, the
// camera sees where the rope lies; the rest of the plan is refined, or searched again, from
// there.

// The steps of a plan after the first `executed`: their grasps and their controls (a tail of
// θ, which is in step order).
struct RemainingPlan {
  int executed = 0;  // steps already run
  GraspSequence sequence;
  Eigen::VectorXd theta;
  // The plan's timing, which its controls are made for (it may differ from the task's).
  std::vector<double> durations;  // per remaining step, s
  int pieces = 1;
  double settle = 0.0;
};
RemainingPlan remainingSteps(const ControlSchedule& schedule, const Eigen::VectorXd& theta, int executed);

// The state of `system` when the first `steps` grasp steps of the plan have run (its nominal
// rollout up to then): where the model expects the rope at an observation.
RodState stateAfterSteps(const Dynamics& dynamics, const RodSystem& system, const ControlSchedule& schedule,
                         const Eigen::VectorXd& theta, int steps);

// What the camera saw, as the model's rope. `points` is the observed polyline (any count,
// in either direction); `expected` where the model expects the rope's N masses (the plan's
// nominal rollout), which tells the direction; `rest` the rope's rest shape (N masses).
struct RopeObservation {
  Eigen::Matrix2Xd points;
  // An earlier frame, `seconds_before` before `points`, from which velocities are estimated;
  // absent: the rope is taken as at rest.
  std::optional<Eigen::Matrix2Xd> previous;
  double seconds_before = 0.0;
};
struct ObservedRope {
  NominalRope rope;              // shape: N masses, rest: the task's, velocity: estimated or empty
  bool flipped = false;          // the points were listed from the rope's other end
  double rms_to_expected = 0.0;  // m, how far the observation is from where the model expected it
};
// The observed points resampled by arc length to N masses, reversed when that lies closer to
// `expected`, then rebuilt with the rope's rest length along the observed edge directions and
// laid by rigid fit onto the resampled points (so the rope keeps its length under camera noise).
// The caller validates the observation (length, point count) first.
ObservedRope observeRope(const RopeObservation& observation, const Eigen::Matrix2Xd& expected,
                         const Eigen::Matrix2Xd& rest, double rest_length);

struct ReplanOptions {
  bool search = false;  // also re-choose the remaining grasp points (MPPI over the remainders)
  // σ of the edge-angle perturbations around the observed rope, rad: what the camera leaves
  // uncertain (1 mm of noise at both ends of a 2 cm edge is about 0.07 rad), far less than the
  // task's σ for a rope not yet seen (docs/closed_loop.md). Negative: the task's.
  double perturbation_std = 0.05;
  // The replan's budget (docs/closed_loop.md, "The replan's pace"). Its start is the plan's own
  // remaining controls, already near the optimum for a rope close to the one planned for, so
  // a few Gauss–Newton iterations take most of the gain. Each 0: the task's (robust.systems
  // and refine_systems, refine.max_iterations).
  int systems = 8;  // at most: the task's when it has fewer
  // Gauss–Newton iterations for one remaining step; a replan of K steps gets max_iterations / K
  // (at least 1): an iteration's work grows with the horizon and with the controls it refines,
  // so the replans after a step, with fewer steps left, afford more (S: 4, 6, 12).
  int max_iterations = 12;
  // Gauss–Newton's refine.step_hessian_interval: the time steps' part of its Hessian from the
  // start's derivatives for the whole replan (which starts near where it ends).
  int step_hessian_interval = 4;
  // The task's held-out systems and ensemble growth (robust.validation_systems, growth_*) in a
  // replan without search; false: none, so that no growth round can double a replan's time
  // (the next observation judges the replan). A search ranks its candidates on them always.
  bool held_out = false;
  // Gauss–Newton's refine.expected_decrease_tolerance for the replan; negative: the task's.
  double expected_decrease_tolerance = -1.0;
  // The time step of the replan's rollouts, s. 0: the largest whole multiple of the task's dt
  // within `kStableFraction` of the observed rope's stable step (replanTimeStep); negative: the
  // task's. The plan it returns runs at the task's dt: its controls are cubic pieces in each
  // step's own time, and the two rollouts agree to a fraction of a millimetre (docs/closed_loop.md).
  double dt = 0.0;
  static constexpr double kStableFraction = 0.95;
  // m RMS: how far the remaining controls' rollout at the larger step may end from the one at
  // the task's (on the observed rope) for the larger step to be used.
  static constexpr double kAgreement = 1e-3;

  // `options` with the task's budget instead of a replan's: its systems, iterations, stops and
  // time step (`replan --thorough`).
  [[nodiscard]] static ReplanOptions thorough(ReplanOptions options) {
    options.systems = 0;
    options.max_iterations = 0;
    options.step_hessian_interval = 0;
    options.held_out = true;
    options.expected_decrease_tolerance = -1.0;
    options.dt = -1.0;
    return options;
  }
};

// The time step a replan of `task` from `observed` with `options` rolls out at: `options.dt`, or
// (0) the largest multiple k·dt of the task's dt below kStableFraction of the stable step of the
// rope at its observed shape (model/stability.hpp; for the task's material and for α and μ two
// standard deviations of the ensemble above it) that divides every remaining duration, the
// settle time and, with search, the task's duration, and at which the remaining controls'
// rollout ends within kAgreement of the one at the task's step. The task's dt when none larger
// does, for the abstracted model (implicit Euler), for a search that decides durations again
// and for an acceleration limit without from-rest controls (its term depends on the step).
double replanTimeStep(const PlanningTask& task, const NominalRope& observed, const RemainingPlan& remaining,
                      const ReplanOptions& options);

// The planning task of the remaining steps from the observed rope. Without search: the
// remaining sequence alone, warm-started from its controls. With search: every distinct
// ending of the task's sequences with as many steps as remain (so the task of the first plan
// serves every replan of the loop), the remaining plan's own sequence first and warm-started.
PlanningTask replanningTask(const PlanningTask& task, const NominalRope& observed,
                            const RemainingPlan& remaining, const ReplanOptions& options);

// The planner options a replan of `remaining` runs with: `options` with the replan's budget (no
// MPPI without search, its Gauss–Newton iterations, kept Hessian part and stop). What replan()
// and its memory estimate use.
PlannerOptions replanPlannerOptions(PlannerOptions options, const RemainingPlan& remaining,
                                    const ReplanOptions& replan_options);

// Replans: without search, Gauss–Newton from the remaining controls (the screening and MPPI
// are skipped); with search, Algorithm 1 over the remainders. `options` as for plan().
PlannerSummary replan(const PlanningTask& task, const NominalRope& observed, const RemainingPlan& remaining,
                      const ReplanOptions& replan_options, PlannerOptions options,
                      const PlannerCallback& callback = {});

}  // namespace dloplan
