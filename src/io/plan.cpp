#include "dloplan/io/plan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "common/threads.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/task.hpp"
#include "json_reader.hpp"

namespace dloplan {

namespace {
using detail::json;
constexpr int kMaxPoint = 100000;
}  // namespace

namespace {

json costTermsJson(const CostTerms& t) {
  json out = {{"total", t.total()},     {"goal", t.goal},
              {"velocity", t.velocity}, {"acceleration", t.acceleration},
              {"control", t.control},   {"fold", t.fold}};
  if (t.limits != 0.0) out["limits"] = t.limits;  // only a task with limits has the term
  return out;
}

json sequenceJson(const GraspSequence& sequence) {
  json out = json::array();
  for (const GraspStep& step : sequence) out.push_back(step.points);
  return out;
}

json refineJson(const GaussNewtonSummary& s) {
  json iterations = json::array();
  for (const GaussNewtonIteration& it : s.iterations) {
    iterations.push_back({{"iteration", it.iteration},
                          {"cost", it.cost},
                          {"gradient_norm", it.gradient_norm},
                          {"step_norm", it.step_norm},
                          {"damping", it.damping},
                          {"trials", it.trials},
                          {"seconds", it.seconds}});
  }
  return {{"termination", toString(s.termination)},
          {"message", s.message},
          {"initial_cost", s.initial_cost},
          {"final_cost", s.final_cost},
          {"final_gradient_norm", s.final_gradient_norm},
          {"terms", costTermsJson(s.final_terms)},
          {"seconds", s.total_seconds},
          {"derivative_seconds", s.derivative_seconds},
          {"trial_seconds", s.trial_seconds},
          {"trials", s.trials},
          {"diverged_trials", s.diverged_trials},
          {"iterations", std::move(iterations)}};
}

}  // namespace

namespace {

// Wall-clock times and the thread count are the only things in a plan that depend on more
// than the task and the seed.
void dropTimings(json& value) {
  if (value.is_array()) {
    for (json& v : value) dropTimings(v);
  } else if (value.is_object()) {
    value.erase("threads");
    for (auto it = value.begin(); it != value.end(); ++it) {
      const std::string& key = it.key();
      if (key.size() >= 7 && key.compare(key.size() - 7, 7, "seconds") == 0) {
        it.value() = nullptr;
      } else {
        dropTimings(it.value());
      }
    }
  }
}

}  // namespace

Plan makePlan(const PlannerSummary& summary, const PlanningTask& task, int threads, bool reproducible,
              const PlanMemory& memory) {
  const SequenceOutcome& best = summary.best();
  Plan plan;
  plan.sequence = best.sequence;
  plan.duration = task.duration;
  plan.pieces = task.pieces;
  plan.settle = task.settle;
  plan.theta = best.theta;
  plan.complete = summary.complete;
  for (const auto& step : summary.arms.arms) {
    std::vector<std::string> names;
    for (std::size_t g = 0; g < best.sequence[plan.arms.size()].points.size(); ++g)
      names.push_back(task.limits.arms[static_cast<std::size_t>(step[g])].name);
    plan.arms.push_back(std::move(names));
  }
  json sequences = json::array();
  for (std::size_t index = 0; index < summary.sequences.size(); ++index) {
    const SequenceOutcome& o = summary.sequences[index];
    if (!o.coarse && !o.refined) continue;  // never reached (an interrupted search)
    json entry = {{"index", index},
                  {"sequence", sequenceJson(o.sequence)},
                  {"initial_cost", o.initial_cost},
                  {"cost", o.cost}};
    if (o.coarse) {
      entry["mppi"] = {{"initial_cost", o.mppi.initial_cost},
                       {"final_cost", o.mppi.final_cost},
                       {"seconds", o.mppi.seconds},
                       {"mass_steps", o.mppi.mass_steps},
                       {"best_cost", o.mppi.best_cost},
                       {"mean_cost", o.mppi.mean_cost},
                       {"effective_samples", o.mppi.effective_samples},
                       {"samples", o.mppi.samples},
                       {"diverged", o.mppi.diverged}};
    }
    if (o.refined) entry["refine"] = refineJson(o.refine);
    if (std::isfinite(o.validation_cost)) entry["validation_cost"] = o.validation_cost;
    if (o.validation_costs.size() > 1) {
      entry["validation"] = {{"costs", o.validation_costs}, {"kept_iteration", o.kept_iteration}};
    }
    sequences.push_back(std::move(entry));
  }
  json stats = {{"cost", best.cost},
                {"coarse_cost", best.coarse ? json(best.mppi.final_cost) : json(nullptr)},
                {"terms", best.refined ? costTermsJson(best.refine.final_terms) : json(nullptr)},
                {"chosen", summary.chosen},
                {"coarse_seconds", summary.coarse_seconds},
                {"refine_seconds", summary.refine_seconds},
                {"total_seconds", summary.total_seconds},
                {"rollout_mass_steps", summary.rollout_mass_steps},
                {"threads", resolveThreads(threads)},
                {"seed", task.ensemble.seed},
                {"systems", task.ensemble.systems},
                {"refine_systems", task.refine_systems > 0 ? task.refine_systems : task.ensemble.systems},
                {"validation_systems", task.validation_systems},
                {"version", DLOPLAN_VERSION},
                {"warnings", summary.warnings},
                {"sequences", std::move(sequences)}};
  if (task.limits.any()) {
    // The chosen plan's nominal rollout against the limits themselves: the largest excess
    // of each kind, 0 where met.
    json limits = json::object();
    for (int k = 0; k < kLimitKinds; ++k) {
      const double excess = summary.limit_excess[static_cast<std::size_t>(k)];
      if (!std::isnan(excess)) limits[limitKindName(static_cast<LimitKind>(k))] = excess;
    }
    stats["limit_excess"] = std::move(limits);
  }
  // The estimate depends on the thread count, the peak on the machine: both go with the times.
  stats["memory"] = {{"estimate_bytes", reproducible ? json() : json(memory.estimate_bytes)},
                     {"peak_bytes", reproducible || !memory.peak_bytes ? json() : json(*memory.peak_bytes)}};
  if (reproducible) dropTimings(stats);
  plan.stats_json = stats.dump();
  return plan;
}

Plan parsePlan(std::string_view json_text) {
  const json root = detail::parseJson(json_text);
  detail::ObjectReader top(root, "");
  Plan plan;
  const json* sequence = top.find("sequence");
  if (sequence == nullptr) throw InputError("sequence", "is required: the grasp steps, e.g. [[0], [18]]");
  if (!sequence->is_array() || sequence->empty()) {
    throw InputError("sequence",
                     "must be a non-empty list of grasp steps, got " + detail::describe(*sequence));
  }
  for (std::size_t k = 0; k < sequence->size(); ++k) {
    plan.sequence.push_back(detail::readGraspStep((*sequence)[k], fmt::format("sequence[{}]", k), kMaxPoint));
  }
  if (top.find("duration") == nullptr) throw InputError("duration", "is required: seconds per grasp step");
  plan.duration = top.positiveNumber("duration", plan.duration);
  if (top.find("pieces") == nullptr) throw InputError("pieces", "is required: cubic pieces per step");
  plan.pieces = top.integer("pieces", plan.pieces, 1, 64);
  if (top.find("settle") != nullptr) plan.settle = top.number("settle", 0.0, 0.0, 1e9);
  plan.complete = top.boolean("complete", true);
  if (const json* arms = top.find("arms")) {
    if (!arms->is_array() || arms->size() != plan.sequence.size())
      throw InputError("arms", fmt::format("must be a list of {} grasp steps' arm names, got {}",
                                           plan.sequence.size(), detail::describe(*arms)));
    for (std::size_t k = 0; k < arms->size(); ++k) {
      const json& step = (*arms)[k];
      const std::string name = fmt::format("arms[{}]", k);
      if (!step.is_array() || step.size() != plan.sequence[k].points.size())
        throw InputError(name, fmt::format("must name one arm per grasp point of step {}, got {}", k,
                                           detail::describe(step)));
      std::vector<std::string> names;
      for (std::size_t g = 0; g < step.size(); ++g) {
        if (!step[g].is_string())
          throw InputError(fmt::format("{}[{}]", name, g),
                           "must be an arm's name, got " + detail::describe(step[g]));
        names.push_back(step[g].get<std::string>());
      }
      plan.arms.push_back(std::move(names));
    }
  }
  if (const json* stats = top.find("stats")) plan.stats_json = stats->dump();
  for (const char* informational : {"description", "costs", "summary", "version"})
    (void)top.find(informational);

  const json* controls = top.find("controls");
  if (controls == nullptr)
    throw InputError("controls", "is required: [step][gripper][channel][piece] -> [a0, a1, a2, a3]");
  top.finish();

  const std::size_t steps = plan.sequence.size();
  const auto pieces = static_cast<std::size_t>(plan.pieces);
  const auto expectArray = [](const json& value, std::size_t size, const std::string& name,
                              const char* what) {
    if (!value.is_array() || value.size() != size) {
      throw InputError(name,
                       fmt::format("must be a list of {} {}, got {}{}", size, what, detail::describe(value),
                                   value.is_array() ? fmt::format(" of {}", value.size()) : ""));
    }
  };
  expectArray(*controls, steps, "controls", "grasp steps (one per step of the sequence)");
  std::vector<double> theta;
  for (std::size_t k = 0; k < steps; ++k) {
    const json& step = (*controls)[k];
    const std::string step_name = fmt::format("controls[{}]", k);
    expectArray(step, plan.sequence[k].points.size(), step_name,
                "grippers (one per grasp point of the step)");
    for (std::size_t g = 0; g < step.size(); ++g) {
      const std::string gripper_name = fmt::format("{}[{}]", step_name, g);
      expectArray(step[g], 3, gripper_name, "channels (vx, vy, omega)");
      for (std::size_t c = 0; c < 3; ++c) {
        const std::string channel_name = fmt::format("{}[{}]", gripper_name, c);
        expectArray(step[g][c], pieces, channel_name, "pieces (the plan's \"pieces\")");
        for (std::size_t j = 0; j < pieces; ++j) {
          const std::string piece_name = fmt::format("{}[{}]", channel_name, j);
          expectArray(step[g][c][j], 4, piece_name, "coefficients [a0, a1, a2, a3]");
          for (std::size_t a = 0; a < 4; ++a) {
            theta.push_back(detail::toNumber(step[g][c][j][a], fmt::format("{}[{}]", piece_name, a)));
          }
        }
      }
    }
  }
  plan.theta = Eigen::Map<const Eigen::VectorXd>(theta.data(), static_cast<Eigen::Index>(theta.size()));
  return plan;
}

Plan loadPlan(const std::filesystem::path& path) {
  return parsePlan(readFile(path, path.string()));
}

ControlSchedule Plan::schedule(const Task& task) const {
  const int last_point = task.num_masses - 2;
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    for (std::size_t g = 0; g < sequence[k].points.size(); ++g) {
      if (sequence[k].points[g] > last_point) {
        throw InputError(fmt::format("sequence[{}][{}]", k, g),
                         fmt::format("grasp point {} is outside the task's rod of {} masses (points 0 to {})",
                                     sequence[k].points[g], task.num_masses, last_point));
      }
    }
  }
  ControlSchedule schedule(sequence, duration, pieces, task.dt, settle.value_or(task.grasps.settle));
  DLOPLAN_ASSERT(schedule.parameterCount() == theta.size(), "plan coefficients do not fit its sequence");
  return schedule;
}

ArmAssignment Plan::armAssignment(const Task& task) const {
  if (task.limits.arms.empty()) return {};
  if (arms.empty()) {
    std::string why;
    std::optional<ArmAssignment> assigned = assignArms(task.limits, sequence, task.nominal, &why);
    if (!assigned) throw InputError("limits.arms", "no arm can execute the plan's sequence: " + why);
    return *assigned;
  }
  ArmAssignment out;
  for (std::size_t k = 0; k < arms.size(); ++k) {
    std::array<int, kMaxGrippers> step{-1, -1};
    for (std::size_t g = 0; g < arms[k].size(); ++g) {
      const auto& all = task.limits.arms;
      const auto it =
          std::find_if(all.begin(), all.end(), [&](const Arm& a) { return a.name == arms[k][g]; });
      if (it == all.end()) {
        throw InputError(fmt::format("arms[{}][{}]", k, g),
                         fmt::format("the task's limits.arms has no arm \"{}\"", arms[k][g]));
      }
      step[g] = static_cast<int>(it - all.begin());
    }
    out.arms.push_back(step);
  }
  return out;
}

std::string planToJson(const Plan& plan) {
  json root = json::object();
  json sequence = json::array();
  for (const GraspStep& step : plan.sequence) sequence.push_back(step.points);
  root["sequence"] = sequence;
  root["duration"] = plan.duration;
  root["pieces"] = plan.pieces;
  if (plan.settle) root["settle"] = *plan.settle;
  root["complete"] = plan.complete;
  if (!plan.arms.empty()) root["arms"] = plan.arms;
  // Rebuild [step][gripper][channel][piece][a] from θ in schedule order.
  json controls = json::array();
  std::size_t index = 0;
  for (const GraspStep& step : plan.sequence) {
    json grippers = json::array();
    for (std::size_t g = 0; g < step.points.size(); ++g) {
      json channels = json::array();
      for (int c = 0; c < ControlSchedule::kChannels; ++c) {
        json pieces = json::array();
        for (int j = 0; j < plan.pieces; ++j) {
          json coefficients = json::array();
          for (int a = 0; a < ControlSchedule::kCoefficients; ++a) {
            coefficients.push_back(plan.theta(static_cast<Eigen::Index>(index++)));
          }
          pieces.push_back(coefficients);
        }
        channels.push_back(pieces);
      }
      grippers.push_back(channels);
    }
    controls.push_back(grippers);
  }
  DLOPLAN_ASSERT(index == static_cast<std::size_t>(plan.theta.size()), "θ does not fit the sequence");
  root["controls"] = controls;
  root["stats"] = json::parse(plan.stats_json);
  return root.dump(2) + "\n";
}

}  // namespace dloplan
