// dloplan plan: Algorithm 1 on a task file, the plan written (docs/files.md).

#include "commands.hpp"
#include "planner_output.hpp"
#include "reporting.hpp"

namespace dloplan::cli {

int runPlan(const PlanArgs& args, const ProcessGroup& processes) {
  const PlanRequest request = planRequest(args);
  withOptionNames([&] { request.validate(); });
  refuseOverwritingInput(args.output, {args.task});
  checkRenderPath(args.render, args.output, {args.task});
  const bool quiet = args.quiet || !processes.leader();  // the others say nothing
  const Task task = loadTaskFile(args.task, quiet);
  const PlanControl control = planControl(args.task, quiet, processes);
  const PlanOutcome outcome = runPlan(task, request, control);
  return writePlanOutcome(outcome, planningTask(task, request),
                          {args.output, args.render, &task, args.quiet, &processes});
}

}  // namespace dloplan::cli
