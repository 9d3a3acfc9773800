#include "dloplan/io/observation.hpp"

#include <fmt/format.h>

#include <cmath>
#include <optional>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "json_reader.hpp"

namespace dloplan {

namespace {

constexpr double kSameRope = 0.1;  // as the task's rest: lengths further apart are another rope

Eigen::Matrix2Xd readObservedPoints(detail::ObjectReader& reader, const char* key, const std::string& prefix,
                                    double rope_length) {
  const std::string field = prefix + key;
  Eigen::Matrix2Xd points = detail::readPolyline(reader.find(key), field);
  checkObservedPoints(points, rope_length, field);
  return points;
}

// What `dloplan observe` writes beside the positions (docs/files.md): read as it is, informational.
void acceptCameraFields(detail::ObjectReader& reader) {
  for (const char* key : {"pixels", "length", "occluded", "crossings", "end", "end_margin", "width_px"})
    (void)reader.find(key);
}

}  // namespace

void checkObservedPoints(const Eigen::Matrix2Xd& points, double rope_length, const std::string& field) {
  DLOPLAN_ASSERT(rope_length > 0.0, "the rope needs a length");
  if (!points.allFinite()) throw InputError(field, "must hold finite numbers");
  if (points.cols() < kMinObservedPoints) {
    throw InputError(field, fmt::format("has {} points; at least {} are needed to describe the rope's shape",
                                        points.cols(), kMinObservedPoints));
  }
  const double length = arcLength(points);
  const double off = length / rope_length - 1.0;
  if (std::abs(off) > kSameRope) {
    throw InputError(field, fmt::format("is {:.4g} m long, the rope {:.4g} m ({:+.0f} %): more than {:.0f} % "
                                        "off, so not this rope (or not all of it)",
                                        length, rope_length, 100.0 * off, 100.0 * kSameRope));
  }
}

ObservedRope observeAfterSteps(const Task& task, const ControlSchedule& schedule,
                               const Eigen::VectorXd& theta, int after, const RopeObservation& observation,
                               const std::string& after_field) {
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const RodState expected = stateAfterSteps(task.dynamics(), nominal, schedule, theta, after);
  ObservedRope observed = observeRope(observation, expected.x, task.rope().restShape(), task.rest_length);
  if (after == 0) {
    // Before the first step the rope lies at rest, and the camera saw the shape it rests in
    // (a refined plan for a newly calibrated material, or a rope laid out again).
    if (observation.previous)
      throw InputError(after_field, "0: the rope is at rest before the first step; drop \"previous\"");
    observed.rope = NominalRope(observed.rope.shape);
  }
  return observed;
}

RopeObservation parseObservation(std::string_view json_text, double rope_length) {
  DLOPLAN_ASSERT(rope_length > 0.0, "the rope needs a length");
  const detail::json root = detail::parseJson(json_text);
  detail::ObjectReader top(root, "");
  RopeObservation observation;
  observation.points = readObservedPoints(top, "positions", "", rope_length);
  if (const detail::json* previous = top.find("previous")) {
    detail::ObjectReader earlier(*previous, "previous");
    observation.previous = readObservedPoints(earlier, "positions", "previous.", rope_length);
    if (earlier.find("seconds_before") == nullptr) {
      throw InputError("previous.seconds_before",
                       "is required: how long before `positions` the frame was taken (s)");
    }
    observation.seconds_before = earlier.number("seconds_before", 0.0, 0.0, 10.0);
    if (!(observation.seconds_before > 0.0)) {
      throw InputError("previous.seconds_before", "must be a positive number of seconds, at most 10");
    }
    earlier.finish();
  }
  acceptCameraFields(top);
  top.finish();
  return observation;
}

RopeObservation loadObservation(const std::filesystem::path& path, double rope_length) {
  return parseObservation(readFile(path, path.string()), rope_length);
}

TrialFile parseTrial(std::string_view json_text, const Task& task) {
  const detail::json root = detail::parseJson(json_text);
  detail::ObjectReader top(root, "");
  const int n = task.num_masses;
  const double rope_length = task.rest_length * (n - 1);
  const Eigen::Matrix2Xd initial_points = readObservedPoints(top, "initial", "", rope_length);
  const Eigen::Matrix2Xd initial = nominalShape(asPoints(initial_points, n), task.rest_length);

  const detail::json* plan_value = top.find("plan");
  if (plan_value == nullptr) throw InputError("plan", "is required: the plan the robot ran (a plan object)");
  Plan plan;
  std::optional<ControlSchedule> schedule;
  try {
    plan = parsePlan(plan_value->dump());
    schedule.emplace(plan.schedule(task));
  } catch (const InputError& e) {
    const std::string what = e.what();
    throw InputError(e.field().empty() ? std::string("plan") : "plan." + e.field(),
                     e.field().empty() ? what : what.substr(e.field().size() + 2));
  }
  TrialFile out{{initial, *schedule, plan.theta, {}}, 0};

  const detail::json* observed = top.find("observed");
  if (observed == nullptr) {
    throw InputError("observed",
                     "is required: the camera's frames [{\"time\": t, \"positions\": [...]}, ...]");
  }
  if (!observed->is_array() || observed->empty()) {
    throw InputError("observed",
                     "must be a non-empty list of frames {\"time\": t, \"positions\": [...]}, got " +
                         detail::describe(*observed));
  }
  top.finish();
  Eigen::Matrix2Xd previous = initial;
  int last_step = -1;
  for (std::size_t f = 0; f < observed->size(); ++f) {
    const std::string name = fmt::format("observed[{}]", f);
    detail::ObjectReader frame((*observed)[f], name);
    if (frame.find("time") == nullptr)
      throw InputError(name + ".time", "is required: s since the trial began");
    const double time = frame.number("time", 0.0, 0.0, schedule->finalTime() * (1.0 + 1e-9));
    const double steps = time / task.schedule_settings.dt;
    const auto step = static_cast<int>(std::lround(steps));
    if (std::abs(steps - step) > 1e-6) {
      throw InputError(name + ".time", fmt::format("{:g} s is not a whole number of time steps (dt {:g} s)",
                                                   time, task.schedule_settings.dt));
    }
    if (step <= last_step) throw InputError(name + ".time", "frames must come in increasing time");
    last_step = step;
    Eigen::Matrix2Xd positions = asPoints(readObservedPoints(frame, "positions", name + ".", rope_length), n);
    acceptCameraFields(frame);
    frame.finish();
    const Eigen::Matrix2Xd reversed = positions.rowwise().reverse();
    if ((reversed - previous).squaredNorm() < (positions - previous).squaredNorm()) {
      positions = reversed;
      ++out.flipped;
    }
    previous = positions;
    out.trial.frames.push_back({step, std::move(positions)});
  }
  return out;
}

TrialFile loadTrial(const std::filesystem::path& path, const Task& task) {
  return parseTrial(readFile(path, path.string()), task);
}

std::string calibrationToJson(const CalibrationSummary& summary,
                              const std::vector<std::string>& trial_names) {
  using detail::json;
  const RodMaterial& m = summary.material;
  const json rod = {{"mass", m.mass},
                    {"stretch_stiffness", m.stretch_stiffness},
                    {"bending_stiffness", m.bending_stiffness},
                    {"friction", m.friction},
                    {"friction_smoothing", m.friction_smoothing},
                    {"bending_damping", m.bending_damping},
                    {"stretch_damping", m.stretch_damping}};
  json std_json = json::object();
  json start = json::object();
  json identifiable = json::object();
  json estimate = json::object();
  json reason = json::object();
  json names = json::array();
  for (const CalibrationSummary::Parameter& p : summary.parameters) {
    const char* name = toString(p.parameter);
    names.push_back(name);
    // 1σ, relative; null when the trials cannot bound it (JSON has no infinity).
    std_json[name] = std::isfinite(p.relative_std) ? json(p.relative_std) : json(nullptr);
    start[name] = p.start;
    identifiable[name] = p.identifiable;
    estimate[name] = p.estimate;
    if (!p.identifiable) reason[name] = p.reason;
  }
  json correlation = json::array();
  for (Eigen::Index a = 0; a < summary.correlation.rows(); ++a) {
    json row = json::array();
    for (Eigen::Index b = 0; b < summary.correlation.cols(); ++b) {
      const double c = summary.correlation(a, b);
      row.push_back(std::isfinite(c) ? json(c) : json(nullptr));
    }
    correlation.push_back(row);
  }
  json trials = json::array();
  for (std::size_t t = 0; t < summary.trial_rms.size(); ++t) {
    trials.push_back({{"trial", t < trial_names.size() ? trial_names[t] : std::to_string(t)},
                      {"residual_rms", summary.trial_rms[t]}});
  }
  const json out = {{"rod", rod},
                    {"fitted", names},
                    {"start", start},
                    {"std", std_json},
                    {"identifiable", identifiable},
                    {"estimate", estimate},
                    {"not_identifiable_because", reason},
                    {"correlation", correlation},
                    {"residual_rms", summary.residual_rms},
                    {"trials", trials},
                    {"iterations", summary.iterations},
                    {"costs", summary.costs},
                    {"termination", toString(summary.termination)},
                    {"message", summary.message},
                    {"complete", summary.complete},
                    {"seconds", summary.seconds}};
  return out.dump(2) + "\n";
}

}  // namespace dloplan
