// dloplan: robust manipulation planning for deformable linear objects.

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "commands.hpp"
#include "dloplan/app/requests.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/common/process_group.hpp"

namespace {
constexpr int kInputErrorExit = 2;

// A seed is a whole number; its range is the request's check (dloplan::kMaxSeed).
const CLI::Validator kSeed(
    [](const std::string& text) -> std::string {
      std::size_t used = 0;
      try {
        (void)std::stoull(text, &used);
      } catch (...) {
        used = 0;
      }
      if (used == 0 || used != text.size() || text.front() == '-') return dloplan::seedProblem(text);
      return "";
    },
    "SEED");
}  // namespace

// `dloplan observe ...` runs `dloplan-observe ...` from this executable's folder.
int execObserve(int argc, char** argv) {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::filesystem::path observe =
      (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "dloplan-observe";
  std::vector<char*> args;
  std::string program = observe.string();
  args.push_back(program.data());
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(program.c_str(), args.data());
  fmt::print(
      stderr,
      "dloplan: error: observe: {} cannot be run ({}); it is built with the perception library (OpenCV, "
      "-DDLOPLAN_PERCEPTION=ON)\n",
      program, std::strerror(errno));
  return kInputErrorExit;
}

int main(int argc, char** argv) {
  if (argc >= 2 && std::string_view(argv[1]) == "observe") return execObserve(argc, argv);
  CLI::App app{
      "dloplan: plans how a robot grasps and drags a rope, cable or band into a goal "
      "shape, robustly to how the real rope starts."};
  app.set_version_flag("--version", std::string("dloplan ") + DLOPLAN_VERSION);
  app.require_subcommand(1);

  dloplan::cli::SimulateArgs simulate;
  CLI::App* sim =
      app.add_subcommand("simulate", "Roll out a plan on the nominal rope and write the trajectory.");
  sim->add_option("task", simulate.task, "Task file (JSON)")->required();
  sim->add_option("--plan", simulate.plan, "Plan file (JSON)")->required();
  sim->add_option("-o,--output", simulate.output, "Trajectory file to write (JSON)")->required();
  sim->add_option("--every", simulate.every, "Record every K-th time step (first and last always)");
  sim->add_flag("-q,--quiet", simulate.quiet, "Print nothing but errors");

  dloplan::cli::PlanArgs plan;
  CLI::App* pl =
      app.add_subcommand("plan", "Algorithm 1: search the grasp sequences, refine the best, write the plan.");
  pl->add_option("task", plan.task, "Task file (JSON)")->required();
  pl->add_option("-o,--output", plan.output, "Plan file to write (JSON)")->required();
  pl->add_option("--seed", plan.seed, "Seed of the perturbed systems (default: the task's robust.seed)")
      ->check(kSeed);
  pl->add_option("--threads", plan.threads, "Worker threads (default: all cores)");
  pl->add_option("--render", plan.render,
                 "Also draw the plan into OUT.png|OUT.svg|OUT.pdf|OUT.html (as dloplan render)");
  pl->add_option("--time-limit", plan.time_limit,
                 "Stop the search and refinement after SECONDS and write the best plan so far");
  pl->add_flag("--reproducible", plan.reproducible,
               "Write wall-clock times as null and leave out the thread count, so that the same task "
               "and seed give a byte-identical plan");
  pl->add_flag("-q,--quiet", plan.quiet, "Print nothing but errors");

  dloplan::cli::ReplanArgs replan;
  CLI::App* rp = app.add_subcommand(
      "replan",
      "After some grasp steps of a plan have run: refine the rest of it from where the camera saw the rope "
      "(docs/closed_loop.md).");
  rp->add_option("task", replan.task, "Task file (JSON) of the plan")->required();
  rp->add_option("--plan", replan.plan, "Plan file (JSON) being executed")->required();
  rp->add_option("--observed", replan.observed,
                 "Observation file (JSON): {\"positions\": [[x, y], ...]}, optionally an earlier frame")
      ->required();
  rp->add_option("--after", replan.after, "How many grasp steps of the plan have run")->required();
  rp->add_option("-o,--output", replan.output, "Plan of the remaining steps to write (JSON)")->required();
  rp->add_option("--task-out", replan.task_output,
                 "Also write the task of the observed rope (for simulate, evaluate, render of the new plan)");
  rp->add_flag("--search", replan.search, "Also re-choose the remaining grasp points (MPPI over them first)");
  rp->add_option(
      "--perturbation-std", replan.perturbation_std,
      "σ (rad) of the perturbed copies around the observed rope (default 0.05: the camera's uncertainty)");
  rp->add_option("--seed", replan.seed, "Seed of the perturbed systems (default: the task's robust.seed)")
      ->check(kSeed);
  rp->add_option("--threads", replan.threads, "Worker threads (default: all cores)");
  rp->add_option("--time-limit", replan.time_limit, "Stop after S seconds and write the best plan so far");
  rp->add_option("--render", replan.render, "Also draw the new plan into OUT.png|OUT.svg|OUT.pdf|OUT.html");
  rp->add_flag("--reproducible", replan.reproducible, "No wall-clock times in the plan: byte-identical runs");
  rp->add_flag("-q,--quiet", replan.quiet, "Print nothing but errors");

  // `observe` is its own executable beside this one (cli/observe_main.cpp): OpenCV stays out of
  // the planner's process. Listed here for --help; run by exec before parsing.
  app.add_subcommand(
         "observe",
         "Find the rope in a top-down camera frame and write its polyline on the table: an observation "
         "file for replan --observed and calibration trials (dloplan observe --help; docs/perception.md).")
      ->prefix_command()
      ->allow_extras();

  dloplan::cli::CalibrateArgs calibrate;
  CLI::App* ca = app.add_subcommand(
      "calibrate",
      "Fit the rod's material to recorded motions: what the robot did and what the camera saw "
      "(docs/closed_loop.md).");
  ca->add_option("task", calibrate.task, "Task file (JSON): the rope, its starting material and dt")
      ->required();
  ca->add_option("trials", calibrate.trials,
                 "Trial files (JSON): {\"initial\": [...], \"plan\": {...}, \"observed\": [{\"time\": t, "
                 "\"positions\": [...]}, ...]}")
      ->required();
  ca->add_option("-o,--output", calibrate.output, "Fit file to write (JSON)")->required();
  ca->add_option(
      "--fit", calibrate.fit,
      "Comma-separated rod parameters to fit (default bending_stiffness,friction; also stretch_stiffness, "
      "friction_smoothing, mass, bending_damping, stretch_damping)");
  ca->add_option("--noise", calibrate.noise,
                 "The camera's noise, m (default 0.001): the least spread assumed");
  ca->add_option(
      "--time-limit", calibrate.time_limit,
      "Stop the fit after SECONDS and write the fit so far, marked \"complete\": false (Ctrl-C too)");
  ca->add_flag("-q,--quiet", calibrate.quiet, "Print nothing but errors");

  dloplan::cli::EvaluateArgs evaluate;
  CLI::App* ev =
      app.add_subcommand("evaluate", "Apply a plan to new perturbed ropes and report its robustness.");
  ev->add_option("task", evaluate.task, "Task file (JSON)")->required();
  ev->add_option("--plan", evaluate.plan, "Plan file (JSON)")->required();
  ev->add_option("-o,--output", evaluate.output, "Evaluation file to write (JSON)")->required();
  ev->add_option("--systems", evaluate.systems, "Number of new perturbed systems");
  ev->add_option("--seed", evaluate.seed, "Seed of the new systems (default: the task's robust.seed)")
      ->check(kSeed);
  ev->add_option(
      "--perturbation-std", evaluate.perturbation_std,
      "Std of the new ropes' edge-direction offsets, rad (default: the task's robust.perturbation_std)");
  ev->add_option("--material-std", evaluate.material_std,
                 "Relative (log-normal) std of the new ropes' bending stiffness and friction (default: the "
                 "task's robust.bending_std and robust.friction_std)");
  ev->add_option(
      "--placement", evaluate.placement,
      "Where a new rope lies: rigid_fit (best rigid fit onto the task's rope) or from_start (rebuilt "
      "from mass 0, the paper's) (default: the task's robust.placement)");
  ev->add_option("--tolerance", evaluate.tolerance,
                 "RMS distance to the target, m, within which a rope counts as a success (default 0.01)");
  ev->add_flag("--sweep", evaluate.sweep,
               "Also evaluate at perturbation std 1e-4, 1e-3, 1e-2, 0.1 and 0.2 rad: one line each");
  ev->add_option("--plot", evaluate.plot, "With --sweep: draw it into OUT.png|OUT.svg|OUT.pdf");
  ev->add_option("--compare", evaluate.compare,
                 "With --plot: an earlier evaluation file written with --sweep, drawn beside this one");
  ev->add_option("--threads", evaluate.threads, "Worker threads (default: all cores)");
  ev->add_flag("-q,--quiet", evaluate.quiet, "Print nothing on stdout, nothing but errors on stderr");

  dloplan::cli::RenderArgs render;
  CLI::App* rd = app.add_subcommand(
      "render",
      "Draw a plan: initial, target, final and perturbed shapes, gripper paths (PNG, SVG, PDF), or "
      "animate it in one self-contained HTML file.");
  rd->add_option("task", render.task, "Task file (JSON)")->required();
  rd->add_option("--plan", render.plan, "Plan file (JSON)")->required();
  rd->add_option("-o,--output", render.output, "Picture to write: .png, .svg, .pdf, or .html (animation)")
      ->required();
  rd->add_option("--width", render.width, "Width in pixels (default 1200)");
  rd->add_option("--height", render.height, "Height in pixels (default 800)");
  rd->add_option("--layers", render.layers,
                 "Comma-separated layers to draw: initial, target, final, ensemble, grippers, ghosts, "
                 "scale, legend, limits (default: all)");
  rd->add_option("--fps", render.fps,
                 "Animation frames per second of simulated time, .html only (default 50)");
  rd->add_option("--observed", render.observed,
                 "Observation file (as for replan) to draw over the animation from the end of step --after, "
                 ".html only");
  rd->add_option("--after", render.after, "Grasp steps run when the rope was observed (with --observed)");
  rd->add_flag("-q,--quiet", render.quiet, "Print nothing but errors");

  dloplan::cli::ConvergenceArgs convergence;
  CLI::App* cv = app.add_subcommand(
      "convergence",
      "Plot the cost per iteration from a plan's records: MPPI per sequence, then Gauss–Newton (PNG, SVG, "
      "PDF; log scale).");
  cv->add_option("plan", convergence.plan, "Plan file (JSON) written by `dloplan plan`")->required();
  cv->add_option("--compare", convergence.compare,
                 "Another plan of the same task whose Gauss–Newton curve is drawn from the same start");
  cv->add_option("-o,--output", convergence.output,
                 "Picture to write: .png, .svg, .pdf, or .html (animation)")
      ->required();
  cv->add_option("--width", convergence.width, "Width in pixels (default 1200)");
  cv->add_option("--height", convergence.height, "Height in pixels (default 800)");
  cv->add_flag("-q,--quiet", convergence.quiet, "Print nothing but errors");

  dloplan::cli::ExportArgs exporting;
  CLI::App* ex = app.add_subcommand(
      "export",
      "Write every gripper's grasp frame over time and its grasp/release events for a robot "
      "(CSV or JSON, docs/export.md); check the task's limits.");
  ex->add_option("task", exporting.task, "Task file (JSON)")->required();
  ex->add_option("--plan", exporting.plan, "Plan file (JSON)")->required();
  ex->add_option("-o,--output", exporting.output, "Gripper trajectories to write: .csv or .json")->required();
  ex->add_option("--rate", exporting.rate, "Samples per second, at most 1/dt (default 100)");
  ex->add_flag("-q,--quiet", exporting.quiet, "Print nothing but errors");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // One line, like every other input error (CLI11's own report adds a second line).
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    fmt::print(stderr, "dloplan: error: {} (see dloplan --help)\n", what);
    return kInputErrorExit;
  }

  // Under mpirun, plan and replan run on every process and split the work (docs/scaling.md);
  // any other command runs on the first process alone. Without mpirun nothing touches MPI.
  std::unique_ptr<dloplan::ProcessGroup> processes;
  // An error on one process of several ends them all (MPI_Abort): the others may be waiting
  // for it in a collective. Each says why, so that the reason is seen whichever ends first.
  const auto fail = [&](const std::string& what, int code) {
    if (processes && processes->distributed()) {
      fmt::print(stderr, "dloplan: error{}: {}\n",
                 processes->leader() ? std::string() : fmt::format(" (process {})", processes->rank()), what);
      std::fflush(stderr);
      processes->abort(code);
    }
    fmt::print(stderr, "dloplan: error: {}\n", what);
    return code;
  };
  try {
    if (pl->parsed() || rp->parsed()) {
      processes = dloplan::ProcessGroup::fromEnvironment();
    } else if (dloplan::ProcessGroup::launchedByMpirun() && dloplan::ProcessGroup::launcherRank() != 0) {
      return 0;
    }
    if (sim->parsed()) return dloplan::cli::runSimulate(simulate);
    if (pl->parsed()) return dloplan::cli::runPlan(plan, *processes);
    if (rp->parsed()) return dloplan::cli::runReplan(replan, *processes);
    if (ev->parsed()) return dloplan::cli::runEvaluate(evaluate);
    if (ca->parsed()) return dloplan::cli::runCalibrate(calibrate);
    if (rd->parsed()) return dloplan::cli::runRender(render);
    if (ex->parsed()) return dloplan::cli::runExport(exporting);
    if (cv->parsed()) return dloplan::cli::runConvergence(convergence);
  } catch (const dloplan::InputError& e) {
    return fail(e.what(), kInputErrorExit);
  } catch (const std::exception& e) {
    return fail(e.what(), 1);
  }
  return kInputErrorExit;
}
