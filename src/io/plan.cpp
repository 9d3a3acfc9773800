#include "dloplan/io/plan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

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

// ---- writing the stats --------------------------------------------------------------------

// nlohmann writes a number that is not finite as null: an unrecorded time (NaN) or a cost of
// a diverged rollout.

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

// The MPPI summary's field list (common/fields.hpp) but the termination and the message, which
// the coarse search's record does not need; early_* only with early iterations.
struct MppiWriter {
  json& out;
  void operator()(const char* /*name*/, Termination /*termination*/) {}
  void operator()(const char* /*name*/, const std::string& /*message*/) {}
  void operator()(const char* name, const auto& value) { out[name] = value; }
};

json mppiJson(const MppiSummary& s) {
  json out = json::object();
  MppiSummary::fields(s, MppiWriter{out});
  if (s.early_iterations == 0) {
    out.erase("early_iterations");
    out.erase("early_systems");
  }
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
          {"derivative_evaluations", s.derivative_evaluations},
          {"iterations", std::move(iterations)}};
}

json sequenceStatsJson(const SequenceStats& s) {
  json entry = {{"index", s.index},
                {"sequence", sequenceJson(s.sequence)},
                {"initial_cost", s.initial_cost},
                {"cost", s.cost}};
  if (s.mppi) entry["mppi"] = mppiJson(*s.mppi);
  if (s.refine) entry["refine"] = refineJson(*s.refine);
  if (s.validation_cost) entry["validation_cost"] = *s.validation_cost;
  if (!s.growth.empty()) {
    json rounds = json::array();
    for (const EnsembleGrowth& g : s.growth) {
      rounds.push_back({{"systems", g.systems},
                        {"validation_before", g.validation_before},
                        {"validation_after", g.validation_after},
                        {"kept", g.kept}});
    }
    entry["ensemble_growth"] = std::move(rounds);
  }
  if (s.validation_costs.size() > 1) {
    entry["validation"] = {{"costs", s.validation_costs}, {"kept_iteration", s.kept_iteration}};
  }
  if (s.time_cost) {
    entry["durations"] = s.durations;
    entry["time_cost"] = *s.time_cost;
  }
  return entry;
}

json replanJson(const ReplanStats& r) {
  return {{"after", r.after},
          {"search", r.search},
          {"flipped", r.flipped},
          {"velocity", r.velocity},
          {"observed_rms_to_expected", r.observed_rms_to_expected},
          {"perturbation_std", r.perturbation_std},
          {"dt", r.dt},
          {"systems", r.systems},
          {"rest_perturbation_std", r.rest_perturbation_std}};
}

template <class T>
json orNull(const std::optional<T>& value) {
  return value ? json(*value) : json();
}

json statsJson(const std::optional<PlanStats>& stats) {
  if (!stats) return json::object();
  const PlanStats& s = *stats;
  json sequences = json::array();
  for (const SequenceStats& entry : s.sequences) sequences.push_back(sequenceStatsJson(entry));
  json out = {
      {"cost", s.cost},
      {"coarse_cost", orNull(s.coarse_cost)},
      {"terms", s.terms ? costTermsJson(*s.terms) : json()},
      {"chosen", s.chosen},
      {"coarse_seconds", s.coarse_seconds},
      {"refine_seconds", s.refine_seconds},
      {"total_seconds", s.total_seconds},
      {"rollout_mass_steps", s.rollout_mass_steps},
      {"seed", s.seed},
      {"systems", s.systems},
      {"refine_systems", s.refine_systems},
      {"validation_systems", s.validation_systems},
      {"version", s.version},
      {"warnings", s.warnings},
      {"sequences", std::move(sequences)},
      {"memory",
       {{"estimate_bytes", orNull(s.memory_estimate_bytes)}, {"peak_bytes", orNull(s.memory_peak_bytes)}}}};
  if (s.threads) out["threads"] = *s.threads;
  if (s.processes) out["processes"] = *s.processes;
  if (s.replan) out["replan"] = replanJson(*s.replan);
  if (!s.beam.empty()) {
    json stages = json::array();
    for (const BeamStage& stage : s.beam) {
      json prefixes = json::array();
      for (const GraspSequence& prefix : stage.prefixes) prefixes.push_back(sequenceJson(prefix));
      stages.push_back({{"length", stage.length},
                        {"iterations", stage.iterations},
                        {"prefixes", std::move(prefixes)},
                        {"costs", stage.costs},
                        {"kept", stage.kept},
                        {"seconds", stage.seconds}});
    }
    out["beam"] = std::move(stages);
  }
  if (!s.limit_excess.empty()) {
    json limits = json::object();
    for (const auto& [kind, excess] : s.limit_excess) limits[kind] = excess;
    out["limit_excess"] = std::move(limits);
  }
  return out;
}

// ---- reading the stats --------------------------------------------------------------------

// Informational: what is missing or of another type reads as absent, never as an error.
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const json* member(const json& object, const char* key) {
  if (!object.is_object()) return nullptr;
  const auto it = object.find(key);
  return it == object.end() ? nullptr : &*it;
}

double numberAt(const json& object, const char* key) {
  const json* v = member(object, key);
  return v != nullptr && v->is_number() ? v->get<double>() : kNaN;
}

std::optional<double> optionalNumberAt(const json& object, const char* key) {
  const json* v = member(object, key);
  return v != nullptr && v->is_number() ? std::optional<double>(v->get<double>()) : std::nullopt;
}

template <class Int>
Int integerAt(const json& object, const char* key, Int fallback = 0) {
  const json* v = member(object, key);
  return v != nullptr && v->is_number_integer() ? v->get<Int>() : fallback;
}

bool booleanAt(const json& object, const char* key) {
  const json* v = member(object, key);
  return v != nullptr && v->is_boolean() && v->get<bool>();
}

std::string stringAt(const json& object, const char* key) {
  const json* v = member(object, key);
  return v != nullptr && v->is_string() ? v->get<std::string>() : std::string();
}

std::vector<double> numbersAt(const json& object, const char* key) {
  std::vector<double> out;
  const json* v = member(object, key);
  if (v == nullptr || !v->is_array()) return out;
  for (const json& x : *v) out.push_back(x.is_number() ? x.get<double>() : kNaN);
  return out;
}

std::vector<std::string> stringsAt(const json& object, const char* key) {
  std::vector<std::string> out;
  const json* v = member(object, key);
  if (v == nullptr || !v->is_array()) return out;
  for (const json& x : *v) {
    if (x.is_string()) out.push_back(x.get<std::string>());
  }
  return out;
}

CostTerms readCostTerms(const json& t) {  // "total" is their sum
  CostTerms terms;
  terms.goal = numberAt(t, "goal");
  terms.velocity = numberAt(t, "velocity");
  terms.acceleration = numberAt(t, "acceleration");
  terms.control = numberAt(t, "control");
  terms.fold = numberAt(t, "fold");
  terms.limits = optionalNumberAt(t, "limits").value_or(0.0);
  return terms;
}

GraspSequence readSequence(const json* value) {
  GraspSequence sequence;
  if (value == nullptr || !value->is_array()) return sequence;
  for (const json& step : *value) {
    GraspStep s;
    if (step.is_array()) {
      for (const json& p : step) {
        if (p.is_number_integer()) s.points.push_back(p.get<int>());
      }
    }
    sequence.push_back(std::move(s));
  }
  return sequence;
}

MppiSummary readMppi(const json& m) {
  struct Read {
    const json& m;
    void operator()(const char* /*name*/, Termination& /*termination*/) const {}
    void operator()(const char* /*name*/, std::string& /*message*/) const {}
    void operator()(const char* name, double& value) const { value = numberAt(m, name); }
    void operator()(const char* name, std::vector<double>& value) const { value = numbersAt(m, name); }
    void operator()(const char* name, long long& value) const { value = integerAt<long long>(m, name); }
    void operator()(const char* name, int& value) const { value = integerAt<int>(m, name); }
  };
  MppiSummary s;
  MppiSummary::fields(s, Read{m});
  return s;
}

Termination readTermination(const std::string& text) {
  Termination termination = GaussNewtonSummary{}.termination;  // unknown text: stats are information
  (void)parseTermination(text, &termination);
  return termination;
}

GaussNewtonSummary readRefine(const json& r) {
  GaussNewtonSummary s;
  s.termination = readTermination(stringAt(r, "termination"));
  s.message = stringAt(r, "message");
  s.initial_cost = numberAt(r, "initial_cost");
  s.final_cost = numberAt(r, "final_cost");
  s.final_gradient_norm = numberAt(r, "final_gradient_norm");
  if (const json* terms = member(r, "terms")) s.final_terms = readCostTerms(*terms);
  s.total_seconds = numberAt(r, "seconds");
  s.derivative_seconds = numberAt(r, "derivative_seconds");
  s.trial_seconds = numberAt(r, "trial_seconds");
  s.linear_solver_seconds = kNaN;  // not written
  s.trials = integerAt<int>(r, "trials");
  s.diverged_trials = integerAt<int>(r, "diverged_trials");
  s.derivative_evaluations = integerAt<int>(r, "derivative_evaluations");
  if (const json* iterations = member(r, "iterations"); iterations != nullptr && iterations->is_array()) {
    for (const json& it : *iterations) {
      GaussNewtonIteration i;
      i.iteration = integerAt<int>(it, "iteration");
      i.cost = numberAt(it, "cost");
      i.gradient_norm = numberAt(it, "gradient_norm");
      i.step_norm = numberAt(it, "step_norm");
      i.damping = numberAt(it, "damping");
      i.trials = integerAt<int>(it, "trials");
      i.seconds = numberAt(it, "seconds");
      s.iterations.push_back(i);
    }
  }
  return s;
}

SequenceStats readSequenceStats(const json& e) {
  SequenceStats s;
  s.index = integerAt<int>(e, "index", -1);
  s.sequence = readSequence(member(e, "sequence"));
  s.initial_cost = numberAt(e, "initial_cost");
  s.cost = numberAt(e, "cost");
  if (const json* m = member(e, "mppi"); m != nullptr && m->is_object()) s.mppi = readMppi(*m);
  if (const json* r = member(e, "refine"); r != nullptr && r->is_object()) s.refine = readRefine(*r);
  s.validation_cost = optionalNumberAt(e, "validation_cost");
  if (const json* v = member(e, "validation")) {
    s.validation_costs = numbersAt(*v, "costs");
    s.kept_iteration = integerAt<int>(*v, "kept_iteration");
  }
  if (const json* g = member(e, "ensemble_growth"); g != nullptr && g->is_array()) {
    for (const json& round : *g) {
      EnsembleGrowth growth;
      growth.systems = integerAt<int>(round, "systems");
      growth.validation_before = numberAt(round, "validation_before");
      growth.validation_after = numberAt(round, "validation_after");
      const json* kept = member(round, "kept");
      growth.kept = kept != nullptr && kept->is_boolean() && kept->get<bool>();
      s.growth.push_back(growth);
    }
  }
  s.time_cost = optionalNumberAt(e, "time_cost");
  if (s.time_cost) s.durations = numbersAt(e, "durations");
  return s;
}

std::optional<PlanStats> readStats(const json& value) {
  if (!value.is_object() || value.empty()) return std::nullopt;
  PlanStats s;
  s.cost = numberAt(value, "cost");
  s.coarse_cost = optionalNumberAt(value, "coarse_cost");
  if (const json* t = member(value, "terms"); t != nullptr && t->is_object()) s.terms = readCostTerms(*t);
  s.chosen = integerAt<int>(value, "chosen", -1);
  s.coarse_seconds = numberAt(value, "coarse_seconds");
  s.refine_seconds = numberAt(value, "refine_seconds");
  s.total_seconds = numberAt(value, "total_seconds");
  s.rollout_mass_steps = numberAt(value, "rollout_mass_steps");
  if (const json* t = member(value, "threads"); t != nullptr && t->is_number_integer())
    s.threads = t->get<int>();
  if (const json* p = member(value, "processes"); p != nullptr && p->is_number_integer())
    s.processes = p->get<int>();
  s.seed = integerAt<std::uint64_t>(value, "seed");
  s.systems = integerAt<int>(value, "systems");
  s.refine_systems = integerAt<int>(value, "refine_systems");
  s.validation_systems = integerAt<int>(value, "validation_systems");
  s.version = stringAt(value, "version");
  s.warnings = stringsAt(value, "warnings");
  if (const json* sequences = member(value, "sequences"); sequences != nullptr && sequences->is_array()) {
    for (const json& entry : *sequences) s.sequences.push_back(readSequenceStats(entry));
  }
  if (const json* beam = member(value, "beam"); beam != nullptr && beam->is_array()) {
    for (const json& entry : *beam) {
      BeamStage& stage = s.beam.emplace_back();
      stage.length = integerAt<int>(entry, "length");
      stage.iterations = integerAt<int>(entry, "iterations");
      if (const json* prefixes = member(entry, "prefixes"); prefixes != nullptr && prefixes->is_array()) {
        for (const json& prefix : *prefixes) stage.prefixes.push_back(readSequence(&prefix));
      }
      stage.costs = numbersAt(entry, "costs");
      if (const json* kept = member(entry, "kept"); kept != nullptr && kept->is_array()) {
        for (const json& k : *kept) {
          if (k.is_number_integer()) stage.kept.push_back(k.get<int>());
        }
      }
      stage.seconds = numberAt(entry, "seconds");
    }
  }
  if (const json* memory = member(value, "memory")) {
    s.memory_estimate_bytes = optionalNumberAt(*memory, "estimate_bytes");
    if (const json* peak = member(*memory, "peak_bytes"); peak != nullptr && peak->is_number_integer())
      s.memory_peak_bytes = peak->get<std::uint64_t>();
  }
  if (const json* limits = member(value, "limit_excess"); limits != nullptr && limits->is_object()) {
    for (auto it = limits->begin(); it != limits->end(); ++it) {
      if (it.value().is_number()) s.limit_excess.emplace_back(it.key(), it.value().get<double>());
    }
  }
  if (const json* r = member(value, "replan"); r != nullptr && r->is_object()) {
    ReplanStats replan;
    replan.after = integerAt<int>(*r, "after");
    replan.search = booleanAt(*r, "search");
    replan.flipped = booleanAt(*r, "flipped");
    replan.velocity = stringAt(*r, "velocity");
    replan.observed_rms_to_expected = numberAt(*r, "observed_rms_to_expected");
    replan.perturbation_std = numberAt(*r, "perturbation_std");
    replan.dt = numberAt(*r, "dt");
    replan.systems = integerAt<int>(*r, "systems");
    replan.rest_perturbation_std = numberAt(*r, "rest_perturbation_std");
    s.replan = replan;
  }
  return s;
}

// Wall-clock times, the thread count and the memory are the only things in a plan's record
// that depend on more than the task and the seed.
void dropTimings(PlanStats& s) {
  s.coarse_seconds = s.refine_seconds = s.total_seconds = kNaN;
  s.threads.reset();
  s.processes.reset();
  s.memory_estimate_bytes.reset();
  s.memory_peak_bytes.reset();
  for (BeamStage& stage : s.beam) stage.seconds = kNaN;
  for (SequenceStats& entry : s.sequences) {
    if (entry.mppi) entry.mppi->seconds = kNaN;
    if (entry.refine) {
      GaussNewtonSummary& r = *entry.refine;
      r.total_seconds = r.derivative_seconds = r.trial_seconds = r.linear_solver_seconds = kNaN;
      for (GaussNewtonIteration& it : r.iterations) it.seconds = kNaN;
    }
  }
}

}  // namespace

Plan makePlan(const PlannerSummary& summary, const PlanningTask& task, int threads, bool reproducible,
              const PlanMemory& memory) {
  const SequenceOutcome& best = summary.best();
  Plan plan;
  plan.sequence = best.sequence;
  plan.durations = best.durations;
  plan.pieces = task.schedule_settings.pieces;
  plan.settle = task.schedule_settings.settle;
  plan.theta = best.theta;
  plan.complete = summary.complete();
  for (const auto& step : summary.arms.arms) {
    std::vector<std::string> names;
    for (std::size_t g = 0; g < best.sequence[plan.arms.size()].points.size(); ++g)
      names.push_back(task.limits.arms[static_cast<std::size_t>(step[g])].name);
    plan.arms.push_back(std::move(names));
  }
  PlanStats& stats = plan.stats.emplace();
  for (std::size_t index = 0; index < summary.sequences.size(); ++index) {
    const SequenceOutcome& o = summary.sequences[index];
    if (!o.coarse && !o.refined) continue;  // never reached (an interrupted search)
    SequenceStats& entry = stats.sequences.emplace_back();
    entry.index = static_cast<int>(index);
    entry.sequence = o.sequence;
    entry.initial_cost = o.initial_cost;
    entry.cost = o.cost;
    if (o.coarse) entry.mppi = o.mppi;
    if (o.refined) entry.refine = o.refine;
    if (std::isfinite(o.validation_cost)) entry.validation_cost = o.validation_cost;
    entry.validation_costs = o.validation_costs;
    entry.kept_iteration = o.kept_iteration;
    entry.growth = o.growth;
    if (task.decidesDurations()) {
      entry.durations = o.durations;
      entry.time_cost = o.time_cost;
    }
  }
  stats.cost = best.cost;
  if (best.coarse) stats.coarse_cost = best.mppi.final_cost;
  if (best.refined) stats.terms = best.refine.final_terms;
  stats.chosen = summary.chosen;
  stats.coarse_seconds = summary.coarse_seconds;
  stats.refine_seconds = summary.refine_seconds;
  stats.total_seconds = summary.total_seconds;
  stats.rollout_mass_steps = summary.rollout_mass_steps;
  stats.beam = summary.beam;
  stats.threads = resolveThreads(threads);
  stats.seed = task.ensemble.seed;
  stats.systems = task.ensemble.systems;
  stats.refine_systems = task.refine_systems > 0 ? task.refine_systems : task.ensemble.systems;
  stats.validation_systems = task.validation_systems;
  stats.version = DLOPLAN_VERSION;
  stats.warnings = summary.warnings;
  if (task.limits.any()) {
    // The chosen plan's nominal rollout against the limits themselves: the largest excess
    // of each kind, 0 where met.
    for (int k = 0; k < kLimitKinds; ++k) {
      const double excess = summary.limit_excess[static_cast<std::size_t>(k)];
      if (!std::isnan(excess))
        stats.limit_excess.emplace_back(limitKindName(static_cast<LimitKind>(k)), excess);
    }
  }
  // The estimate depends on the thread count, the peak on the machine: both go with the times.
  stats.memory_estimate_bytes = memory.estimate_bytes;
  stats.memory_peak_bytes = memory.peak_bytes;
  if (reproducible) dropTimings(stats);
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
  // One duration for every step, or one per step.
  const json* durations = top.find("durations");
  if (top.find("duration") != nullptr && durations != nullptr)
    throw InputError("durations", "give either \"duration\" (every step) or \"durations\" (one per step)");
  if (durations != nullptr) {
    if (!durations->is_array() || durations->size() != plan.sequence.size()) {
      throw InputError("durations",
                       fmt::format("must be a list of {} durations in seconds, one per grasp step, got {}",
                                   plan.sequence.size(), detail::describe(*durations)));
    }
    for (std::size_t k = 0; k < durations->size(); ++k) {
      const json& d = (*durations)[k];
      if (!d.is_number() || !(d.get<double>() > 0.0) || !std::isfinite(d.get<double>()))
        throw InputError(fmt::format("durations[{}]", k),
                         "must be a positive number of seconds, got " + detail::describe(d));
      plan.durations.push_back(d.get<double>());
    }
  } else {
    if (top.find("duration") == nullptr)
      throw InputError("duration", "is required: seconds per grasp step (or \"durations\", one per step)");
    plan.durations.assign(plan.sequence.size(), top.positiveNumber("duration", 1.0));
  }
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
  if (const json* stats = top.find("stats")) plan.stats = readStats(*stats);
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
  DLOPLAN_ASSERT(durations.size() == sequence.size(), "a plan has one duration per grasp step");
  // The task's schedule (its Δt and from rest: the solvers' parametrization) with the plan's pieces
  // and settle.
  ScheduleSettings settings = task.schedule_settings;
  settings.pieces = pieces;
  settings.settle = settle.value_or(settings.settle);
  ControlSchedule schedule(sequence, durations, settings);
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
  const bool uniform = std::all_of(plan.durations.begin(), plan.durations.end(),
                                   [&](double d) { return d == plan.durations.front(); });
  if (uniform && !plan.durations.empty()) {
    root["duration"] = plan.durations.front();
  } else {
    root["durations"] = plan.durations;
  }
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
  root["stats"] = statsJson(plan.stats);
  return root.dump(2) + "\n";
}

std::string planStatsToJson(const std::optional<PlanStats>& stats) {
  return statsJson(stats).dump();
}

}  // namespace dloplan
