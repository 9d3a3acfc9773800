#include "dloplan/render/animation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "dloplan/common/error.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "limits_outline.hpp"
#include "palette.hpp"

namespace dloplan {

namespace {

namespace palette = render_detail::palette;

// Positions are written as whole multiples of this (0.1 mm): far below what a screen shows,
// and small integers keep the file small.
constexpr double kUnit = 1e-4;
// Beyond this a finite position is treated as diverged (it would not fit the integer coding).
constexpr double kMaxCoordinate = 1e5;

bool representable(const Eigen::Matrix2Xd& x) {
  return x.allFinite() && x.cwiseAbs().maxCoeff() <= kMaxCoordinate;
}

std::vector<long> quantized(const Eigen::Matrix2Xd& x) {
  std::vector<long> out;
  out.reserve(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    out.push_back(std::lround(x(0, i) / kUnit));
    out.push_back(std::lround(x(1, i) / kUnit));
  }
  return out;
}

// Frame 0 absolute, every later frame as the difference to the one before, all in kUnit:
// a rope moves a few millimetres between frames, so most numbers have one or two digits.
nlohmann::json deltaCoded(const std::vector<Eigen::Matrix2Xd>& frames) {
  nlohmann::json out = nlohmann::json::array();
  std::vector<long> previous;
  for (const Eigen::Matrix2Xd& x : frames) {
    const std::vector<long> q = quantized(x);
    for (std::size_t i = 0; i < q.size(); ++i) out.push_back(previous.empty() ? q[i] : q[i] - previous[i]);
    previous = q;
  }
  return out;
}

nlohmann::json layersJson(unsigned layers) {
  return {{"initial", (layers & kLayerInitial) != 0},   {"target", (layers & kLayerTarget) != 0},
          {"ensemble", (layers & kLayerEnsemble) != 0}, {"grippers", (layers & kLayerGrippers) != 0},
          {"scale", (layers & kLayerScale) != 0},       {"legend", (layers & kLayerLegend) != 0}};
}

// JSON inside <script type="application/json">: only "</script" or "<!--" could end it early,
// so every '<' (which JSON has only inside strings) becomes its \u escape.
std::string scriptSafe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (const char c : json) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

// The page around the data (animation_page.html) and its app (animation_app.js), embedded at
// build time (cmake/embed_text.cmake). Plain canvas 2D and DOM, no library: the file must work
// offline and stay readable. window.dloplan exposes the state for tests and scripts
// (docs/render.md).
#include "render/animation_app.js.inc"
#include "render/animation_page.html.inc"

// The page before and after its data: the app in place of @APP@, with the palette's colours in
// place of its @COLOURS@, @STEP_COLOURS@ and @ARM_COLOURS@.
struct Page {
  std::string head;
  std::string tail;
};

const Page& page() {
  static const Page parts = [] {
    using palette::css;
    std::string steps;
    for (const unsigned c : palette::kSteps)
      steps += fmt::format("{}\"{}\"", steps.empty() ? "" : ", ", css(c));
    std::string arms;
    for (const unsigned c : palette::kArms) arms += fmt::format("{}\"{}\"", arms.empty() ? "" : ", ", css(c));
    const std::string colours = fmt::format(
        "{{ initial: \"{}\", target: \"{}\", rope: \"{}\", ensemble: \"{}\", camera: \"{}\", workspace: "
        "\"{}\" }}",
        css(palette::kInitial), css(palette::kTarget), css(palette::kInk), css(palette::kEnsemble),
        css(palette::kCamera), css(palette::kWorkspace));
    const auto put = [](std::string& text, std::string_view marker, std::string_view value) {
      const std::size_t at = text.find(marker);
      DLOPLAN_ASSERT(at != std::string::npos, "the page has its markers");
      text.replace(at, marker.size(), value);
    };
    std::string app(kAnimationApp);
    put(app, "@COLOURS@", colours);
    put(app, "@STEP_COLOURS@", "[" + steps + "]");
    put(app, "@ARM_COLOURS@", "[" + arms + "]");
    std::string text(kAnimationPage);
    put(text, "@APP@", app);
    const std::size_t data = text.find("@DATA@");
    DLOPLAN_ASSERT(data != std::string::npos, "the page has a place for its data");
    return Page{text.substr(0, data), text.substr(data + std::string_view("@DATA@").size())};
  }();
  return parts;
}

}  // namespace

void checkAnimationOptions(const AnimationOptions& options) {
  if (!std::isfinite(options.fps) || options.fps < 1.0 || options.fps > 1000.0) {
    throw InputError("--fps",
                     fmt::format("must be between 1 and 1000 frames per second, got {}", options.fps));
  }
}

Animation buildAnimation(const Task& task, const Plan& plan, const AnimationOptions& options) {
  checkAnimationOptions(options);
  const ControlSchedule schedule = plan.schedule(task);
  const Dynamics integrator = task.dynamics();  // the task's model, full or abstracted
  const std::vector<RodSystem> ensemble =
      makeEnsemble(task.material, task.rope(), task.ensemble, EnsemblePurpose::kOptimization);

  Animation a;
  a.description = task.description;
  a.dt = task.schedule_settings.dt;
  a.frame_steps = std::max(1, static_cast<int>(std::lround(1.0 / (options.fps * task.schedule_settings.dt))));
  const int last = schedule.numTimeSteps();
  for (int t = 0; t < last; t += a.frame_steps) a.steps.push_back(t);
  a.steps.push_back(last);
  a.initial = ensemble.front().initial.x;
  a.target = task.target;
  a.sequence = schedule.sequence();
  a.durations = schedule.durations();
  for (int k = 0; k <= schedule.numSteps(); ++k) a.step_starts.push_back(schedule.stepStart(k));
  a.settle = schedule.settle();
  a.perturbation_std = task.ensemble.perturbation_std;
  a.layers = options.layers;
  if (task.limits.any()) {
    a.workspace = task.limits.workspace;
    for (const Arm& arm : task.limits.arms)
      a.arms.push_back({arm.name, arm.base, render_detail::reachOutline(arm)});
    const ArmAssignment arms = plan.armAssignment(task);
    for (std::size_t k = 0; k < arms.arms.size(); ++k) {
      std::vector<std::string> names;
      for (std::size_t g = 0; g < a.sequence[k].points.size(); ++g) {
        names.push_back(task.limits.arms[static_cast<std::size_t>(arms.arms[k][g])].name);
      }
      a.step_arms.push_back(std::move(names));
    }
  }

  for (const RodSystem& system : ensemble) {
    std::vector<Eigen::Matrix2Xd> frames;
    bool lost = false;
    const auto observe = [&](int t, const RodState& state, std::span<const GripperCommand> /*commands*/) {
      if (lost || (t % a.frame_steps != 0 && t != last)) return;
      if (!representable(state.x)) {
        lost = true;
        return;
      }
      frames.push_back(state.x);
    };
    const RolloutResult r =
        simulateRollout(integrator, system.rod, system.initial, schedule, plan.theta, observe);
    a.systems.push_back(std::move(frames));
    a.diverged.push_back(r.diverged || lost);
  }
  return a;
}

std::string animationHtml(const Animation& a) {
  DLOPLAN_ASSERT(!a.steps.empty() && !a.systems.empty() && !a.systems.front().empty(),
                 "an animation has at least the nominal rope's first frame");
  nlohmann::json systems = nlohmann::json::array();
  for (std::size_t s = 0; s < a.systems.size(); ++s) {
    systems.push_back({{"frames", a.systems[s].size()}, {"x", deltaCoded(a.systems[s])}});
  }
  nlohmann::json sequence = nlohmann::json::array();
  for (const GraspStep& step : a.sequence) sequence.push_back(step.points);
  DLOPLAN_ASSERT(a.step_starts.size() == a.sequence.size() + 1, "an animation knows where every step starts");
  nlohmann::json data = {{"format", "dloplan-animation-1"},
                         {"description", a.description},
                         {"unit", kUnit},
                         {"masses", a.initial.cols()},
                         {"dt", a.dt},
                         {"frame_steps", a.steps},
                         {"step_starts", a.step_starts},
                         {"sequence", sequence},
                         {"durations", a.durations},
                         {"settle", a.settle},
                         {"perturbation_std", a.perturbation_std},
                         {"initial", deltaCoded({a.initial})},
                         {"target", deltaCoded({a.target})},
                         {"diverged", a.diverged},
                         {"systems", systems},
                         {"show", layersJson(a.layers)}};
  if (!a.observations.empty()) {
    nlohmann::json observations = nlohmann::json::array();
    for (const AnimationObservation& o : a.observations) {
      DLOPLAN_ASSERT(representable(o.points), "an observation is a finite set of points");
      observations.push_back({{"step", o.step}, {"points", o.points.cols()}, {"x", deltaCoded({o.points})}});
    }
    data["observations"] = std::move(observations);
  }
  if (!a.rope_label.empty() || !a.others_label.empty()) {
    data["labels"] = {{"rope", a.rope_label}, {"others", a.others_label}};
  }
  if (!a.workspace.empty() || !a.arms.empty()) {
    const auto points = [](const std::vector<Eigen::Vector2d>& loop) {
      Eigen::Matrix2Xd x(2, static_cast<Eigen::Index>(loop.size()));
      for (std::size_t i = 0; i < loop.size(); ++i) x.col(static_cast<Eigen::Index>(i)) = loop[i];
      return quantized(x.cwiseMax(-kMaxCoordinate).cwiseMin(kMaxCoordinate));  // far edges stay far
    };
    nlohmann::json arms = nlohmann::json::array();
    for (const Animation::ArmReach& arm : a.arms) {
      nlohmann::json loops = nlohmann::json::array();
      for (const auto& loop : arm.loops) loops.push_back(points(loop));
      arms.push_back({{"name", arm.name}, {"base", points({arm.base})}, {"loops", loops}});
    }
    data["limits"] = {{"workspace", points(a.workspace)}, {"arms", arms}, {"step_arms", a.step_arms}};
    data["show"]["limits"] = (a.layers & kLayerLimits) != 0;
  }
  std::string out;
  const std::string json = scriptSafe(data.dump());
  const Page& parts = page();
  out.reserve(parts.head.size() + json.size() + parts.tail.size());
  out += parts.head;
  out += json;
  out += parts.tail;
  return out;
}

bool isAnimationPath(const std::filesystem::path& path) {
  const std::string ext = lowercaseExtension(path);
  return ext == ".html" || ext == ".htm";
}

void renderAnimationToFile(const Task& task, const Plan& plan, const AnimationOptions& options,
                           const std::filesystem::path& path) {
  writeFileAtomically(path, animationHtml(buildAnimation(task, plan, options)));
}

}  // namespace dloplan
