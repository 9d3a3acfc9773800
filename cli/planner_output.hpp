#pragma once

// What plan and replan share: Ctrl-C, the progress lines, the plan and its picture written, and
// the report of what the planner chose.

#include <atomic>
#include <functional>
#include <string>

#include "dloplan/app/requests.hpp"

namespace dloplan::cli {

// Set by SIGINT and SIGTERM once catchInterrupts() ran: the planner stops at its next check and
// the best plan so far is written.
const std::atomic<bool>* catchInterrupts();

// The progress lines on stderr (nothing when quiet).
std::function<void(const PlannerEvent&, const PlanningTask&)> progressPrinter(bool quiet);

// The planner's options of plan and replan, whose arguments share their names.
template <class Args>
PlanRequest planRequest(const Args& args) {
  PlanRequest request;
  request.seed = args.seed;
  request.time_limit = args.time_limit;
  request.threads = args.threads;
  request.reproducible = args.reproducible;
  return request;
}
// Progress lines, Ctrl-C, the processes, and errors about the task's fields naming its file.
PlanControl planControl(const std::string& task_path, bool quiet, const ProcessGroup& processes);

// Where the plan goes and who says so.
struct PlanOutput {
  std::string path;
  std::string render;                 // a picture or animation of the plan, or empty
  const Task* render_task = nullptr;  // the task the picture is drawn for
  bool quiet = false;
  const ProcessGroup* processes = nullptr;  // only the leader writes and prints
};

// Writes the outcome's plan and picture (the leader only), runs `after_writing`, prints the
// warnings and the report, and returns the exit code: 0, 130 after Ctrl-C, 3 without a plan.
int writePlanOutcome(const PlanOutcome& outcome, const PlanningTask& planning, const PlanOutput& output,
                     const std::function<void()>& after_writing = {});

}  // namespace dloplan::cli
