// plan and replan as requests (include/dloplan/app/requests.hpp).

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "dloplan/app/requests.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/system_memory.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/model/health.hpp"

namespace dloplan {

std::string seedProblem(const std::string& got) {
  return fmt::format("must be a whole number from 0 to {}, got {}", kMaxSeed, got);
}

void PlanRequest::validate() const {
  if (seed && *seed > kMaxSeed) throw InputError("seed", seedProblem(std::to_string(*seed)));
  if (time_limit && !(*time_limit > 0.0)) {
    throw InputError("time_limit", fmt::format("must be a positive number of seconds, got {}", *time_limit));
  }
  if (threads < 0 || threads > 1024) {
    throw InputError("threads", fmt::format("must be between 0 (all cores) and 1024, got {}", threads));
  }
}

PlanningTask planningTask(const Task& task, const PlanRequest& request) {
  if (!request.seed) return task.planningTask();
  Task seeded = task;
  seeded.ensemble.seed = *request.seed;
  return seeded.planningTask();
}

namespace {

using Solve = std::function<PlannerSummary(const PlannerOptions&, const PlannerCallback&)>;
// The options a run uses from the task's (a replan's budget); for the memory estimate.
using Budget = std::function<PlannerOptions(PlannerOptions)>;

// What plan and replan share: the memory check, the stop conditions, the planner's run and the
// plan it leaves.
PlanOutcome solve(const Task& task, const PlanningTask& planning, const PlanRequest& request,
                  const PlanControl& control, const Solve& run, const Budget& budget = {}) {
  request.validate();
  PlannerOptions options = task.plannerOptions(request.threads);
  options.execution.processes = control.processes;
  PlanOutcome out;
  // Refused up front, not killed hours later: the estimate, when it fits in the memory here.
  out.memory = estimatePlanMemory(planning, budget ? budget(options) : options);
  if (const auto available = availableMemoryBytes();
      available && out.memory.bytes > static_cast<double>(*available)) {
    const std::string& field = out.memory.largest().field;
    const InputError error(field, fmt::format("the plan needs about {} of memory ({}), more than the {} "
                                              "available here; lower {}",
                                              formatBytes(out.memory.bytes), out.memory.describe(),
                                              formatBytes(static_cast<double>(*available)), field));
    if (control.task_source.empty()) throw error;
    throw InputError(control.task_source, error.what());
  }
  // The caller's stop flag or the time limit, whichever comes first; the clock starts here.
  options.execution.stop =
      TerminationCondition::interrupt(control.interrupt) ||
      TerminationCondition::timeLimit(request.time_limit.value_or(std::numeric_limits<double>::infinity()));
  PlannerCallback callback;
  if (control.progress)
    callback = [&](const PlannerEvent& e) {
      control.progress(e, planning);
    };
  out.summary = run(options, callback);
  const PlannerSummary& summary = out.summary;
  out.status = summary.status == Termination::kInterrupted ? CommandStatus::kInterrupted
               : summary.complete()                        ? CommandStatus::kDone
                                                           : CommandStatus::kTimeLimit;
  if (!summary.hasResult()) {
    out.error = "stopped before any grasp sequence was searched; no plan";
    if (out.status != CommandStatus::kInterrupted) out.status = CommandStatus::kFailed;
    return out;
  }
  if (!std::isfinite(summary.best().cost)) {
    // Every rollout diverged: there is no plan worth writing (and JSON has no infinity).
    out.error =
        "the rollouts of every sequence diverged (non-finite states); no plan. Check the material, dt "
        "and the grasps";
    out.status = CommandStatus::kFailed;
    return out;
  }
  PlanMemory recorded{out.memory.bytes, std::nullopt};
  if (const auto peak = peakResidentBytes()) recorded.peak_bytes = *peak;
  out.plan = makePlan(summary, planning, request.threads, request.reproducible, recorded);
  // How many processes planned: like the thread count, not part of a reproducible plan, which is
  // the same for any number of them.
  if (!request.reproducible) out.plan->stats->processes = control.processes ? control.processes->size() : 1;
  for (const std::string& line : summary.warnings) out.warnings.push_back("plan: " + line);
  if (!summary.complete()) {
    out.warnings.push_back(summary.message +
                           ": the plan is the best found so far and is marked \"complete\": false");
  }
  return out;
}

}  // namespace

PlanOutcome runPlan(const Task& task, const PlanRequest& request, const PlanControl& control) {
  request.validate();
  const PlanningTask planning = planningTask(task, request);
  return solve(task, planning, request, control,
               [&](const PlannerOptions& options, const PlannerCallback& callback) {
                 return plan(planning, options, callback);
               });
}

void ReplanRequest::validate() const {
  run.validate();
  if (perturbation_std && !EnsembleOptions::kPerturbationStdRange.contains(*perturbation_std)) {
    throw InputError("perturbation_std",
                     fmt::format("must be between 0 and π rad, got {}", *perturbation_std));
  }
}

namespace {

// An earlier frame whose time before gives speeds no rope on a table has (a wrong
// seconds_before, frames of two ropes) would make every rollout diverge.
void checkObservedSpeed(const ObservedRope& observed, const RopeObservation& observation) {
  const Eigen::Matrix2Xd& v = observed.rope.velocity;
  if (v.cols() == 0) return;
  Eigen::Index fastest = 0;
  const double speed = v.colwise().norm().maxCoeff(&fastest);
  if (speed <= kFaultSpeed) return;
  throw InputError(
      "previous",
      fmt::format("mass {} moved {:.3g} mm in seconds_before = {:g} s, {:.3g} m/s; no rope on a table "
                  "moves faster than {:g} m/s: check seconds_before and that both frames are of this "
                  "rope",
                  fastest, 1e3 * speed * observation.seconds_before, observation.seconds_before, speed,
                  kFaultSpeed));
}

}  // namespace

PreparedReplan prepareReplan(const Task& task, const Plan& plan, const ReplanRequest& request) {
  request.validate();
  PreparedReplan out;
  out.request = request;
  out.task = task;
  if (request.run.seed) out.task.ensemble.seed = *request.run.seed;
  const ControlSchedule schedule = plan.schedule(out.task);
  if (request.after < 0 || request.after >= schedule.numSteps()) {
    throw InputError("after",
                     fmt::format("the plan has {} grasp steps, so 0 to {} of them can have run; got {}",
                                 schedule.numSteps(), schedule.numSteps() - 1, request.after));
  }
  const double rope_length = task.rest_length * (task.num_masses - 1);
  checkObservedPoints(request.observation.points, rope_length, "observed");
  if (request.observation.previous) {
    checkObservedPoints(*request.observation.previous, rope_length, "previous");
    if (!(request.observation.seconds_before > 0.0 && request.observation.seconds_before <= 10.0)) {
      throw InputError("previous.seconds_before", "must be a positive number of seconds, at most 10");
    }
  }
  out.observed =
      observeAfterSteps(out.task, schedule, plan.theta, request.after, request.observation, "after");
  checkObservedSpeed(out.observed, request.observation);
  out.remaining = remainingSteps(schedule, plan.theta, request.after);
  if (request.thorough) out.options = ReplanOptions::thorough(out.options);
  out.options.search = request.search;
  if (request.perturbation_std) out.options.perturbation_std = *request.perturbation_std;
  out.original = out.task.planningTask();
  out.next = replanningTask(out.original, out.observed.rope, out.remaining, out.options);
  // The task of the observed rope: what simulate, evaluate and render need for the new plan.
  out.observed_task = out.task;
  out.observed_task.initial = out.observed.rope.shape;
  out.observed_task.nominal = out.observed.rope.shape;
  out.observed_task.rest = out.observed.rope.restShape();
  out.stats = ReplanStats{request.after,
                          request.search,
                          out.observed.flipped,
                          request.observation.previous ? "from the earlier frame" : "at rest",
                          out.observed.rms_to_expected,
                          out.next.ensemble.perturbation_std,
                          out.next.schedule_settings.dt,
                          std::max(out.next.ensemble.systems, out.next.refine_systems),
                          out.next.ensemble.restStd()};
  return out;
}

PlanOutcome runReplan(const PreparedReplan& prepared, const PlanControl& control) {
  PlanOutcome out = solve(
      prepared.task, prepared.next, prepared.request.run, control,
      [&](const PlannerOptions& options, const PlannerCallback& callback) {
        return replan(prepared.original, prepared.observed.rope, prepared.remaining, prepared.options,
                      options, callback);
      },
      [&](PlannerOptions options) {
        return replanPlannerOptions(std::move(options), prepared.remaining, prepared.options);
      });
  if (out.plan) {
    out.plan->stats->replan = prepared.stats;
    out.plan->stats->replan->dt = out.summary.dt;  // the task's when the replan's step failed
  }
  return out;
}

}  // namespace dloplan
