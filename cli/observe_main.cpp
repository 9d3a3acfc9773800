// dloplan-observe: `dloplan observe`, run by the dloplan executable (cli/main.cpp execs it), so
// that the planner's own process never loads OpenCV and its ~150 shared libraries.

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <exception>
#include <filesystem>
#include <optional>
#include <string>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/perception/observe.hpp"
#include "file_arguments.hpp"

namespace {

using dloplan::InputError;
using dloplan::lowercaseExtension;
using dloplan::writeFileAtomically;
namespace perception = dloplan::perception;
using dloplan::cli::loadNamed;
using dloplan::cli::refuseOverwritingInput;

constexpr int kInputErrorExit = 2;

struct ObserveArgs {
  std::string image;
  std::string camera;
  std::string output;
  std::string depth;       // optional 16-bit depth PNG
  std::string task;        // optional: the rope's length
  std::string previous;    // optional: an earlier polyline of the rope (which end first, hidden parts)
  std::string overlay;     // optional PNG for a person to check
  double spacing = 0.004;  // m between the written points
  bool quiet = false;
};

int runObserve(const ObserveArgs& args) {
  refuseOverwritingInput(args.output,
                         {args.image, args.camera, args.depth, args.task, args.previous, args.overlay});
  if (!args.overlay.empty()) {
    refuseOverwritingInput(args.overlay, {args.image, args.camera, args.depth, args.task, args.previous});
    if (lowercaseExtension(args.overlay) != ".png")
      throw InputError("--overlay", fmt::format("{}: the overlay is a PNG; name it .png", args.overlay));
    std::error_code ec;
    if (std::filesystem::equivalent(args.overlay, args.output, ec))
      throw InputError("--overlay", "must be another file than -o");
  }
  if (!(args.spacing > 0.0 && args.spacing <= 0.1))
    throw InputError("--spacing", fmt::format("must be in (0, 0.1] m, got {:g}", args.spacing));
  const perception::Camera camera = perception::loadCamera(args.camera);
  const perception::Image image = perception::loadImage(args.image, args.image);
  std::optional<perception::Image> depth;
  if (!args.depth.empty()) depth = perception::loadDepthImage(args.depth, args.depth);
  perception::ObserveOptions options;
  options.spacing = args.spacing;
  options.keep_debug = !args.overlay.empty();
  if (!args.task.empty()) {
    const dloplan::Task task =
        loadNamed(args.task, [](const std::string& p) { return dloplan::loadTask(p); });
    options.rope_length = task.rest_length * (task.num_masses - 1);
  }
  if (!args.previous.empty()) options.previous = perception::loadRopePolyline(args.previous, args.previous);
  const perception::DepthView depth_view = depth ? depth->depthView() : perception::DepthView{};
  const perception::Observation observation = loadNamed(args.image, [&](const std::string&) {
    return perception::observe(camera, image.view(), depth ? &depth_view : nullptr, options);
  });
  const std::string json = perception::observationToJson(observation);
  // The overlay first: when it cannot be written, no observation is either.
  if (!args.overlay.empty())
    writeFileAtomically(args.overlay, perception::overlayPng(image.view(), observation));
  writeFileAtomically(args.output, json);
  if (!args.quiet) {
    fmt::print(
        stderr,
        "dloplan: wrote {}: {} points, {:.3f} m, {} crossing{}, {} hidden span{}, rope {:.1f} px wide, "
        "{:.1f} ms\n",
        args.output, observation.positions.cols(), observation.length, observation.crossings,
        observation.crossings == 1 ? "" : "s", observation.occluded.size(),
        observation.occluded.size() == 1 ? "" : "s", observation.width_px, 1e3 * observation.seconds.total);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dloplan observe: find the rope in a top-down camera frame and write its polyline on the table: "
      "an observation file for replan --observed and calibration trials (docs/perception.md)."};
  app.name("dloplan observe");
  ObserveArgs observe;
  app.add_option("image", observe.image, "Colour frame (PNG, JPEG, ...)")->required();
  app.add_option("--camera", observe.camera,
                 "Camera file (JSON): image_size, table_points or homography, optional lens and rope colour")
      ->required();
  app.add_option("-o,--output", observe.output, "Observation file to write (JSON)")->required();
  app.add_option("--depth", observe.depth,
                 "16-bit depth PNG of the same frame (units of the camera's depth_scale)");
  app.add_option("--task", observe.task, "Task file (JSON) of this rope: its length rejects other objects");
  app.add_option(
      "--previous", observe.previous,
      "An earlier polyline of the rope (observation, task or [[x, y], ...]): which end comes first, and "
      "a prior for what is hidden");
  app.add_option("--overlay", observe.overlay,
                 "Also draw the mask, skeleton, crossings and result over the frame into OUT.png");
  app.add_option("--spacing", observe.spacing, "Distance between the written points, m (default 0.004)");
  app.add_flag("-q,--quiet", observe.quiet, "Print nothing but errors");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    fmt::print(stderr, "dloplan: error: {} (see dloplan observe --help)\n", what);
    return kInputErrorExit;
  }
  try {
    return runObserve(observe);
  } catch (const InputError& e) {
    fmt::print(stderr, "dloplan: error: {}\n", e.what());
    return kInputErrorExit;
  } catch (const std::exception& e) {
    fmt::print(stderr, "dloplan: error: {}\n", e.what());
    return 1;
  }
}
