// calibrate as a request (include/dloplan/app/requests.hpp).

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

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
    if (std::find(parameters.begin(), parameters.end(), *parameter) != parameters.end()) {
      throw InputError("fit", fmt::format("{} is named twice", name));
    }
    parameters.push_back(*parameter);
  }
  if (parameters.empty()) throw InputError("fit", "names no parameter");
  return parameters;
}

}  // namespace

void CalibrateRequest::validate() const {
  if (trials.empty()) throw InputError("trials", "give at least one trial file");
  (void)parametersOf(fit);
  if (!(noise > 0.0 && noise < 1.0)) {
    throw InputError("noise", fmt::format("must be a positive number of metres below 1, got {}", noise));
  }
}

CalibrateOutcome runCalibrate(const Task& task, const CalibrateRequest& request) {
  request.validate();
  if (task.model.kind != ModelKind::kFull) {
    throw InputError("model", "calibration fits the full model's rod; remove \"model\": \"abstracted\"");
  }
  CalibrationOptions options;
  options.noise = request.noise;
  options.parameters = parametersOf(request.fit);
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
  out.summary = calibrate(task.material, task.dt, trials, options);
  return out;
}

}  // namespace dloplan
