// dloplan simulate: the plan rolled out on the nominal rope, as a trajectory file.

#include "commands.hpp"
#include "reporting.hpp"

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/trajectory.hpp"

namespace dloplan::cli {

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

}  // namespace dloplan::cli
