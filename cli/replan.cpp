// dloplan replan: the rest of a plan refined from where the camera saw the rope
// (docs/closed_loop.md).

#include "commands.hpp"
#include "planner_output.hpp"
#include "reporting.hpp"

#include <memory>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/observation.hpp"

namespace dloplan::cli {

namespace {

struct ReplanArgs {
  std::string task;
  std::string plan;
  std::string observed;
  int after = 0;  // grasp steps of the plan already executed
  std::string output;
  std::string task_output;  // optional: the task of the observed rope, for simulate/evaluate/render
  bool search = false;
  bool thorough = false;                   // the task's budget
  std::optional<double> perturbation_std;  // default: ReplanOptions'
  std::optional<std::uint64_t> seed;
  std::optional<double> time_limit;
  std::string render;
  int threads = 0;
  bool quiet = false;
  bool reproducible = false;
};

int runReplan(const ReplanArgs& args, const ProcessGroup& processes) {
  ReplanRequest request;
  request.after = args.after;
  request.search = args.search;
  request.thorough = args.thorough;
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

}  // namespace

Command addReplan(CLI::App& app) {
  auto args = std::make_shared<ReplanArgs>();
  CLI::App* rp = app.add_subcommand(
      "replan",
      "After some grasp steps of a plan have run: refine the rest of it from where the camera saw the rope "
      "(docs/closed_loop.md).");
  rp->add_option("task", args->task, "Task file (JSON) of the plan")->required();
  rp->add_option("--plan", args->plan, "Plan file (JSON) being executed")->required();
  rp->add_option("--observed", args->observed,
                 "Observation file (JSON): {\"positions\": [[x, y], ...]}, optionally an earlier frame")
      ->required();
  rp->add_option("--after", args->after, "How many grasp steps of the plan have run")->required();
  rp->add_option("-o,--output", args->output, "Plan of the remaining steps to write (JSON)")->required();
  rp->add_option("--task-out", args->task_output,
                 "Also write the task of the observed rope (for simulate, evaluate, render of the new plan)");
  rp->add_flag("--search", args->search, "Also re-choose the remaining grasp points (MPPI over them first)");
  rp->add_flag("--thorough", args->thorough,
               "Refine with the task's budget (its systems, iterations and dt) instead of a replan's "
               "(docs/closed_loop.md)");
  rp->add_option(
      "--perturbation-std", args->perturbation_std,
      "σ (rad) of the perturbed copies around the observed rope (default 0.05: the camera's uncertainty)");
  rp->add_option("--seed", args->seed, "Seed of the perturbed systems (default: the task's robust.seed)")
      ->check(seedCheck());
  rp->add_option("--threads", args->threads, "Worker threads (default: all cores)");
  rp->add_option("--time-limit", args->time_limit, "Stop after S seconds and write the best plan so far");
  rp->add_option("--render", args->render, "Also draw the new plan into OUT.png|OUT.svg|OUT.pdf|OUT.html");
  rp->add_flag("--reproducible", args->reproducible, "No wall-clock times in the plan: byte-identical runs");
  rp->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {rp, [args](const ProcessGroup& processes) { return runReplan(*args, processes); }, true};
}

}  // namespace dloplan::cli
