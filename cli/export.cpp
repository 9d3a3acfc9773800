// dloplan export: the grippers' trajectories for a robot driver (.csv or .json).

#include "commands.hpp"
#include "reporting.hpp"

#include <memory>

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/export.hpp"

namespace dloplan::cli {

namespace {

struct ExportArgs {
  std::string task;
  std::string plan;
  std::string output;
  double rate = 100.0;  // Hz
  bool quiet = false;
};

int runExport(const ExportArgs& args) {
  const ExportFormat format = exportFormatFor(args.output, "-o");
  ExportRequest request;
  request.rate = args.rate;
  withOptionNames([&] { request.validate(); });
  refuseOverwritingInput(args.output, {args.task, args.plan});
  // Named, not a structured binding: clang 14 refuses one captured by a lambda.
  const TaskAndPlan loaded = loadTaskAndPlan(args.task, args.plan, args.quiet);
  const Task& task = loaded.task;
  const Plan& plan = loaded.plan;
  const ExportOutcome outcome = withOptionNames([&] { return runExport(task, plan, request); });
  printWarnings(outcome.warnings, args.quiet);
  if (!outcome.hasResult()) return failed(outcome.error);
  const GripperExport& exported = outcome.exported;
  writeFileAtomically(args.output,
                      format == ExportFormat::kCsv ? exportToCsv(exported) : exportToJson(exported));
  if (!args.quiet) {
    std::size_t samples = 0;
    for (const GripperMotion& m : exported.grippers) samples += m.samples.size();
    fmt::print(stderr, "dloplan: wrote {} ({} grippers over {} steps, {} samples at {:g} Hz, {:.3f} s)\n",
               args.output, exported.grippers.size(), plan.schedule(task).numSteps(), samples, exported.rate,
               exported.final_time);
  }
  return 0;
}

}  // namespace

Command addExport(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* ex = app.add_subcommand(
      "export",
      "Write every gripper's grasp frame over time and its grasp/release events for a robot "
      "(CSV or JSON, docs/export.md); check the task's limits.");
  ex->add_option("task", args->task, "Task file (JSON)")->required();
  ex->add_option("--plan", args->plan, "Plan file (JSON)")->required();
  ex->add_option("-o,--output", args->output, "Gripper trajectories to write: .csv or .json")->required();
  ex->add_option("--rate", args->rate, "Samples per second, at most 1/dt (default 100)");
  ex->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {ex, [args](const ProcessGroup& /*processes*/) { return runExport(*args); }, false};
}

}  // namespace dloplan::cli
