// dloplan plan: Algorithm 1 on a task file, the plan written (docs/files.md).

#include "commands.hpp"
#include "planner_output.hpp"
#include "reporting.hpp"

#include <memory>

namespace dloplan::cli {

namespace {

struct PlanArgs {
  std::string task;
  std::string output;
  std::optional<std::uint64_t> seed;
  std::optional<double> time_limit;
  std::string render;  // optional picture of the plan, written beside it
  int threads = 0;
  bool quiet = false;
  bool reproducible = false;  // no wall-clock times or thread count in the plan
};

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

}  // namespace

Command addPlan(CLI::App& app) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* pl = app.add_subcommand(
      "plan", "Algorithm 1: search the grasp sequences, refine the best, write the plan.");
  pl->add_option("task", args->task, "Task file (JSON)")->required();
  pl->add_option("-o,--output", args->output, "Plan file to write (JSON)")->required();
  pl->add_option("--seed", args->seed, "Seed of the perturbed systems (default: the task's robust.seed)")
      ->check(seedCheck());
  pl->add_option("--threads", args->threads, "Worker threads (default: all cores)");
  pl->add_option("--render", args->render,
                 "Also draw the plan into OUT.png|OUT.svg|OUT.pdf|OUT.html (as dloplan render)");
  pl->add_option("--time-limit", args->time_limit,
                 "Stop the search and refinement after SECONDS and write the best plan so far");
  pl->add_flag("--reproducible", args->reproducible,
               "Write wall-clock times as null and leave out the thread count, so that the same task "
               "and seed give a byte-identical plan");
  pl->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {pl, [args](const ProcessGroup& processes) { return runPlan(*args, processes); }, true};
}

}  // namespace dloplan::cli
