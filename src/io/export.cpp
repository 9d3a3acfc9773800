#include "dloplan/io/export.hpp"
#include "dloplan/io/atomic_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>

#include "dloplan/common/error.hpp"
#include "dloplan/control/gripper_path.hpp"

namespace dloplan {

namespace {

// t · dt without the rounding noise of the product (0.037, not 0.037000000000000005).
double cleanTime(int t, double dt) {
  return std::stod(fmt::format("{:.15g}", t * dt));
}

const char* eventName(GripperSample::Event event) {
  switch (event) {
    case GripperSample::Event::kNone:
      return "";
    case GripperSample::Event::kGrasp:
      return "grasp";
    case GripperSample::Event::kRelease:
      return "release";
  }
  return "";
}

}  // namespace

GripperExport exportGrippers(const Dynamics& integrator, const Rod& rod, const RodState& initial,
                             const ControlSchedule& schedule, const Eigen::VectorXd& theta, double rate,
                             const std::string& rate_field) {
  const double dt = schedule.dt();
  const double max_rate = 1.0 / dt;
  if (!std::isfinite(rate) || !(rate > 0.0)) {
    throw InputError(rate_field,
                     fmt::format("must be a positive number of samples per second, got {}", rate));
  }
  if (rate > max_rate * (1.0 + 1e-9)) {
    throw InputError(rate_field, fmt::format("{:g} Hz is faster than the simulation: at most 1/dt = {:g} Hz",
                                             rate, max_rate));
  }
  // Sample j falls on the simulation step nearest to j / rate; at most one per step.
  const double steps_per_sample = std::max(1.0, 1.0 / (rate * dt));
  const auto sampleStep = [&](long long j) {
    return std::llround(static_cast<double>(j) * steps_per_sample);
  };

  GripperExport out;
  out.rate = rate;
  out.dt = dt;
  out.final_time = cleanTime(schedule.numTimeSteps(), dt);
  for (int k = 0; k < schedule.numSteps(); ++k) {
    for (int g = 0; g < schedule.numGrippers(k); ++g) {
      GripperMotion m;
      m.step = k;
      m.gripper = g;
      m.point = schedule.sequence()[static_cast<std::size_t>(k)].points[static_cast<std::size_t>(g)];
      m.grasp_time = cleanTime(schedule.stepStart(k), dt);
      m.release_time = cleanTime(schedule.stepStart(k + 1), dt);
      out.grippers.push_back(std::move(m));
    }
  }
  // The index of each step's first gripper in out.grippers, and the next sample of each step.
  std::vector<std::size_t> first(static_cast<std::size_t>(schedule.numSteps()) + 1, 0);
  for (int k = 0; k < schedule.numSteps(); ++k)
    first[static_cast<std::size_t>(k) + 1] =
        first[static_cast<std::size_t>(k)] + static_cast<std::size_t>(schedule.numGrippers(k));
  std::vector<long long> next_sample(static_cast<std::size_t>(schedule.numSteps()), 0);
  for (int k = 0; k < schedule.numSteps(); ++k) {
    const int t0 = schedule.stepStart(k);
    long long j = static_cast<long long>(std::floor(t0 / steps_per_sample));
    while (j > 0 && sampleStep(j - 1) >= t0) --j;
    while (sampleStep(j) < t0) ++j;
    next_sample[static_cast<std::size_t>(k)] = j;
  }

  out.diverged = walkGrippers(
      integrator, rod, initial, schedule, theta,
      [&](const GripperVisit& v) {
        long long& j = next_sample[static_cast<std::size_t>(v.step)];
        const bool on_grid = sampleStep(j) == v.t;
        if (!on_grid && !v.grasp && !v.release) return;
        GripperSample s;
        s.time = cleanTime(v.t, dt);
        s.time_step = v.t;
        s.event = v.grasp ? GripperSample::Event::kGrasp
                          : (v.release ? GripperSample::Event::kRelease : GripperSample::Event::kNone);
        s.position = v.position;
        s.theta = v.theta;
        out.grippers[first[static_cast<std::size_t>(v.step)] + static_cast<std::size_t>(v.gripper)]
            .samples.push_back(s);
        // Every gripper of the step sees the same instants; the last one moves the grid on.
        if (on_grid && v.gripper + 1 == schedule.numGrippers(v.step)) ++j;
      },
      &out.health);
  ;
  return out;
}

ExportFormat exportFormatFor(const std::filesystem::path& path, const std::string& field) {
  const std::string ext = lowercaseExtension(path);
  if (ext == ".csv") return ExportFormat::kCsv;
  if (ext == ".json") return ExportFormat::kJson;
  throw InputError(field, fmt::format("{}: unknown export format \"{}\"; use .csv or .json", path.string(),
                                      ext.empty() ? "(no extension)" : ext));
}

std::string exportToCsv(const GripperExport& exported) {
  struct Row {
    const GripperMotion* motion;
    const GripperSample* sample;
  };
  std::vector<Row> rows;
  for (const GripperMotion& m : exported.grippers) {
    for (const GripperSample& s : m.samples) rows.push_back({&m, &s});
  }
  // Motions are in (step, gripper) order already; a stable sort by time keeps it within a time.
  std::stable_sort(rows.begin(), rows.end(),
                   [](const Row& a, const Row& b) { return a.sample->time_step < b.sample->time_step; });
  std::string out = "time,gripper,step,point,event,x,y,theta\n";
  for (const Row& r : rows) {
    out += fmt::format("{},{},{},{},{},{},{},{}\n", r.sample->time, r.motion->gripper, r.motion->step,
                       r.motion->point, eventName(r.sample->event), r.sample->position.x(),
                       r.sample->position.y(), r.sample->theta);
  }
  return out;
}

std::string exportToJson(const GripperExport& exported) {
  using nlohmann::json;
  json grippers = json::array();
  json events = json::array();
  for (const GripperMotion& m : exported.grippers) {
    json samples = json::array();
    for (const GripperSample& s : m.samples) {
      samples.push_back({{"time", s.time}, {"x", s.position.x()}, {"y", s.position.y()}, {"theta", s.theta}});
      if (s.event != GripperSample::Event::kNone) {
        events.push_back({{"time", s.time},
                          {"event", eventName(s.event)},
                          {"step", m.step},
                          {"gripper", m.gripper},
                          {"point", m.point}});
      }
    }
    grippers.push_back({{"step", m.step},
                        {"gripper", m.gripper},
                        {"point", m.point},
                        {"grasp_time", m.grasp_time},
                        {"release_time", m.release_time},
                        {"samples", std::move(samples)}});
  }
  std::stable_sort(events.begin(), events.end(), [](const json& a, const json& b) {
    return a["time"].get<double>() < b["time"].get<double>();
  });
  const json root = {{"format", "dloplan-grippers"},
                     {"version", 1},
                     {"units", {{"time", "s"}, {"position", "m"}, {"angle", "rad"}}},
                     {"frame", "task"},
                     {"rate", exported.rate},
                     {"dt", exported.dt},
                     {"final_time", exported.final_time},
                     {"grippers", std::move(grippers)},
                     {"events", std::move(events)}};
  return root.dump(1) + "\n";
}

}  // namespace dloplan
