#include "dloplan/planner/replan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "dloplan/common/error.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/stability.hpp"

namespace dloplan {

RemainingPlan remainingSteps(const ControlSchedule& schedule, const Eigen::VectorXd& theta, int executed) {
  DLOPLAN_ASSERT(executed >= 0 && executed < schedule.numSteps(), "executed steps out of range");
  DLOPLAN_ASSERT(theta.size() == schedule.parameterCount(), "θ does not fit the schedule");
  RemainingPlan remaining;
  remaining.executed = executed;
  remaining.durations.assign(schedule.durations().begin() + executed, schedule.durations().end());
  remaining.pieces = schedule.pieces();
  remaining.settle = schedule.settle();
  remaining.sequence.assign(schedule.sequence().begin() + executed, schedule.sequence().end());
  const int start = executed == 0 ? 0 : schedule.offset(executed, 0, 0, 0);
  remaining.theta = theta.tail(theta.size() - start);
  return remaining;
}

RodState stateAfterSteps(const Dynamics& dynamics, const RodSystem& system, const ControlSchedule& schedule,
                         const Eigen::VectorXd& theta, int steps) {
  DLOPLAN_ASSERT(steps >= 0 && steps <= schedule.numSteps(), "steps out of range");
  if (steps == 0) return system.initial;
  // The first `steps` steps alone (θ is in step order): no rollout past the observation.
  ScheduleSettings settings = schedule.settings();
  settings.settle = 0.0;
  const ControlSchedule first(
      GraspSequence(schedule.sequence().begin(), schedule.sequence().begin() + steps),
      std::vector<double>(schedule.durations().begin(), schedule.durations().begin() + steps), settings);
  return simulateRollout(dynamics, system.rod, system.initial, first, theta.head(first.parameterCount()))
      .final_state;
}

namespace {

// The resampled points as N masses with the rope's rest length, laid onto the points.
Eigen::Matrix2Xd ropeOnto(const Eigen::Matrix2Xd& points, double rest_length) {
  const Eigen::Matrix2Xd rebuilt = nominalShape(points, rest_length);
  return bestRigidFit(rebuilt, points).apply(rebuilt);
}

double rms(const Eigen::Matrix2Xd& a, const Eigen::Matrix2Xd& b) {
  return std::sqrt((a - b).squaredNorm() / static_cast<double>(a.cols()));
}

}  // namespace

ObservedRope observeRope(const RopeObservation& observation, const Eigen::Matrix2Xd& expected,
                         const Eigen::Matrix2Xd& rest, double rest_length) {
  const int n = static_cast<int>(expected.cols());
  DLOPLAN_ASSERT(rest.cols() == n, "the rest shape must have the rope's masses");
  Eigen::Matrix2Xd points = asPoints(observation.points, n);
  const Eigen::Matrix2Xd reversed = points.rowwise().reverse();
  ObservedRope observed{NominalRope(Eigen::Matrix2Xd()), false, 0.0};
  if (rms(reversed, expected) < rms(points, expected)) {
    points = reversed;
    observed.flipped = true;
  }
  const Eigen::Matrix2Xd shape = ropeOnto(points, rest_length);
  Eigen::Matrix2Xd velocity;
  if (observation.previous) {
    DLOPLAN_ASSERT(observation.seconds_before > 0.0, "the earlier frame needs a positive time before");
    Eigen::Matrix2Xd before = asPoints(*observation.previous, n);
    // The same direction as the current frame: the one closer to it.
    const Eigen::Matrix2Xd before_reversed = before.rowwise().reverse();
    if (rms(before_reversed, shape) < rms(before, shape)) before = before_reversed;
    velocity = (shape - ropeOnto(before, rest_length)) / observation.seconds_before;
  }
  observed.rms_to_expected = rms(shape, expected);
  observed.rope = NominalRope(shape, rest, velocity);
  return observed;
}

double replanTimeStep(const PlanningTask& task, const NominalRope& observed, const RemainingPlan& remaining,
                      const ReplanOptions& options) {
  const double dt = task.schedule_settings.dt;
  if (options.dt > 0.0) return options.dt;
  // The task's step for implicit Euler (stable at it already), for durations decided again
  // (levels of another step) and for an acceleration limit without from-rest controls (its term
  // divides each grasp's jumps by the step, so a larger one would relax it).
  const bool step_in_limits = task.limits.max_acceleration && !task.schedule_settings.from_rest;
  if (options.dt < 0.0 || task.model.kind == ModelKind::kAbstracted ||
      (options.search && task.decidesDurations()) || step_in_limits)
    return dt;
  // Stable for the ensemble's stiffest, most damped material too: α and μ at two of their
  // standard deviations above the task's (ensemble.hpp's log-normal factors).
  const RodSystem rope = nominalSystem(task.material, observed);
  RodMaterial worst = task.material;
  worst.bending_stiffness *= std::exp(2.0 * task.ensemble.bending_std);
  worst.friction *= std::exp(2.0 * task.ensemble.friction_std);
  const double stable =
      std::min(estimateStability(rope.rod, observed.shape).max_dt,
               estimateStability(nominalSystem(worst, observed).rod, observed.shape).max_dt);
  std::vector<double> times = remaining.durations;
  times.push_back(remaining.settle);
  if (options.search) times.push_back(task.duration);
  const auto divides = [&](double step) {
    return std::all_of(times.begin(), times.end(),
                       [&](double seconds) { return isWholeTimeSteps(seconds, step); });
  };
  // The plan's own remaining controls on the observed rope, at the task's step and at a
  // candidate: an unstable step need not overflow in a short rollout, so the final shapes must
  // agree (within kAgreement), not merely stay finite.
  const auto finalShape = [&](double step) {
    ScheduleSettings settings = task.schedule_settings;
    settings.settle = remaining.settle;
    settings.pieces = remaining.pieces;
    settings.dt = step;
    const ControlSchedule schedule(remaining.sequence, remaining.durations, settings);
    return simulateRollout(Dynamics::make(task.model, step), rope.rod, rope.initial, schedule,
                           remaining.theta)
        .final_state.x;
  };
  std::optional<Eigen::Matrix2Xd> reference;
  for (int k = static_cast<int>(std::floor(ReplanOptions::kStableFraction * stable / dt)); k > 1; --k) {
    if (!divides(k * dt)) continue;
    if (!reference) reference = finalShape(dt);
    if (rms(finalShape(k * dt), *reference) < ReplanOptions::kAgreement) return k * dt;  // false for NaN
  }
  return dt;
}

PlanningTask replanningTask(const PlanningTask& task, const NominalRope& observed,
                            const RemainingPlan& remaining, const ReplanOptions& options) {
  DLOPLAN_ASSERT(!remaining.sequence.empty(), "nothing left to replan");
  PlanningTask next = task;
  next.nominal = observed.shape;
  next.rest = observed.rest;
  next.velocity = observed.velocity;
  next.sequences = {remaining.sequence};
  // The remaining steps keep their durations; with search, the other endings get the task's
  // (or, with a range, decided again).
  next.sequence_durations = {remaining.durations};
  if (!task.decidesDurations() && !remaining.durations.empty()) next.duration = remaining.durations.front();
  next.schedule_settings.pieces = remaining.pieces;
  next.schedule_settings.settle = remaining.settle;
  next.warm_starts = {remaining.theta};
  next.schedule_settings.dt = replanTimeStep(task, observed, remaining, options);
  next.check_dt = task.schedule_settings.dt;  // the plan runs at the task's step
  if (options.perturbation_std >= 0.0) next.ensemble.perturbation_std = options.perturbation_std;
  if (options.systems > 0) {
    next.ensemble.systems = std::min(next.ensemble.systems, options.systems);
    next.refine_systems = std::min(std::max(next.refine_systems, next.ensemble.systems), options.systems);
  }
  if (!options.held_out && !options.search) {
    next.validation_systems = 0;
    next.growth_rounds = 0;
  }
  if (options.search) {
    const std::size_t left = remaining.sequence.size();
    for (const GraspSequence& sequence : task.sequences) {
      if (sequence.size() < left) continue;
      GraspSequence tail(sequence.end() - static_cast<std::ptrdiff_t>(left), sequence.end());
      if (std::find(next.sequences.begin(), next.sequences.end(), tail) == next.sequences.end()) {
        next.sequences.push_back(std::move(tail));
      }
    }
  }
  return next;
}

PlannerOptions replanPlannerOptions(PlannerOptions options, const RemainingPlan& remaining,
                                    const ReplanOptions& replan_options) {
  // Without search there is one sequence and a good start: Gauss–Newton alone.
  if (!replan_options.search) options.mppi.iterations = 0;
  if (replan_options.max_iterations > 0) {
    const int steps = std::max(1, static_cast<int>(remaining.sequence.size()));
    options.refine.max_iterations = std::max(1, replan_options.max_iterations / steps);
  }
  if (replan_options.step_hessian_interval > 0)
    options.refine.step_hessian_interval = replan_options.step_hessian_interval;
  if (replan_options.expected_decrease_tolerance >= 0.0)
    options.refine.expected_decrease_tolerance = replan_options.expected_decrease_tolerance;
  return options;
}

PlannerSummary replan(const PlanningTask& task, const NominalRope& observed, const RemainingPlan& remaining,
                      const ReplanOptions& replan_options, PlannerOptions options,
                      const PlannerCallback& callback) {
  const PlanningTask next = replanningTask(task, observed, remaining, replan_options);
  options = replanPlannerOptions(std::move(options), remaining, replan_options);
  PlannerSummary summary = plan(next, options, callback);
  const bool coarser = next.schedule_settings.dt != task.schedule_settings.dt;
  if (coarser && summary.complete() && !(summary.hasResult() && std::isfinite(summary.best().cost))) {
    // The larger step met a rope it cannot hold (every start diverged): at the task's.
    ReplanOptions fine = replan_options;
    fine.dt = -1.0;
    PlannerSummary again = replan(task, observed, remaining, fine, options, callback);
    again.warnings.insert(again.warnings.begin(),
                          fmt::format("every start diverged at the replan's step of {:g} s; replanned at the "
                                      "task's {:g} s",
                                      next.schedule_settings.dt, task.schedule_settings.dt));
    again.refine_seconds += summary.refine_seconds;  // the first try's time counts
    again.total_seconds += summary.total_seconds;
    return again;
  }
  return summary;
}

}  // namespace dloplan
