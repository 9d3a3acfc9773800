// dloplan export: the grippers' trajectories for a robot driver (.csv or .json).

#include "commands.hpp"
#include "reporting.hpp"

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/export.hpp"

namespace dloplan::cli {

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

}  // namespace dloplan::cli
