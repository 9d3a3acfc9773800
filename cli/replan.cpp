// dloplan replan: the rest of a plan refined from where the camera saw the rope
// (docs/closed_loop.md).

#include "commands.hpp"
#include "planner_output.hpp"
#include "reporting.hpp"

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/observation.hpp"

namespace dloplan::cli {

int runReplan(const ReplanArgs& args, const ProcessGroup& processes) {
  ReplanRequest request;
  request.after = args.after;
  request.search = args.search;
  request.perturbation_std = args.perturbation_std;
  request.run = planRequest(args);
  withOptionNames([&] { request.validate(); });
  refuseOverwritingInput(args.output, {args.task, args.plan, args.observed});
  if (!args.task_output.empty()) {
    refuseOverwritingInput(args.task_output, {args.task, args.plan, args.observed});
    if (args.task_output == args.output) throw InputError("--task-out", "must differ from -o");
  }
  checkRenderPath(args.render, args.output, {args.task, args.plan, args.observed});
  const bool quiet = args.quiet || !processes.leader();  // the others say nothing
  // Named, not a structured binding: clang 14 refuses one captured by a lambda.
  const TaskAndPlan loaded = loadTaskAndPlan(args.task, args.plan, quiet);
  const Task& task = loaded.task;
  const Plan& plan = loaded.plan;
  const double rope_length = task.rest_length * (task.num_masses - 1);
  request.observation =
      loadNamed(args.observed, [&](const std::string& p) { return loadObservation(p, rope_length); });
  const PreparedReplan prepared =
      withOptionNames([&] { return prepareReplan(task, plan, request); },
                      {{"observed", args.observed},
                       {"previous", args.observed + ": previous"},
                       {"previous.seconds_before", args.observed + ": previous.seconds_before"}});
  if (!quiet) {
    if (prepared.observed.flipped) {
      fmt::print(stderr, "dloplan: {}: the positions run from the rope's other end; reversed them\n",
                 args.observed);
    }
    fmt::print(
        stderr,
        "dloplan: observed rope after {} of {} steps: {:.3g} mm RMS from where the plan expected it{}\n",
        args.after, plan.schedule(task).numSteps(), 1e3 * prepared.observed.rms_to_expected,
        request.observation.previous ? ", velocities from the earlier frame" : ", at rest");
  }
  const PlanControl control = planControl(args.task, quiet, processes);
  const PlanOutcome outcome = runReplan(prepared, control);
  return writePlanOutcome(
      outcome, prepared.next, {args.output, args.render, &prepared.observed_task, args.quiet, &processes},
      [&] {
        if (args.task_output.empty()) return;  // (only the leader gets here)
        writeFileAtomically(args.task_output,
                            taskWithRope(readFile(args.task, args.task), prepared.observed.rope.shape,
                                         prepared.observed.rope.restShape()));
        if (!args.quiet) {
          fmt::print(stderr, "dloplan: wrote {} (the task of the observed rope)\n", args.task_output);
        }
      });
}

}  // namespace dloplan::cli
