// dloplan simulate: the plan rolled out on the nominal rope, as a trajectory file.

#include "commands.hpp"
#include "reporting.hpp"

#include <memory>

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/trajectory.hpp"

namespace dloplan::cli {

namespace {

struct SimulateArgs {
  std::string task;
  std::string plan;
  std::string output;
  int every = 1;
  bool quiet = false;
};

int runSimulate(const SimulateArgs& args) {
  SimulateRequest request;
  request.every = args.every;
  withOptionNames([&] { request.validate(); });
  refuseOverwritingInput(args.output, {args.task, args.plan});
  const auto [task, plan] = loadTaskAndPlan(args.task, args.plan, args.quiet);
  const SimulateOutcome outcome = runSimulate(task, plan, request);
  printWarnings(outcome.warnings, args.quiet);
  const Trajectory& trajectory = outcome.trajectory;
  writeFileAtomically(args.output, trajectoryToJson(trajectory));
  if (!args.quiet) {
    fmt::print(stderr, "dloplan: wrote {} ({} frames, {:.3f} s)\n", args.output, trajectory.frames.size(),
               trajectory.frames.back().time);
  }
  return outcome.status == CommandStatus::kFailed ? 3 : 0;
}

}  // namespace

Command addSimulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sim =
      app.add_subcommand("simulate", "Roll out a plan on the nominal rope and write the trajectory.");
  sim->add_option("task", args->task, "Task file (JSON)")->required();
  sim->add_option("--plan", args->plan, "Plan file (JSON)")->required();
  sim->add_option("-o,--output", args->output, "Trajectory file to write (JSON)")->required();
  sim->add_option("--every", args->every, "Record every K-th time step (first and last always)");
  sim->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {sim, [args](const ProcessGroup& /*processes*/) { return runSimulate(*args); }, false};
}

}  // namespace dloplan::cli
