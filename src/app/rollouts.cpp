// simulate, evaluate and export as requests (include/dloplan/app/requests.hpp): the plan rolled
// out on the nominal rope or on new perturbed ones.

#include <fmt/format.h>

#include <cmath>
#include <utility>

#include "dloplan/app/requests.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/evaluation.hpp"
#include "dloplan/problem/limits.hpp"

namespace dloplan {

namespace {

// What a rollout that left the model's range (torn, folded, diverged...) did, as warnings.
void addHealth(const RolloutHealth& health, double dt, const std::string& what,
               std::vector<std::string>& to) {
  for (const std::string& line : health.describe(dt)) to.push_back(what + ": " + line);
}

}  // namespace

void SimulateRequest::validate() const {
  if (every < 1) throw InputError("every", fmt::format("must be at least 1, got {}", every));
}

SimulateOutcome runSimulate(const Task& task, const Plan& plan, const SimulateRequest& request) {
  request.validate();
  const ControlSchedule schedule = plan.schedule(task);
  const RodSystem system = nominalSystem(task.material, task.rope());
  SimulateOutcome out;
  out.trajectory =
      recordTrajectory(task.dynamics(), system.rod, system.initial, schedule, plan.theta, request.every);
  addHealth(out.trajectory.health, task.schedule_settings.dt, "simulate", out.warnings);
  if (out.trajectory.diverged) {
    // The frames up to the last finite one are still the result: they show where it went wrong.
    out.status = CommandStatus::kFailed;
    out.warnings.push_back(
        fmt::format("simulate: the trajectory stops at its last finite frame, t = {:.3f} s",
                    out.trajectory.frames.back().time));
  }
  return out;
}

void EvaluateRequest::validate() const {
  if (systems < 1 || systems > 100000) {
    throw InputError("systems", fmt::format("must be between 1 and 100000, got {}", systems));
  }
  if (seed && *seed > kMaxSeed) throw InputError("seed", seedProblem(std::to_string(*seed)));
  for (const auto& [field, value] : {std::pair{"perturbation_std", perturbation_std},
                                     std::pair{"rest_perturbation_std", rest_perturbation_std}}) {
    if (value && !EnsembleOptions::kPerturbationStdRange.contains(*value))
      throw InputError(field, fmt::format("must be between 0 and π rad, got {}", *value));
  }
  if (material_std && !EnsembleOptions::kMaterialStdRange.contains(*material_std)) {
    throw InputError("material_std", fmt::format("must be between 0 and 2, got {}", *material_std));
  }
  if (!placement.empty()) (void)readPlacement(placement, "placement");
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    throw InputError("tolerance", fmt::format("must be a positive distance in m, got {}", tolerance));
  }
  if (threads < 0 || threads > 1024) {
    throw InputError("threads", fmt::format("must be between 0 (all cores) and 1024, got {}", threads));
  }
}

EvaluateOutcome runEvaluate(const Task& task, const Plan& plan, const EvaluateRequest& request) {
  request.validate();
  const ControlSchedule schedule = plan.schedule(task);
  EvaluateOutcome out;
  EvaluationReport& report = out.report;
  report.dt = task.schedule_settings.dt;
  EvaluationOptions& options = report.options;
  options.systems = task.ensemble;
  options.systems.systems = request.systems;
  if (request.seed) options.systems.seed = *request.seed;
  if (request.perturbation_std) options.systems.perturbation_std = *request.perturbation_std;
  if (request.rest_perturbation_std) options.systems.rest_perturbation_std = *request.rest_perturbation_std;
  if (request.material_std)
    options.systems.bending_std = options.systems.friction_std = *request.material_std;
  if (!request.placement.empty()) options.systems.placement = readPlacement(request.placement, "placement");
  options.tolerance = request.tolerance;
  options.threads = request.threads;
  const Dynamics dynamics = task.dynamics();
  report.result = evaluateControl(dynamics, task.material, task.rope(), task.target, task.weights.goal,
                                  schedule, plan.theta, options);
  const EvaluationResult& r = report.result;
  addHealth(r.health, task.schedule_settings.dt, fmt::format("evaluate (worst of {} systems)", r.systems),
            out.warnings);
  if (r.diverged == r.systems) {
    out.status = CommandStatus::kFailed;
    out.error = fmt::format(
        "the rollouts of all {} systems diverged (non-finite states); nothing written. Check the plan, the "
        "material and dt",
        r.systems);
    return out;
  }
  if (request.sweep) {
    report.sweep = evaluateSweep(dynamics, task.material, task.rope(), task.target, task.weights.goal,
                                 schedule, plan.theta, options, kDefaultSweep);
  }
  return out;
}

void ExportRequest::validate() const {
  if (!std::isfinite(rate) || !(rate > 0.0)) {
    throw InputError("rate", fmt::format("must be a positive number of samples per second, got {}", rate));
  }
}

ExportOutcome runExport(const Task& task, const Plan& plan, const ExportRequest& request) {
  request.validate();
  const ControlSchedule schedule = plan.schedule(task);
  const RodSystem system = nominalSystem(task.material, task.rope());
  const Dynamics integrator = task.dynamics();
  ExportOutcome out;
  out.exported =
      exportGrippers(integrator, system.rod, system.initial, schedule, plan.theta, request.rate, "rate");
  addHealth(out.exported.health, task.schedule_settings.dt, "export", out.warnings);
  if (out.exported.diverged) {
    // A robot must never get a motion the model could not follow.
    out.status = CommandStatus::kFailed;
    out.error =
        "the rollout diverged (positions became non-finite); no gripper trajectories written. Check the "
        "plan, "
        "the material and dt";
    return out;
  }
  if (task.limits.any()) {
    const std::vector<LimitViolation> violations = checkLimits(
        integrator, system.rod, system.initial, schedule, plan.theta, task.limits, plan.armAssignment(task));
    for (std::string& line : limitWarnings(violations, task.limits)) out.warnings.push_back(std::move(line));
  }
  return out;
}

}  // namespace dloplan
