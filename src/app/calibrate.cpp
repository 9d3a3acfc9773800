// calibrate as a request (include/dloplan/app/requests.hpp).

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "dloplan/app/requests.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/io/observation.hpp"

namespace dloplan {

namespace {

std::vector<RodParameter> parametersOf(const std::vector<std::string>& names) {
  std::vector<RodParameter> parameters;
  for (const std::string& name : names) {
    const auto parameter = rodParameterFromString(name);
    if (!parameter) {
      throw InputError("fit",
                       fmt::format("unknown rod parameter \"{}\"; choose from bending_stiffness, friction, "
                                   "stretch_stiffness, friction_smoothing, mass, bending_damping, "
                                   "stretch_damping",
                                   name));
    }
    parameters.push_back(*parameter);
  }
  if (parameters.empty()) throw InputError("fit", "names no parameter");
  return parameters;
}

// The fit's options from the request: CalibrationOptions::isValid holds their ranges.
CalibrationOptions optionsOf(const CalibrateRequest& request) {
  CalibrationOptions options;
  options.noise = request.noise;
  options.parameters = parametersOf(request.fit);
  if (std::string error; !options.isValid(&error)) {
    const std::size_t colon = error.find(": ");
    throw InputError(error.substr(0, colon), error.substr(colon + 2));
  }
  return options;
}

}  // namespace

void CalibrateRequest::validate() const {
  if (trials.empty()) throw InputError("trials", "give at least one trial file");
  (void)optionsOf(*this);
  if (time_limit && !(*time_limit > 0.0)) {
    throw InputError("time_limit", fmt::format("must be a positive number of seconds, got {}", *time_limit));
  }
}

CalibrateOutcome runCalibrate(const Task& task, const CalibrateRequest& request,
                              const std::atomic<bool>* interrupt) {
  request.validate();
  if (task.model.kind != ModelKind::kFull) {
    throw InputError("model", "calibration fits the full model's rod; remove \"model\": \"abstracted\"");
  }
  const CalibrationOptions options = optionsOf(request);
  for (std::size_t k = 0; k < options.parameters.size(); ++k) {
    if (!(valueOf(task.material, options.parameters[k]) > 0.0)) {
      throw InputError("fit", fmt::format("{} is 0 in the task; give rod.{} a positive starting value (it is "
                                          "fitted by its logarithm)",
                                          request.fit[k], request.fit[k]));
    }
  }
  CalibrateOutcome out;
  std::vector<CalibrationTrial> trials;
  for (const std::string& path : request.trials) {
    TrialFile file = [&] {
      try {
        return loadTrial(path, task);
      } catch (const InputError& e) {  // named with the file
        if (e.field() == path) throw;
        throw InputError(path, e.what());
      }
    }();
    out.flipped.push_back(file.flipped);
    trials.push_back(std::move(file.trial));
  }
  // The interrupt flag or the time limit, whichever comes first; the clock starts here.
  Execution execution;
  execution.stop =
      TerminationCondition::interrupt(interrupt) ||
      TerminationCondition::timeLimit(request.time_limit.value_or(std::numeric_limits<double>::infinity()));
  out.summary = calibrate(task.material, task.schedule_settings.dt, trials, options, execution);
  if (!out.summary.complete) {
    out.status = out.summary.termination == Termination::kInterrupted ? CommandStatus::kInterrupted
                                                                      : CommandStatus::kTimeLimit;
    out.warnings.push_back(
        fmt::format("calibrate: {}: the fit is the one found so far and is marked "
                    "\"complete\": false",
                    toString(out.summary.termination)));
  }
  return out;
}

}  // namespace dloplan
