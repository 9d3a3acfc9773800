#include "reporting.hpp"

#include <algorithm>
#include <array>
#include <string_view>

#include "dloplan/io/atomic_file.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/render.hpp"

namespace dloplan::cli {

Task loadTaskFile(const std::string& path, bool quiet) {
  Task task = loadNamed(path, [](const std::string& p) { return loadTask(p); });
  if (!quiet) {
    for (const std::string& w : task.warnings) fmt::print(stderr, "dloplan: warning: {}: {}\n", path, w);
  }
  return task;
}

TaskAndPlan loadTaskAndPlan(const std::string& task_path, const std::string& plan_path, bool quiet) {
  Task task = loadNamed(task_path, [](const std::string& p) { return loadTask(p); });
  Plan plan = loadNamed(plan_path, [](const std::string& p) { return loadPlan(p); });
  if (!quiet) {
    for (const std::string& w : task.warnings) fmt::print(stderr, "dloplan: warning: {}: {}\n", task_path, w);
  }
  (void)loadNamed(plan_path, [&](const std::string&) { return plan.schedule(task); });  // fits the task
  return {std::move(task), std::move(plan)};
}

std::string optionFor(const std::string& field, Renamed renamed) {
  for (const auto& [from, to] : renamed) {
    if (field == from) return to;
  }
  // The requests' own fields; anything else (a file's field) keeps its name.
  static constexpr std::array<std::string_view, 18> kOptions = {
      "seed",    "time_limit",   "threads",   "after",     "observed", "perturbation_std",
      "systems", "material_std", "placement", "tolerance", "every",    "rate",
      "fit",     "noise",        "trials",    "sweep",     "search",   "rest_perturbation_std"};
  if (std::find(kOptions.begin(), kOptions.end(), field) == kOptions.end()) return field;
  std::string option = "--" + field;
  std::replace(option.begin(), option.end(), '_', '-');
  return option;
}

void pictureOrAnimation(const std::string& path, const std::string& field) {
  try {
    renderFormatFor(path, field);
  } catch (const InputError&) {
    const std::string ext = lowercaseExtension(path);
    throw InputError(field, fmt::format("{}: unknown picture format \"{}\"; use .png, .svg, .pdf or .html",
                                        path, ext.empty() ? "(no extension)" : ext));
  }
}

void checkRenderPath(const std::string& render, const std::string& output,
                     std::initializer_list<std::string> inputs) {
  if (render.empty()) return;
  if (!isAnimationPath(render)) pictureOrAnimation(render, "--render");  // before planning
  refuseOverwritingInput(render, inputs);
  if (render == output) throw InputError("--render", "must differ from -o");
}

void printWarnings(const std::vector<std::string>& lines, bool quiet) {
  if (quiet) return;
  for (const std::string& line : lines) fmt::print(stderr, "dloplan: warning: {}\n", line);
}

int failed(const std::string& what) {
  fmt::print(stderr, "dloplan: error: {}\n", what);
  return 3;
}

}  // namespace dloplan::cli
