// dloplan evaluate: the plan on new perturbed ropes (the share within a tolerance), optionally
// over perturbation sizes (a sweep, drawn).

#include "commands.hpp"
#include "reporting.hpp"

#include <cmath>
#include <filesystem>
#include <memory>

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/evaluation_file.hpp"
#include "dloplan/render/render.hpp"
#include "dloplan/render/sweep.hpp"

namespace dloplan::cli {

namespace {

struct EvaluateArgs {
  std::string task;
  std::string plan;
  std::string output;
  int systems = 32;
  std::optional<std::uint64_t> seed;
  std::optional<double> perturbation_std;       // default: the task's robust.perturbation_std
  std::optional<double> rest_perturbation_std;  // default: the task's robust.rest_perturbation_std
  std::optional<double> material_std;           // default: the task's robust.bending_std, friction_std
  std::string placement;                        // default: the task's robust.placement
  double tolerance = 0.01;                      // m
  bool sweep = false;
  std::string plot;     // sweep picture (.png, .svg, .pdf); needs --sweep
  std::string compare;  // an earlier evaluation file with a sweep, drawn beside this one
  int threads = 0;
  bool quiet = false;
};

std::string millimetres(double metres) {
  return std::isfinite(metres) ? fmt::format("{:.3g} mm", 1e3 * metres) : std::string("-");
}

// One line of the summary.
std::string evaluationLine(const EvaluationResult& r) {
  const int successes = static_cast<int>(std::lround(r.success_rate * r.systems));
  return fmt::format(
      "success {:.0f} % ({} of {} within {} RMS), RMS median {}, p90 {}, max {}; terminal cost {:.4g} ± "
      "{:.4g}{}",
      100.0 * r.success_rate, successes, r.systems, millimetres(r.tolerance), millimetres(r.median_rms),
      millimetres(r.p90_rms), millimetres(r.max_rms), r.mean_terminal_cost, r.std_terminal_cost,
      r.diverged > 0 ? fmt::format(" ({} diverged)", r.diverged) : "");
}

int runEvaluate(const EvaluateArgs& args) {
  EvaluateRequest request;
  request.systems = args.systems;
  request.seed = args.seed;
  request.perturbation_std = args.perturbation_std;
  request.rest_perturbation_std = args.rest_perturbation_std;
  request.material_std = args.material_std;
  request.placement = args.placement;
  request.tolerance = args.tolerance;
  request.sweep = args.sweep;
  request.threads = args.threads;
  withOptionNames([&] { request.validate(); });
  if (!args.plot.empty()) {
    if (!args.sweep) throw InputError("--plot", "draws a sweep: add --sweep");
    renderFormatFor(args.plot, "--plot");
    refuseOverwritingInput(args.plot, {args.task, args.plan, args.compare});
    if (args.plot == args.output) throw InputError("--plot", "must differ from -o");
  }
  if (!args.compare.empty() && args.plot.empty()) throw InputError("--compare", "is drawn by --plot: add it");
  refuseOverwritingInput(args.output, {args.task, args.plan, args.compare});
  const auto [task, plan] = loadTaskAndPlan(args.task, args.plan, args.quiet);
  std::vector<SweepPoint> compared;
  if (!args.compare.empty())
    compared = loadNamed(args.compare, [](const std::string& p) { return loadSweep(p); });

  const EvaluateOutcome outcome = runEvaluate(task, plan, request);
  printWarnings(outcome.warnings, args.quiet);
  if (!outcome.hasResult()) return failed(outcome.error);
  const EvaluationReport& report = outcome.report;
  writeFileAtomically(args.output, evaluationToJson(report));
  if (!args.plot.empty()) {
    std::vector<SweepCurve> curves{{std::filesystem::path(args.plan).filename().string(), report.sweep}};
    if (!compared.empty())
      curves.push_back({std::filesystem::path(args.compare).filename().string(), compared});
    renderSweepToFile(curves, SweepPlotOptions{}, args.plot);
  }
  if (!args.quiet) {
    const EnsembleOptions& s = report.options.systems;
    const EvaluationResult& r = report.result;
    const std::string rest =
        s.restStd() == s.perturbation_std ? "" : fmt::format(", rest shape {:g} rad", s.restStd());
    fmt::print("{} new ropes (σ {:g} rad{}, α std {:g}, μ std {:g}, {}, seed {}): {}\n", r.systems,
               s.perturbation_std, rest, s.bending_std, s.friction_std, toString(s.placement), s.seed,
               evaluationLine(r));
    for (const SweepPoint& p : report.sweep)
      fmt::print("  σ {:<6g} {}\n", p.perturbation_std, evaluationLine(p.result));
    fmt::print(stderr, "dloplan: wrote {}{}\n", args.output, args.plot.empty() ? "" : " and " + args.plot);
  }
  return 0;
}

}  // namespace

Command addEvaluate(CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* ev =
      app.add_subcommand("evaluate", "Apply a plan to new perturbed ropes and report its robustness.");
  ev->add_option("task", args->task, "Task file (JSON)")->required();
  ev->add_option("--plan", args->plan, "Plan file (JSON)")->required();
  ev->add_option("-o,--output", args->output, "Evaluation file to write (JSON)")->required();
  ev->add_option("--systems", args->systems, "Number of new perturbed systems");
  ev->add_option("--seed", args->seed, "Seed of the new systems (default: the task's robust.seed)")
      ->check(seedCheck());
  ev->add_option(
      "--perturbation-std", args->perturbation_std,
      "Std of the new ropes' edge-direction offsets, rad (default: the task's robust.perturbation_std)");
  ev->add_option(
      "--rest-perturbation-std", args->rest_perturbation_std,
      "Std of the new ropes' rest-shape edge-direction offsets, rad, from the same draws (default: "
      "the task's robust.rest_perturbation_std, or the shape's: each rope rests where it lies)");
  ev->add_option("--material-std", args->material_std,
                 "Relative (log-normal) std of the new ropes' bending stiffness and friction (default: the "
                 "task's robust.bending_std and robust.friction_std)");
  ev->add_option(
      "--placement", args->placement,
      "Where a new rope lies: rigid_fit (best rigid fit onto the task's rope) or from_start (rebuilt "
      "from mass 0, the paper's) (default: the task's robust.placement)");
  ev->add_option("--tolerance", args->tolerance,
                 "RMS distance to the target, m, within which a rope counts as a success (default 0.01)");
  ev->add_flag("--sweep", args->sweep,
               "Also evaluate at perturbation std 1e-4, 1e-3, 1e-2, 0.1 and 0.2 rad: one line each");
  ev->add_option("--plot", args->plot, "With --sweep: draw it into OUT.png|OUT.svg|OUT.pdf");
  ev->add_option("--compare", args->compare,
                 "With --plot: an earlier evaluation file written with --sweep, drawn beside this one");
  ev->add_option("--threads", args->threads, "Worker threads (default: all cores)");
  ev->add_flag("-q,--quiet", args->quiet, "Print nothing on stdout, nothing but errors on stderr");
  return {ev, [args](const ProcessGroup& /*processes*/) { return runEvaluate(*args); }, false};
}

}  // namespace dloplan::cli
