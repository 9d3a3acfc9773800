#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dloplan/control/schedule.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/problem/limits.hpp"

namespace dloplan {

struct Task;

// A plan: the grasp sequence and the piecewise-cubic controls of every gripper
// (docs/files.md). `theta` is in ControlSchedule order.
struct Plan {
  GraspSequence sequence;
  double duration = 1.0;
  int pieces = 1;
  std::optional<double> settle;  // absent: the task's grasps.settle
  Eigen::VectorXd theta;
  bool complete = true;
  // Which arm of the task's limits.arms runs each gripper of each step, by name; empty: the
  // task has no arms (or the plan was written without them, then they are assigned again).
  std::vector<std::vector<std::string>> arms;
  std::string stats_json = "{}";  // costs, timings, summaries: written as given

  // The schedule to run this plan under `task` (its dt and rod); throws InputError when
  // the plan does not fit the task (grasp points outside the rod, duration not a whole
  // number of time steps).
  [[nodiscard]] ControlSchedule schedule(const Task& task) const;
  // The arms that run it under `task`: the plan's own, by name, or assigned on the task's rope
  // when the plan names none. Throws InputError for a name the task lacks or a sequence no
  // arm can execute.
  [[nodiscard]] ArmAssignment armAssignment(const Task& task) const;
};

// The plan of the best sequence of a planner run, with the costs, the solvers' summaries and
// the timings under "stats" (docs/files.md).
// With `reproducible`, every wall-clock time ("…seconds") and both memory numbers are written
// as null and the thread count left out, so that the same task and seed give a byte-identical
// file.
struct PlanMemory {
  double estimate_bytes = 0.0;              // estimatePlanMemory's
  std::optional<std::uint64_t> peak_bytes;  // measured, where the system says
};
Plan makePlan(const PlannerSummary& summary, const PlanningTask& task, int threads, bool reproducible = false,
              const PlanMemory& memory = {});

Plan parsePlan(std::string_view json_text);
Plan loadPlan(const std::filesystem::path& path);
std::string planToJson(const Plan& plan);

}  // namespace dloplan
