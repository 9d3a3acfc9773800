// dloplan calibrate: the rod's material fitted to recorded trials.

#include "commands.hpp"
#include "planner_output.hpp"
#include "reporting.hpp"

#include <cmath>
#include <memory>
#include <sstream>

#include "dloplan/app/requests.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/observation.hpp"

namespace dloplan::cli {

namespace {

struct CalibrateArgs {
  std::string task;
  std::vector<std::string> trials;
  std::string output;
  std::string fit = "bending_stiffness,friction";
  double noise = 1e-3;  // m, the camera's
  std::optional<double> time_limit;
  bool quiet = false;
};

int runCalibrate(const CalibrateArgs& args) {
  CalibrateRequest request;
  request.trials = args.trials;
  request.noise = args.noise;
  request.time_limit = args.time_limit;
  request.fit.clear();
  std::stringstream names(args.fit);
  for (std::string name; std::getline(names, name, ',');) request.fit.push_back(name);
  withOptionNames([&] { request.validate(); });
  for (const std::string& input : args.trials) refuseOverwritingInput(args.output, {input});
  refuseOverwritingInput(args.output, {args.task});
  const Task task = loadTaskFile(args.task, args.quiet);
  const std::atomic<bool>* interrupt = catchInterrupts();
  const CalibrateOutcome outcome = withOptionNames([&] { return runCalibrate(task, request, interrupt); },
                                                   {{"model", args.task + ": model"}});
  const CalibrationSummary& summary = outcome.summary;
  if (!args.quiet) {
    for (std::size_t k = 0; k < args.trials.size(); ++k) {
      if (outcome.flipped[k] > 0) {
        fmt::print(stderr, "dloplan: {}: {} frame(s) listed from the rope's other end; reversed them\n",
                   args.trials[k], outcome.flipped[k]);
      }
    }
  }
  writeFileAtomically(args.output, calibrationToJson(summary, args.trials));
  if (!args.quiet) {
    for (const CalibrationSummary::Parameter& p : summary.parameters) {
      const std::string spread = std::isfinite(p.relative_std)
                                     ? fmt::format("± {:.2g} %", 100.0 * p.relative_std)
                                     : std::string("unbounded");
      if (p.identifiable) {
        fmt::print("{:<19} {:.4g} → {:.4g} ({})\n", toString(p.parameter), p.start, p.value, spread);
      } else {
        fmt::print("{:<19} not identifiable: {} ({}; the fit found {:.4g}); kept at {:.4g}\n",
                   toString(p.parameter), p.reason, spread, p.estimate, p.value);
      }
    }
    fmt::print("residual RMS {:.3g} mm over {} trial(s); {} iterations, {}; {:.2f} s\n",
               1e3 * summary.residual_rms, args.trials.size(), summary.iterations, summary.message,
               summary.seconds);
    fmt::print(stderr, "dloplan: wrote {}\n", args.output);
  }
  printWarnings(outcome.warnings, args.quiet);
  return outcome.status == CommandStatus::kInterrupted ? 130 : 0;  // as plan: 130 after Ctrl-C
}

}  // namespace

Command addCalibrate(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* ca = app.add_subcommand(
      "calibrate",
      "Fit the rod's material to recorded motions: what the robot did and what the camera saw "
      "(docs/closed_loop.md).");
  ca->add_option("task", args->task, "Task file (JSON): the rope, its starting material and dt")->required();
  ca->add_option("trials", args->trials,
                 "Trial files (JSON): {\"initial\": [...], \"plan\": {...}, \"observed\": [{\"time\": t, "
                 "\"positions\": [...]}, ...]}")
      ->required();
  ca->add_option("-o,--output", args->output, "Fit file to write (JSON)")->required();
  ca->add_option(
      "--fit", args->fit,
      "Comma-separated rod parameters to fit (default bending_stiffness,friction; also stretch_stiffness, "
      "friction_smoothing, mass, bending_damping, stretch_damping)");
  ca->add_option("--noise", args->noise, "The camera's noise, m (default 0.001): the least spread assumed");
  ca->add_option(
      "--time-limit", args->time_limit,
      "Stop the fit after SECONDS and write the fit so far, marked \"complete\": false (Ctrl-C too)");
  ca->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {ca, [args](const ProcessGroup& /*processes*/) { return runCalibrate(*args); }, false};
}

}  // namespace dloplan::cli
