// Plan quality on ropes that were never optimized over (docs/robustness.md): plans each task
// with each seed, then applies every plan to new ropes that the planner never saw (the
// evaluation draws), and reports what a user cares about.
//
//   dloplan_bench_robustness [--tasks a.json,b.json] [--seeds 1,2,3] [--set FIELD=JSON]...
//                            [--label NAME] [--threads N] [--jsonl OUT.jsonl]
//
// --set overrides a task field in every task (dotted path, JSON value), e.g.
// --set rod.mass=1 --set robust.validation_systems=0. Per plan it prints the chosen sequence,
// the nominal terminal cost, and on 32 new ropes (σ 0.2 rad, α and μ log-normal std 0.2,
// placed by rigid fit) the share within 1 cm RMS and the mean terminal cost, and on 16 ropes
// off by σ 1e-3 rad the mean terminal cost (chaos); then the means over seeds per task and
// over everything.

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/evaluation.hpp"

namespace {

using namespace dloplan;
using nlohmann::json;

void setField(json& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) throw std::runtime_error("--set needs FIELD=JSON, got " + assignment);
  json* at = &root;
  std::stringstream path(assignment.substr(0, eq));
  std::vector<std::string> keys;
  for (std::string key; std::getline(path, key, '.');) keys.push_back(key);
  for (std::size_t k = 0; k + 1 < keys.size(); ++k) {
    if (!at->contains(keys[k])) (*at)[keys[k]] = json::object();
    at = &(*at)[keys[k]];
  }
  (*at)[keys.back()] = json::parse(assignment.substr(eq + 1));
}

std::string sequenceText(const GraspSequence& sequence) {
  std::string out;
  for (const GraspStep& step : sequence) {
    out += fmt::format("[{}]", fmt::join(step.points, ","));
  }
  return out;
}

struct Row {
  double nominal = 0.0;
  double success = 0.0;
  double mean = 0.0;
  double chaos = 0.0;
  double paper_success = 0.0;  // on ropes rebuilt from mass 0 (the paper's placement)
  double seconds = 0.0;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> tasks = {"s_shape", "pretzel", "line", "curve", "c_shape", "u_shape"};
  std::vector<std::string> seeds = {"1", "2", "3"};
  std::vector<std::string> sets;
  std::string label = "default";
  std::string jsonl;
  int threads = 0;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const std::string value = argv[a + 1];
    if (flag == "--tasks")
      tasks = dloplan::bench::splitList(value);
    else if (flag == "--seeds")
      seeds = dloplan::bench::splitList(value);
    else if (flag == "--set")
      sets.push_back(value);
    else if (flag == "--label")
      label = value;
    else if (flag == "--threads")
      threads = std::stoi(value);
    else if (flag == "--jsonl")
      jsonl = value;
    else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  fmt::print("machine: {}, {} hardware threads; threads {}; label {}; overrides:{}\n",
             dloplan::bench::cpuModel(), std::thread::hardware_concurrency(), threads, label,
             sets.empty() ? " none" : "");
  for (const std::string& s : sets) fmt::print("  {}\n", s);
  fmt::print(
      "held out: 32 ropes σ 0.2 rad, α and μ std 0.2, rigid fit (success, mean cost, ratio to nominal); the "
      "same "
      "rebuilt from mass 0 (success); chaos: 16 ropes σ 1e-3 rad (mean cost, ratio)\n");
  fmt::print("{:<10} {:>5} {:<14} {:>9} {:>8} {:>9} {:>7} {:>8} {:>9} {:>7} {:>7}\n", "task", "seed",
             "sequence", "nominal", "success", "held-out", "ratio", "from 0", "σ 1e-3", "ratio", "time s");
  std::ofstream out;
  if (!jsonl.empty()) out.open(jsonl, std::ios::app);
  std::vector<Row> all;
  for (const std::string& name : tasks) {
    std::vector<Row> rows;
    const std::string file = name.find('/') != std::string::npos || name.ends_with(".json")
                                 ? name
                                 : std::string(DLOPLAN_SOURCE_DIR) + "/examples/" + name + ".json";
    for (const std::string& seed : seeds) {
      std::ifstream in(file);
      json root = json::parse(in);
      for (const std::string& s : sets) setField(root, s);
      setField(root, "robust.seed=" + seed);
      const Task task = parseTask(root.dump());
      const PlanningTask planning = task.planningTask();
      const PlannerOptions options = task.plannerOptions(threads);
      const auto start = std::chrono::steady_clock::now();
      const PlannerSummary summary = plan(planning, options);
      Row row;
      row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const SequenceOutcome& best = summary.best();
      const ControlSchedule schedule = task.schedule(best.sequence, best.durations);
      const RodSystem nominal = nominalSystem(task.material, task.rope());
      const RolloutResult r =
          simulateRollout(task.dynamics(), nominal.rod, nominal.initial, schedule, best.theta);
      row.nominal = task.weights.goal * (r.final_state.x - task.target).squaredNorm();

      EvaluationOptions held_out;
      held_out.systems = task.ensemble;
      held_out.systems.systems = 32;
      held_out.systems.perturbation_std = 0.2;
      held_out.systems.bending_std = held_out.systems.friction_std = 0.2;
      held_out.systems.placement = Placement::kRigidFit;
      held_out.threads = threads;
      const EvaluationResult e = evaluateControl(task.dynamics(), task.material, task.rope(), task.target,
                                                 task.weights.goal, schedule, best.theta, held_out);
      EvaluationOptions tiny = held_out;
      tiny.systems.systems = 16;
      tiny.systems.perturbation_std = 1e-3;
      tiny.systems.bending_std = tiny.systems.friction_std = 0.0;
      const EvaluationResult c = evaluateControl(task.dynamics(), task.material, task.rope(), task.target,
                                                 task.weights.goal, schedule, best.theta, tiny);
      EvaluationOptions paper = held_out;
      paper.systems.placement = Placement::kFromStart;
      const EvaluationResult p = evaluateControl(task.dynamics(), task.material, task.rope(), task.target,
                                                 task.weights.goal, schedule, best.theta, paper);
      row.success = e.success_rate;
      row.mean = e.mean_terminal_cost;
      row.chaos = c.mean_terminal_cost;
      row.paper_success = p.success_rate;
      fmt::print(
          "{:<10} {:>5} {:<14} {:>9.4f} {:>7.0f}% {:>9.4f} {:>7.2f} {:>7.0f}% {:>9.4f} {:>7.2f} {:>7.1f}\n",
          name, seed, sequenceText(best.sequence), row.nominal, 100.0 * row.success, row.mean,
          row.mean / row.nominal, 100.0 * row.paper_success, row.chaos, row.chaos / row.nominal, row.seconds);
      std::fflush(stdout);
      if (out) {
        out << json{{"label", label},
                    {"task", name},
                    {"seed", seed},
                    {"sets", sets},
                    {"sequence", sequenceText(best.sequence)},
                    {"nominal", row.nominal},
                    {"success", row.success},
                    {"held_out", row.mean},
                    {"chaos", row.chaos},
                    {"paper_success", row.paper_success},
                    {"seconds", row.seconds}}
                   .dump()
            << "\n";
      }
      rows.push_back(row);
      all.push_back(row);
    }
    Row mean;
    for (const Row& r : rows) {
      mean.nominal += r.nominal / rows.size();
      mean.success += r.success / rows.size();
      mean.mean += r.mean / rows.size();
      mean.chaos += r.chaos / rows.size();
      mean.paper_success += r.paper_success / rows.size();
      mean.seconds += r.seconds / rows.size();
    }
    fmt::print(
        "{:<10} {:>5} {:<14} {:>9.4f} {:>7.0f}% {:>9.4f} {:>7.2f} {:>7.0f}% {:>9.4f} {:>7.2f} {:>7.1f}\n",
        name, "mean", "", mean.nominal, 100.0 * mean.success, mean.mean, mean.mean / mean.nominal,
        100.0 * mean.paper_success, mean.chaos, mean.chaos / mean.nominal, mean.seconds);
  }
  double success = 0.0, seconds = 0.0, worst = 1.0;
  for (const Row& r : all) {
    success += r.success / all.size();
    seconds += r.seconds / all.size();
    worst = std::min(worst, r.success);
  }
  fmt::print("{}: mean success {:.1f} % (worst plan {:.0f} %) over {} plans, mean plan time {:.1f} s\n",
             label, 100.0 * success, 100.0 * worst, all.size(), seconds);
  return 0;
}
