#pragma once

// What the stages of one plan() share (src/planner/: coarse_search, refinement): the task and
// options, the summary they fill in, the lowest cost so far, the plan's clock, the stop
// decision and the progress events.

#include <limits>

#include "common/distributed.hpp"
#include "dloplan/common/stopwatch.hpp"
#include "dloplan/planner/planner.hpp"

namespace dloplan::detail {

struct PlanRun {
  PlanRun(const PlanningTask& planning_task, const PlannerOptions& planner_options,
          const PlannerCallback& progress, PlannerSummary& result)
      : task(planning_task),
        options(planner_options),
        callback(progress),
        summary(result),
        group(planner_options.execution.processes != nullptr &&
                      planner_options.execution.processes->distributed()
                  ? planner_options.execution.processes
                  : nullptr),
        count(static_cast<int>(planning_task.sequences.size())) {}

  // Why any process has to stop (the largest reason), and whether: every process takes the
  // same branch.
  [[nodiscard]] StopReason stopReason() const {
    return static_cast<StopReason>(agree(static_cast<int>(options.execution.stop.check()), group));
  }
  [[nodiscard]] bool interrupted() const { return stopReason() != StopReason::kNone; }

  [[nodiscard]] PlannerEvent event(PlannerEvent::Kind kind, int s, double cost) const {
    PlannerEvent e;
    e.kind = kind;
    e.sequence = s;
    e.num_sequences = count;
    e.sequence_cost = cost;
    e.best_cost = best;
    e.elapsed_seconds = total.seconds();
    return e;
  }
  void notify(PlannerEvent::Kind kind, int s, double cost) const {
    if (callback) callback(event(kind, s, cost));
  }

  const PlanningTask& task;
  const PlannerOptions& options;
  const PlannerCallback& callback;
  PlannerSummary& summary;
  const ProcessGroup* group;  // the processes planning together; null: this one alone
  int count;                  // sequences
  double best = std::numeric_limits<double>::infinity();  // the lowest cost so far, for events
  Stopwatch total;
};

}  // namespace dloplan::detail
