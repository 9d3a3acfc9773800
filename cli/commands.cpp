#include "commands.hpp"

#include <fmt/format.h>

#include <filesystem>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace dloplan::cli {

namespace {

// Errors in a file are reported as "<file>: <field>: <problem>".
template <class Load>
auto loadNamed(const std::string& path, Load&& load) {
  try {
    return load(path);
  } catch (const InputError& e) {
    if (e.field() == path) throw;
    throw InputError(path, e.what());
  }
}

// Outputs never replace an input.
void refuseOverwritingInput(const std::string& output, std::initializer_list<std::string> inputs) {
  std::error_code ec;
  for (const std::string& input : inputs) {
    if (input.empty()) continue;
    if (std::filesystem::equivalent(output, input, ec)) {
      throw InputError("-o", fmt::format("{} is an input of this command; choose another output file", output));
    }
  }
}

void printWarnings(const Task& task, const std::string& path, bool quiet) {
  if (quiet) return;
  for (const std::string& w : task.warnings) fmt::print(stderr, "dloplan: warning: {}: {}\n", path, w);
}

}  // namespace

int runSimulate(const SimulateArgs& args) {
  if (args.every < 1) throw InputError("--every", fmt::format("must be at least 1, got {}", args.every));
  refuseOverwritingInput(args.output, {args.task, args.plan});
  const Task task = loadNamed(args.task, [](const std::string& p) { return loadTask(p); });
  const Plan plan = loadNamed(args.plan, [](const std::string& p) { return loadPlan(p); });
  printWarnings(task, args.task, args.quiet);
  const ControlSchedule schedule = loadNamed(args.plan, [&](const std::string&) { return plan.schedule(task); });

  const RodSystem system = restingSystem(task.material, task.nominal);
  const SymplecticEuler integrator(task.dt);
  const Trajectory trajectory =
      recordTrajectory(integrator, system.rod, system.initial, schedule, plan.theta, args.every);
  if (trajectory.diverged && !args.quiet) {
    fmt::print(stderr, "dloplan: warning: the rollout diverged at t = {:.3f} s (positions became "
               "non-finite); the trajectory stops there\n", trajectory.frames.back().time);
  }
  writeFileAtomically(args.output, trajectoryToJson(trajectory));
  if (!args.quiet) {
    fmt::print(stderr, "dloplan: wrote {} ({} frames, {:.3f} s)\n", args.output,
               trajectory.frames.size(), trajectory.frames.back().time);
  }
  return trajectory.diverged ? 3 : 0;
}

}  // namespace dloplan::cli
