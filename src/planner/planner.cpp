#include "dloplan/planner/planner.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>
#include <vector>

#include "common/distributed.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/control/rollout.hpp"
#include "planner/coarse_search.hpp"
#include "planner/plan_run.hpp"
#include "planner/refinement.hpp"

namespace dloplan {

const char* toString(PlannerStatus status) {
  return status == PlannerStatus::kComplete ? "complete" : toString(static_cast<StopReason>(status));
}

namespace {

// PlannerSummary::message of a plan that did not run to the end.
std::string message(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kIterationLimit:
      return "iteration limit reached";
    case PlannerStatus::kTimeLimit:
      return "time limit reached";
    case PlannerStatus::kInterrupted:
      return "interrupted";
    case PlannerStatus::kComplete:
      break;
  }
  return "complete";
}

// What the optimizers stepped around (diverged samples and trials) and whether the chosen
// control itself leaves the model's range on the nominal rope.
void collectWarnings(const PlanningTask& task, PlannerSummary& summary) {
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
  const SequenceOutcome& best = summary.best();
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  RolloutHealth health;
  (void)simulateRollout(task.dynamics(), nominal.rod, nominal.initial, task.schedule(best.sequence),
                        best.theta, {}, &health);
  for (const std::string& line : health.describe(task.dt)) {
    summary.warnings.push_back(fmt::format("the chosen plan on the nominal rope: {}", line));
  }
  if (task.limits.any()) {
    summary.arms = task.limitTerms(best.sequence).assignment();
    summary.limit_violations =
        checkLimits(task.dynamics(), nominal.rod, nominal.initial, task.schedule(best.sequence), best.theta,
                    task.limits, summary.arms);
    summary.limit_excess = largestExcess(summary.limit_violations, task.limits);
    for (const std::string& line : limitWarnings(summary.limit_violations, task.limits))
      summary.warnings.push_back(fmt::format("the chosen plan breaks a limit: {}", line));
  }
}

}  // namespace

Eigen::VectorXd PlanningTask::startingControl(int index) const {
  const int size = schedule(sequences.at(static_cast<std::size_t>(index))).parameterCount();
  if (static_cast<std::size_t>(index) < warm_starts.size() &&
      warm_starts[static_cast<std::size_t>(index)].size() != 0) {
    const Eigen::VectorXd& warm = warm_starts[static_cast<std::size_t>(index)];
    DLOPLAN_ASSERT(warm.size() == size, "a warm start must fit its sequence's schedule");
    return warm;
  }
  return Eigen::VectorXd::Zero(size);
}

LimitTerms PlanningTask::limitTerms(const GraspSequence& sequence) const {
  if (!limits.any()) return {};
  std::string why;
  std::optional<ArmAssignment> arms = assignArms(limits, sequence, nominal, &why);
  // The task reader drops such sequences; a replan's rope may have moved a point out of reach.
  if (!arms) throw InputError("limits.arms", "no arm can execute the grasp sequence on this rope: " + why);
  return {limits, schedule(sequence), std::move(*arms)};
}

RobustProblem PlanningTask::problem(const GraspSequence& sequence) const {
  return {makeEnsemble(material, rope(), ensemble, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

RobustProblem PlanningTask::refineProblem(const GraspSequence& sequence) const {
  EnsembleOptions refine = ensemble;
  if (refine_systems > 0) refine.systems = refine_systems;
  return {makeEnsemble(material, rope(), refine, EnsemblePurpose::kOptimization), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

RobustProblem PlanningTask::validationProblem(const GraspSequence& sequence) const {
  DLOPLAN_ASSERT(validation_systems > 0, "no validation systems");
  EnsembleOptions held_out = ensemble;
  held_out.systems = validation_systems;
  return {makeEnsemble(material, rope(), held_out, EnsemblePurpose::kValidation), schedule(sequence),
          Objective(weights, target, dt), dynamics(), limitTerms(sequence)};
}

PlannerSummary plan(const PlanningTask& task, const PlannerOptions& options,
                    const PlannerCallback& callback) {
  DLOPLAN_ASSERT(!task.sequences.empty(), "planning needs at least one grasp sequence");
  if (task.model.kind != ModelKind::kFull && options.mppi.iterations > 0) {
    throw InputError("mppi.iterations", "the abstracted model has no coarse search; set it to 0");
  }
  // Under several processes (docs/scaling.md) the refinement's derivatives and costs split
  // their systems over them (detail::CollectiveScope), the coarse search its sequences.
  const detail::CollectiveScope collective(options.processes);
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
  summary.status = static_cast<PlannerStatus>(run.stopReason());  // the same values
  if (!summary.complete()) summary.message = message(summary.status);
  collectWarnings(task, summary);
  summary.total_seconds = run.total.seconds();
  return summary;
}

}  // namespace dloplan
