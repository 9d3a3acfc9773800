// dloplan render and dloplan convergence: pictures and animations of a plan.

#include "commands.hpp"
#include "reporting.hpp"

#include <filesystem>
#include <memory>
#include <optional>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/convergence.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::cli {

namespace {

struct RenderArgs {
  std::string task;
  std::string plan;
  std::string output;
  int width = 1200;
  int height = 800;
  std::string layers = "all";
  std::optional<double> fps;  // HTML only
  std::string observed;       // HTML only: an observation file, drawn from the end of step `after`
  std::optional<int> after;
  bool quiet = false;
};

struct ConvergenceArgs {
  std::string plan;
  std::string compare;  // empty: none
  std::string output;
  int width = 1200;
  int height = 800;
  bool quiet = false;
};

int runRender(const RenderArgs& args) {
  RenderOptions options;
  options.width = args.width;
  options.height = args.height;
  options.layers = parseRenderLayers(args.layers, "--layers");
  const bool animation = isAnimationPath(args.output);
  if (!animation) {
    pictureOrAnimation(args.output, "-o");
    if (args.fps) throw InputError("--fps", "only for an animation (-o OUT.html)");
    if (!args.observed.empty()) throw InputError("--observed", "only for an animation (-o OUT.html)");
  }
  if (args.after && args.observed.empty())
    throw InputError("--observed", "needed with --after: the observation to draw");
  if (!args.after && !args.observed.empty()) {
    throw InputError("--after",
                     "needed with --observed: how many grasp steps had run when the rope was seen");
  }
  refuseOverwritingInput(args.output, {args.task, args.plan, args.observed});
  if (animation) {
    AnimationOptions animation_options;
    animation_options.layers = options.layers;
    if (args.fps) animation_options.fps = *args.fps;
    checkAnimationOptions(animation_options);  // before the files are read, as every option
    const auto [task, plan] = loadTaskAndPlan(args.task, args.plan, args.quiet);
    const ControlSchedule schedule = plan.schedule(task);
    Animation a = buildAnimation(task, plan, animation_options);
    if (!args.observed.empty()) {
      if (*args.after < 0 || *args.after > schedule.numSteps()) {
        throw InputError("--after",
                         fmt::format("the plan has {} grasp steps, so 0 to {} of them can have run; got {}",
                                     schedule.numSteps(), schedule.numSteps(), *args.after));
      }
      const double rope_length = task.rest_length * (task.num_masses - 1);
      const RopeObservation observation =
          loadNamed(args.observed, [&](const std::string& p) { return loadObservation(p, rope_length); });
      a.observations.push_back({schedule.stepStart(*args.after), observation.points});
    }
    writeFileAtomically(args.output, animationHtml(a));
    if (!args.quiet) {
      fmt::print(stderr, "dloplan: wrote {} ({} bytes)\n", args.output,
                 std::filesystem::file_size(args.output));
    }
    return 0;
  }
  const auto [task, plan] = loadTaskAndPlan(args.task, args.plan, args.quiet);
  renderPlanToFile(task, plan, options, args.output);
  if (!args.quiet) {
    fmt::print(stderr, "dloplan: wrote {} ({} × {})\n", args.output, options.width, options.height);
  }
  return 0;
}

int runConvergence(const ConvergenceArgs& args) {
  ConvergenceOptions options;
  options.width = args.width;
  options.height = args.height;
  renderFormatFor(args.output, "-o");
  refuseOverwritingInput(args.output, {args.plan, args.compare});
  const Plan plan = loadNamed(args.plan, [](const std::string& p) { return loadPlan(p); });
  const ConvergenceSource source{&plan, std::filesystem::path(args.plan).filename().string(), args.plan};
  std::optional<Plan> other;
  ConvergenceSource compare;
  if (!args.compare.empty()) {
    other = loadNamed(args.compare, [](const std::string& p) { return loadPlan(p); });
    compare = {&*other, std::filesystem::path(args.compare).filename().string(), args.compare};
  }
  renderConvergenceToFile(source, other ? &compare : nullptr, options, args.output);
  if (!args.quiet) {
    fmt::print(stderr, "dloplan: wrote {} ({} × {})\n", args.output, options.width, options.height);
  }
  return 0;
}

}  // namespace

Command addRender(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* rd = app.add_subcommand(
      "render",
      "Draw a plan: initial, target, final and perturbed shapes, gripper paths (PNG, SVG, PDF), or "
      "animate it in one self-contained HTML file.");
  rd->add_option("task", args->task, "Task file (JSON)")->required();
  rd->add_option("--plan", args->plan, "Plan file (JSON)")->required();
  rd->add_option("-o,--output", args->output, "Picture to write: .png, .svg, .pdf, or .html (animation)")
      ->required();
  rd->add_option("--width", args->width, "Width in pixels (default 1200)");
  rd->add_option("--height", args->height, "Height in pixels (default 800)");
  rd->add_option("--layers", args->layers,
                 "Comma-separated layers to draw: initial, target, final, ensemble, grippers, ghosts, "
                 "scale, legend, limits (default: all)");
  rd->add_option("--fps", args->fps,
                 "Animation frames per second of simulated time, .html only (default 50)");
  rd->add_option("--observed", args->observed,
                 "Observation file (as for replan) to draw over the animation from the end of step --after, "
                 ".html only");
  rd->add_option("--after", args->after, "Grasp steps run when the rope was observed (with --observed)");
  rd->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {rd, [args](const ProcessGroup& /*processes*/) { return runRender(*args); }, false};
}

Command addConvergence(CLI::App& app) {
  auto args = std::make_shared<ConvergenceArgs>();
  CLI::App* cv = app.add_subcommand(
      "convergence",
      "Plot the cost per iteration from a plan's records: MPPI per sequence, then Gauss–Newton (PNG, SVG, "
      "PDF; log scale).");
  cv->add_option("plan", args->plan, "Plan file (JSON) written by `dloplan plan`")->required();
  cv->add_option("--compare", args->compare,
                 "Another plan of the same task whose Gauss–Newton curve is drawn from the same start");
  cv->add_option("-o,--output", args->output, "Picture to write: .png, .svg, .pdf, or .html (animation)")
      ->required();
  cv->add_option("--width", args->width, "Width in pixels (default 1200)");
  cv->add_option("--height", args->height, "Height in pixels (default 800)");
  cv->add_flag("-q,--quiet", args->quiet, "Print nothing but errors");
  return {cv, [args](const ProcessGroup& /*processes*/) { return runConvergence(*args); }, false};
}

}  // namespace dloplan::cli
