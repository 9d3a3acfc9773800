// dloplan render and dloplan convergence: pictures and animations of a plan.

#include "commands.hpp"
#include "reporting.hpp"

#include <filesystem>
#include <optional>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/convergence.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::cli {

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

}  // namespace dloplan::cli
