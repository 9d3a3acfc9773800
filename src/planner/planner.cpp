#include "dloplan/planner/planner.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "common/distributed.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/control/rollout.hpp"
#include "planner/coarse_search.hpp"
#include "planner/plan_run.hpp"
#include "planner/refinement.hpp"

namespace dloplan {

namespace {

// PlannerSummary::message of a plan that did not run to the end.
std::string message(Termination status) {
  switch (status) {
    case Termination::kIterationLimit:
      return "iteration limit reached";
    case Termination::kTimeLimit:
      return "time limit reached";
    case Termination::kInterrupted:
      return "interrupted";
    default:
      break;
  }
  return "complete";
}

// A plan "reaches the target" when its nominal rope ends within this RMS distance of it (the
// evaluation's default tolerance, EvaluationOptions).
constexpr double kReachTolerance = 0.01;

// Why no duration of the range reached the target (docs/limits.md): the chosen plan, retimed to
// the range's longest duration, is refined without the limits for a few iterations, and the
// path it finds is checked against them. A speed or acceleration it breaks would be met by
// time scaling (speed ∝ 1/T, acceleration ∝ 1/T²), which gives the duration it would need;
// a workspace or reach it leaves is not a matter of time.
std::string closedWayWarning(const PlanningTask& task, const PlannerOptions& options,
                             const SequenceOutcome& best, double rms) {
  constexpr int kFreeIterations = 15;
  const double longest = task.max_duration;
  const std::vector<double> durations(best.sequence.size(), longest);
  PlanningTask free = task;
  free.limits = RobotLimits{};
  double total = 0.0;
  for (const double d : best.durations) total += d;
  // The same path at the longest duration: the coefficients are velocities over normalized time.
  const Eigen::VectorXd theta =
      retimedControls(best.theta, total / static_cast<double>(best.durations.size()), longest);
  GaussNewtonOptions refine = options.refine;
  refine.max_iterations = kFreeIterations;
  const RobustProblem problem = free.refineProblem(best.sequence, durations);
  GaussNewtonSolver solver(problem, theta, refine, options.execution);
  solver.run(kFreeIterations);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const ControlSchedule schedule = task.schedule(best.sequence, durations);
  const RolloutResult path =
      simulateRollout(task.dynamics(), nominal.rod, nominal.initial, schedule, solver.theta());
  const double free_rms =
      std::sqrt((path.final_state.x - task.target).squaredNorm() / static_cast<double>(task.target.cols()));
  const std::vector<LimitViolation> broken =
      checkLimits(task.dynamics(), nominal.rod, nominal.initial, schedule, solver.theta(), task.limits,
                  task.limitTerms(best.sequence, durations).assignment());
  const std::array<double, kLimitKinds> excess = largestExcess(broken, task.limits);
  std::array<double, kLimitKinds> peak{};  // the largest value of each kind broken
  for (const LimitViolation& v : broken) {
    auto& p = peak[static_cast<std::size_t>(v.kind)];
    p = std::max(p, v.value);
  }
  const std::string head = fmt::format(
      "no duration in {:g}-{:g} s reaches the target within the limits (the plan ends {:.1f} mm RMS "
      "from it, more than {:.0f} mm)",
      task.duration, longest, 1e3 * rms, 1e3 * kReachTolerance);
  std::vector<std::string> binds;
  double needed = 0.0;  // s per step, by time scaling
  for (int k = 0; k < kLimitKinds; ++k) {
    const auto kind = static_cast<LimitKind>(k);
    const double e = excess[static_cast<std::size_t>(k)];
    if (!(e > 0.0)) continue;
    const double value = peak[static_cast<std::size_t>(k)];
    const double limit = value - e;
    if (kind == LimitKind::kSpeed || kind == LimitKind::kAngularSpeed || kind == LimitKind::kAcceleration) {
      const double ratio = value / limit;
      const double scale = kind == LimitKind::kAcceleration ? std::sqrt(ratio) : ratio;
      needed = std::max(needed, longest * scale);
      const char* unit = kind == LimitKind::kSpeed          ? "m/s"
                         : kind == LimitKind::kAngularSpeed ? "rad/s"
                                                            : "m/s²";
      binds.push_back(fmt::format("{} binds (the path to the target peaks at {:.3g} {} against {:.3g})",
                                  limitKindField(kind), value, unit, limit));
    } else if (kind == LimitKind::kWorkspace || kind == LimitKind::kReach) {
      binds.push_back(
          fmt::format("{} binds: the path to the target leaves it by {:.0f} mm, which no "
                      "duration changes",
                      limitKindField(kind), 1e3 * e));
    } else {
      binds.push_back(fmt::format("{} binds (by {:.3g})", limitKindField(kind), e));
    }
  }
  if (binds.empty()) {
    return fmt::format(
        "{}; without the limits the planner's path at {:g} s ends {:.1f} mm from it and breaks "
        "none of them: the target is out of reach of these grasps at these durations",
        head, longest, 1e3 * free_rms);
  }
  std::string out = head + ": ";
  for (std::size_t i = 0; i < binds.size(); ++i) out += (i > 0 ? "; " : "") + binds[i];
  if (needed > 0.0) out += fmt::format("; about {:.2g} s per step would meet the rates (estimated)", needed);
  return out;
}

void checkChosenPlan(const PlanningTask& optimized, const PlannerOptions& options, PlannerSummary& summary);

// What the optimizers stepped around (diverged samples and trials) and whether the chosen
// control itself leaves the model's range on the nominal rope.
void collectWarnings(const PlanningTask& task, const PlannerOptions& options, PlannerSummary& summary) {
  long long samples = 0;
  long long diverged = 0;
  int trials = 0;
  int diverged_trials = 0;
  for (const SequenceOutcome& o : summary.sequences) {
    samples += o.mppi.samples;
    diverged += o.mppi.diverged;
    trials += o.refine.trials;
    diverged_trials += o.refine.diverged_trials;
  }
  if (diverged > 0) {
    summary.warnings.push_back(
        fmt::format("{} of {} coarse-search rollouts diverged (non-finite states); they "
                    "weighed nothing in the MPPI update",
                    diverged, samples));
  }
  if (diverged_trials > 0) {
    summary.warnings.push_back(
        fmt::format("{} of {} Gauss-Newton trial steps diverged and were rejected "
                    "(the solver stepped back with more damping)",
                    diverged_trials, trials));
  }
  if (!summary.hasResult() || !std::isfinite(summary.best().cost)) return;
  checkChosenPlan(task, options, summary);
}

// Whether the chosen control leaves the model's range on the nominal rope, and the robot's
// limits, at the step the plan will run at (PlanningTask::check_dt).
void checkChosenPlan(const PlanningTask& optimized, const PlannerOptions& options, PlannerSummary& summary) {
  PlanningTask task = optimized;
  if (task.check_dt > 0.0) task.schedule_settings.dt = task.check_dt;
  const SequenceOutcome& best = summary.best();
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  RolloutHealth health;
  const ControlSchedule schedule = task.schedule(best.sequence, best.durations);
  const RolloutResult rollout =
      simulateRollout(task.dynamics(), nominal.rod, nominal.initial, schedule, best.theta, {}, &health);
  for (const std::string& line : health.describe(task.schedule_settings.dt)) {
    summary.warnings.push_back(fmt::format("the chosen plan on the nominal rope: {}", line));
  }
  if (task.limits.any()) {
    summary.arms = task.limitTerms(best.sequence, best.durations).assignment();
    summary.limit_violations = checkLimits(task.dynamics(), nominal.rod, nominal.initial, schedule,
                                           best.theta, task.limits, summary.arms);
    summary.limit_excess = largestExcess(summary.limit_violations, task.limits);
    for (const std::string& line : limitWarnings(summary.limit_violations, task.limits))
      summary.warnings.push_back(fmt::format("the chosen plan breaks a limit: {}", line));
    const double rms = std::sqrt((rollout.final_state.x - task.target).squaredNorm() /
                                 static_cast<double>(task.target.cols()));
    if (task.decidesDurations() && rms > kReachTolerance)
      summary.warnings.push_back(closedWayWarning(task, options, best, rms));
  }
}

}  // namespace

std::vector<double> PlanningTask::durationLevels() const {
  if (!decidesDurations()) return {duration};
  // Evenly spaced whole time steps from the least to the most, each once.
  const long first = std::lround(duration / schedule_settings.dt);
  const long last = std::lround(max_duration / schedule_settings.dt);
  const int levels = std::max(2, duration_levels);
  std::vector<double> out;
  for (int i = 0; i < levels; ++i) {
    const long steps = first + std::lround(static_cast<double>(last - first) * i / (levels - 1));
    const double seconds = static_cast<double>(steps) * schedule_settings.dt;
    if (out.empty() || seconds > out.back()) out.push_back(seconds);
  }
  return out;
}

std::vector<double> PlanningTask::fixedDurations(int index) const {
  const auto i = static_cast<std::size_t>(index);
  return i < sequence_durations.size() ? sequence_durations[i] : std::vector<double>();
}

double PlanningTask::timeCost(const std::vector<double>& durations) const {
  if (!decidesDurations()) return 0.0;
  double total = 0.0;
  for (const double d : durations) total += d;
  return weights.time * total;
}

Eigen::VectorXd PlanningTask::startingControl(int index) const {
  const int size =
      schedule(sequences.at(static_cast<std::size_t>(index)), fixedDurations(index)).parameterCount();
  if (static_cast<std::size_t>(index) < warm_starts.size() &&
      warm_starts[static_cast<std::size_t>(index)].size() != 0) {
    const Eigen::VectorXd& warm = warm_starts[static_cast<std::size_t>(index)];
    DLOPLAN_ASSERT(warm.size() == size, "a warm start must fit its sequence's schedule");
    return warm;
  }
  return Eigen::VectorXd::Zero(size);
}

LimitTerms PlanningTask::limitTerms(const GraspSequence& sequence,
                                    const std::vector<double>& durations) const {
  if (!limits.any()) return {};
  std::string why;
  std::optional<ArmAssignment> arms = assignArms(limits, sequence, nominal, &why);
  // The task reader drops such sequences; a replan's rope may have moved a point out of reach.
  if (!arms) throw InputError("limits.arms", "no arm can execute the grasp sequence on this rope: " + why);
  return {limits, schedule(sequence, durations), std::move(*arms)};
}

namespace {

// The refinement's systems: the coarse search's first, then more of the same draws.
std::vector<RodSystem> refineSystems(const PlanningTask& task) {
  EnsembleOptions refine = task.ensemble;
  if (task.refine_systems > 0) refine.systems = task.refine_systems;
  return makeEnsemble(task.material, task.rope(), refine, EnsemblePurpose::kOptimization);
}

// Validation draw `draw`: the validation stream's systems draw·V … (draw + 1)·V − 1.
std::vector<RodSystem> validationSystems(const PlanningTask& task, int draw) {
  DLOPLAN_ASSERT(task.validation_systems > 0 && draw >= 0, "no validation systems");
  EnsembleOptions held_out = task.ensemble;
  held_out.systems = task.validation_systems;
  const NominalRope rope = task.rope();
  std::vector<RodSystem> systems;
  for (int i = draw * task.validation_systems; i < (draw + 1) * task.validation_systems; ++i)
    systems.push_back(perturbedSystem(task.material, rope, held_out, EnsemblePurpose::kValidation, i));
  return systems;
}

// The robust problem of one sequence over `systems`.
RobustProblem problemOver(const PlanningTask& task, std::vector<RodSystem> systems,
                          const GraspSequence& sequence, const std::vector<double>& durations) {
  return {std::move(systems), task.schedule(sequence, durations),
          Objective(task.weights, task.target, task.schedule_settings.dt), task.dynamics(),
          task.limitTerms(sequence, durations)};
}

}  // namespace

RobustProblem PlanningTask::problem(const GraspSequence& sequence,
                                    const std::vector<double>& durations) const {
  return problemOver(*this, makeEnsemble(material, rope(), ensemble, EnsemblePurpose::kOptimization),
                     sequence, durations);
}

RobustProblem PlanningTask::refineProblem(const GraspSequence& sequence,
                                          const std::vector<double>& durations) const {
  return problemOver(*this, refineSystems(*this), sequence, durations);
}

RobustProblem PlanningTask::validationProblem(const GraspSequence& sequence,
                                              const std::vector<double>& durations, int draw) const {
  return problemOver(*this, validationSystems(*this, draw), sequence, durations);
}

RobustProblem PlanningTask::grownProblem(const GraspSequence& sequence, const std::vector<double>& durations,
                                         int draws) const {
  std::vector<RodSystem> systems = refineSystems(*this);
  for (int d = 0; d < draws; ++d) {
    std::vector<RodSystem> held_out = validationSystems(*this, d);
    std::move(held_out.begin(), held_out.end(), std::back_inserter(systems));
  }
  return problemOver(*this, std::move(systems), sequence, durations);
}

PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback) {
  DLOPLAN_ASSERT(!task.sequences.empty(), "planning needs at least one grasp sequence");
  if (task.model.kind != ModelKind::kFull && options.mppi.iterations > 0) {
    throw InputError("mppi.iterations", "the abstracted model has no coarse search; set it to 0");
  }
  // Under several processes (docs/scaling.md, options.execution.processes) the refinement's
  // derivatives and costs split their systems over them, the coarse search its sequences.
  PlannerSummary summary;
  detail::PlanRun run(task, options, callback, summary);
  if (options.mppi.iterations > 0) {
    // MPPI on every sequence (Algorithm 1's coarse search; the beam and successive halving
    // prune it), then Gauss–Newton from the best MPPI control, or the best screened one.
    const std::vector<int> ranked = detail::coarseSearch(run);
    detail::screenAndRefine(run, ranked);
  } else {
    detail::refineEverySequence(run);  // from a zero control (or the warm starts)
  }
  detail::growEnsemble(run);
  summary.status = terminationOf(run.stopReason());
  if (!summary.complete()) summary.message = message(summary.status);
  collectWarnings(task, options, summary);
  summary.dt = task.schedule_settings.dt;
  summary.total_seconds = run.total.seconds();
  return summary;
}

}  // namespace dloplan
