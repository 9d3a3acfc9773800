#include "dloplan/render/render.hpp"

#include <cairo.h>
#include <fmt/format.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include "cairo_picture.hpp"
#include "dloplan/common/error.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/limits.hpp"
#include "limits_outline.hpp"
#include "palette.hpp"

namespace dloplan {

using namespace render_detail;

namespace {

struct LayerName {
  const char* name;
  unsigned flag;
};
constexpr std::array<LayerName, 9> kLayerNames{{{"initial", kLayerInitial},
                                                {"target", kLayerTarget},
                                                {"final", kLayerFinal},
                                                {"ensemble", kLayerEnsemble},
                                                {"grippers", kLayerGrippers},
                                                {"ghosts", kLayerGhosts},
                                                {"scale", kLayerScale},
                                                {"legend", kLayerLegend},
                                                {"limits", kLayerLimits}}};

std::string knownLayers() {
  std::string out;
  for (const LayerName& l : kLayerNames) out += (out.empty() ? "" : ", ") + std::string(l.name);
  return out + ", all";
}

std::string trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return std::string(s);
}

// ---- the scene: everything drawn, in metres -------------------------------------------

struct GripperPath {
  int step = 0;
  int point = 0;
  int arm = -1;                         // index into the task's limits.arms; -1: no arms
  std::vector<Eigen::Vector2d> points;  // midpoint of the grasped pair over time
};

struct Ghost {
  double time = 0.0;
  Eigen::Matrix2Xd x;
};

struct Scene {
  Eigen::Matrix2Xd initial;
  Eigen::Matrix2Xd target;
  Eigen::Matrix2Xd final_nominal;  // the last finite state
  bool nominal_diverged = false;
  double nominal_diverged_at = 0.0;
  std::vector<Eigen::Matrix2Xd> ensemble;  // finals of the perturbed systems that stayed finite
  int ensemble_systems = 0;                // perturbed systems rolled out
  std::vector<Ghost> ghosts;
  std::vector<GripperPath> paths;
  GraspSequence sequence;
  double perturbation_std = 0.0;
  // The task's limits and where the nominal rollout breaks them (checked at every time step).
  RobotLimits limits;
  std::vector<LimitViolation> violations;
};

// Time steps at which to keep a ghost: the middle of every grasp step and the boundaries
// between steps (and the start of the settle time), at most kMaxGhosts, evenly picked.
std::vector<int> ghostSteps(const ControlSchedule& schedule) {
  constexpr std::size_t kMaxGhosts = 7;
  std::vector<int> all;
  for (int k = 0; k < schedule.numSteps(); ++k) {
    const int per = schedule.stepLength(k);
    if (per >= 2) all.push_back(schedule.stepStart(k) + per / 2);
    const int end = schedule.stepStart(k + 1);
    if (end < schedule.numTimeSteps()) all.push_back(end);
  }
  if (all.size() <= kMaxGhosts) return all;
  std::vector<int> picked;
  for (std::size_t i = 0; i < kMaxGhosts; ++i) {
    picked.push_back(all[(i * (all.size() - 1)) / (kMaxGhosts - 1)]);
  }
  return picked;
}

Scene buildScene(const Task& task, const Plan& plan) {
  const ControlSchedule schedule = plan.schedule(task);
  const Dynamics integrator = task.dynamics();
  const std::vector<RodSystem> systems =
      makeEnsemble(task.material, task.rope(), task.ensemble, EnsemblePurpose::kOptimization);

  Scene scene;
  scene.initial = task.nominal;
  scene.target = task.target;
  scene.sequence = schedule.sequence();
  scene.perturbation_std = task.ensemble.perturbation_std;

  scene.limits = task.limits;
  const ArmAssignment arms = plan.armAssignment(task);

  // Gripper paths, one per step and gripper, sampled at most ~600 times per step.
  std::vector<std::vector<std::size_t>> path_index(static_cast<std::size_t>(schedule.numSteps()));
  for (int k = 0; k < schedule.numSteps(); ++k) {
    const auto& points = scene.sequence[static_cast<std::size_t>(k)].points;
    for (std::size_t g = 0; g < points.size(); ++g) {
      path_index[static_cast<std::size_t>(k)].push_back(scene.paths.size());
      const int arm = arms.empty() ? -1 : arms.arms[static_cast<std::size_t>(k)][g];
      scene.paths.push_back({k, points[g], arm, {}});
    }
  }
  int longest = 1;
  for (int k = 0; k < schedule.numSteps(); ++k) longest = std::max(longest, schedule.stepLength(k));
  const int stride = std::max(1, longest / 600);
  const int last = schedule.numTimeSteps();
  const std::vector<int> ghost_at = ghostSteps(schedule);

  const RodSystem& nominal = systems.front();
  scene.final_nominal = nominal.initial.x;
  const auto observe = [&](int t, const RodState& state, std::span<const GripperCommand> /*commands*/) {
    scene.final_nominal = state.x;
    if (std::find(ghost_at.begin(), ghost_at.end(), t) != ghost_at.end()) {
      scene.ghosts.push_back({t * schedule.dt(), state.x});
    }
    const int before = t > 0 ? schedule.at(t - 1).step : -1;  // the step that moved into t
    const int after = t < last ? schedule.at(t).step : -1;    // the step that moves out of t
    const auto sample = [&](int k) {
      for (const std::size_t index : path_index[static_cast<std::size_t>(k)]) {
        GripperPath& path = scene.paths[index];
        path.points.push_back(0.5 * (state.x.col(path.point) + state.x.col(path.point + 1)));
      }
    };
    if (before >= 0 && before == after) {
      if (t % stride == 0) sample(before);
    } else {  // a step ends or starts here: always sampled
      if (before >= 0) sample(before);
      if (after >= 0) sample(after);
    }
  };
  const RolloutResult result =
      simulateRollout(integrator, nominal.rod, nominal.initial, schedule, plan.theta, observe);
  scene.nominal_diverged = result.diverged;
  scene.nominal_diverged_at = result.steps_taken * schedule.dt();
  if (task.limits.any()) {
    scene.violations =
        checkLimits(integrator, nominal.rod, nominal.initial, schedule, plan.theta, task.limits, arms);
  }

  for (std::size_t i = 1; i < systems.size(); ++i) {
    const RolloutResult r =
        simulateRollout(integrator, systems[i].rod, systems[i].initial, schedule, plan.theta);
    ++scene.ensemble_systems;
    if (!r.diverged) scene.ensemble.push_back(r.final_state.x);
  }
  return scene;
}

// ---- drawing ----------------------------------------------------------------------------

constexpr Rgb kInitialColour = hex(palette::kInitial);
constexpr Rgb kTargetColour = hex(palette::kTarget);
constexpr Rgb kFinalColour = hex(palette::kInk);
constexpr Rgb kEnsembleColour = hex(palette::kEnsemble);
constexpr Rgb kGhostColour = hex(palette::kGhost);
constexpr Rgb kWorkspaceColour = hex(palette::kWorkspace);
constexpr Rgb kViolationColour = hex(palette::kViolation);
Rgb stepColour(int k) {
  return hex(palette::kSteps[static_cast<std::size_t>(k) % palette::kSteps.size()]);
}
Rgb armColour(int arm) {
  return hex(palette::kArms[static_cast<std::size_t>(arm) % palette::kArms.size()]);
}

// World (m, y up) → device (px, y down), uniform scale.
struct View {
  double scale = 1.0;
  double ox = 0.0, oy = 0.0;  // device position of world (0, 0)
  [[nodiscard]] Eigen::Vector2d operator()(const Eigen::Vector2d& p) const {
    return {ox + scale * p.x(), oy - scale * p.y()};
  }
};

struct Box {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

void polyline(cairo_t* cr, const View& view, const Eigen::Matrix2Xd& x) {
  bool pen_down = false;
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    if (!x.col(i).allFinite()) {
      pen_down = false;
      continue;
    }
    const Eigen::Vector2d p = view(x.col(i));
    if (pen_down) {
      cairo_line_to(cr, p.x(), p.y());
    } else {
      cairo_move_to(cr, p.x(), p.y());
      pen_down = true;
    }
  }
}

void strokeRope(cairo_t* cr, const View& view, const Eigen::Matrix2Xd& x, Rgb colour, double alpha,
                double width) {
  polyline(cr, view, x);
  setColour(cr, colour, alpha);
  cairo_set_line_width(cr, width);
  cairo_stroke(cr);
}

void dottedRope(cairo_t* cr, const View& view, const Eigen::Matrix2Xd& x, Rgb colour, double width) {
  polyline(cr, view, x);
  setColour(cr, colour);
  cairo_set_line_width(cr, width);
  strokeDashed(cr, 0.0, 2.2 * width);
}

void massDots(cairo_t* cr, const View& view, const Eigen::Matrix2Xd& x, Rgb colour, double radius) {
  setColour(cr, colour);
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    if (!x.col(i).allFinite()) continue;
    const Eigen::Vector2d p = view(x.col(i));
    cairo_new_sub_path(cr);
    cairo_arc(cr, p.x(), p.y(), radius, 0.0, 2.0 * M_PI);
  }
  cairo_fill(cr);
}

void arrowHead(cairo_t* cr, const Eigen::Vector2d& tip, const Eigen::Vector2d& from, double size) {
  Eigen::Vector2d d = tip - from;
  if (d.norm() < 1e-9) return;
  d.normalize();
  const Eigen::Vector2d n(-d.y(), d.x());
  const Eigen::Vector2d a = tip - size * d + 0.5 * size * n;
  const Eigen::Vector2d b = tip - size * d - 0.5 * size * n;
  cairo_move_to(cr, tip.x(), tip.y());
  cairo_line_to(cr, a.x(), a.y());
  cairo_line_to(cr, b.x(), b.y());
  cairo_close_path(cr);
  cairo_fill(cr);
}

std::string shortNumber(double v) {
  return fmt::format("{:.3g}", v);
}

struct LegendEntry {
  enum class Kind { kLine, kDots, kFaint, kGhost, kStep, kWorkspace, kReach, kViolation } kind;
  Rgb colour;
  double alpha;
  std::string text;
  int step = 0;
};

std::vector<LegendEntry> legendEntries(const Scene& scene, unsigned layers) {
  std::vector<LegendEntry> out;
  if (layers & kLayerInitial) out.push_back({LegendEntry::Kind::kLine, kInitialColour, 1.0, "initial", 0});
  if (layers & kLayerTarget) out.push_back({LegendEntry::Kind::kDots, kTargetColour, 1.0, "target", 0});
  if (layers & kLayerFinal) {
    out.push_back({LegendEntry::Kind::kLine, kFinalColour, 1.0,
                   scene.nominal_diverged
                       ? fmt::format("final (diverged at {} s)", shortNumber(scene.nominal_diverged_at))
                       : "final (nominal)",
                   0});
  }
  if ((layers & kLayerEnsemble) && scene.ensemble_systems > 0) {
    const int diverged = scene.ensemble_systems - static_cast<int>(scene.ensemble.size());
    std::string text = fmt::format("final, {} perturbed (σ {} rad)", scene.ensemble_systems,
                                   shortNumber(scene.perturbation_std));
    if (diverged > 0) text += fmt::format(", {} diverged", diverged);
    out.push_back({LegendEntry::Kind::kFaint, kEnsembleColour, 0.3, text, 0});
  }
  if ((layers & kLayerGhosts) && !scene.ghosts.empty()) {
    std::string times;
    for (const Ghost& g : scene.ghosts) times += (times.empty() ? "" : ", ") + shortNumber(g.time);
    out.push_back({LegendEntry::Kind::kGhost, kGhostColour, 0.6, "nominal at t = " + times + " s", 0});
  }
  if (layers & kLayerGrippers) {
    for (std::size_t k = 0; k < scene.sequence.size(); ++k) {
      const auto& points = scene.sequence[k].points;
      std::string names;
      for (int p : points) names += (names.empty() ? "" : ", ") + std::to_string(p);
      std::string arms;
      for (const GripperPath& path : scene.paths) {
        if (path.step != static_cast<int>(k) || path.arm < 0) continue;
        arms += (arms.empty() ? "" : ", ") + scene.limits.arms[static_cast<std::size_t>(path.arm)].name;
      }
      std::string text = fmt::format("step {}: point{} {}", k + 1, points.size() > 1 ? "s" : "", names);
      if (!arms.empty()) text += fmt::format(" (arm{} {})", points.size() > 1 ? "s" : "", arms);
      out.push_back(
          {LegendEntry::Kind::kStep, stepColour(static_cast<int>(k)), 1.0, text, static_cast<int>(k)});
    }
  }
  if ((layers & kLayerLimits) && scene.limits.any()) {
    if (!scene.limits.workspace.empty()) {
      out.push_back({LegendEntry::Kind::kWorkspace, kWorkspaceColour, 1.0, "workspace", 0});
    }
    for (std::size_t a = 0; a < scene.limits.arms.size(); ++a) {
      const Arm& arm = scene.limits.arms[a];
      out.push_back({LegendEntry::Kind::kReach, armColour(static_cast<int>(a)), 1.0,
                     fmt::format("reach of arm {} ({}–{} m)", arm.name, shortNumber(arm.min_reach),
                                 shortNumber(arm.max_reach)),
                     0});
    }
    const std::size_t n = scene.violations.size();
    out.push_back({LegendEntry::Kind::kViolation, n == 0 ? hex(palette::kGreen) : kViolationColour, 1.0,
                   n == 0 ? std::string("limits met at every time step")
                          : fmt::format("{} limit violation{} (nominal rope)", n, n == 1 ? "" : "s"),
                   0});
  }
  return out;
}

// A length of 1, 2 or 5 × 10^k cm near `about` metres.
double niceLength(double about) {
  const double cm = about * 100.0;
  const double decade = std::pow(10.0, std::floor(std::log10(cm)));
  double best = decade;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * decade <= cm) best = m * decade;
  }
  return best / 100.0;
}

std::string lengthLabel(double metres) {
  const double cm = metres * 100.0;
  if (cm >= 100.0) return fmt::format("{:g} m", metres);
  if (cm < 0.1) return fmt::format("{:g} mm", cm * 10.0);
  return fmt::format("{:g} cm", cm);
}

void closedPath(cairo_t* cr, const View& view, const std::vector<Eigen::Vector2d>& loop) {
  for (std::size_t i = 0; i < loop.size(); ++i) {
    const Eigen::Vector2d p = view(loop[i]);
    if (i == 0) {
      cairo_move_to(cr, p.x(), p.y());
    } else {
      cairo_line_to(cr, p.x(), p.y());
    }
  }
  cairo_close_path(cr);
}

// The workspace (the outside tinted, the edge dashed) and each arm's reach (tinted in the arm's
// colour, the base a square with its name), cut at the plot's edge.
void drawLimits(cairo_t* cr, const Scene& scene, const View& view, const Box& plot, double u, double font) {
  cairo_save(cr);
  cairo_rectangle(cr, plot.x0, plot.y0, plot.x1 - plot.x0, plot.y1 - plot.y0);
  cairo_clip(cr);
  cairo_set_fill_rule(cr, CAIRO_FILL_RULE_EVEN_ODD);
  for (std::size_t a = 0; a < scene.limits.arms.size(); ++a) {
    const Arm& arm = scene.limits.arms[a];
    const Rgb colour = armColour(static_cast<int>(a));
    for (const auto& loop : reachOutline(arm)) closedPath(cr, view, loop);
    setColour(cr, colour, 0.10);
    cairo_fill_preserve(cr);
    setColour(cr, colour, 0.7);
    cairo_set_line_width(cr, 1.5 * u);
    cairo_stroke(cr);
    const Eigen::Vector2d b = view(arm.base);
    const double half = 0.35 * font;
    cairo_rectangle(cr, b.x() - half, b.y() - half, 2.0 * half, 2.0 * half);
    setColour(cr, colour);
    cairo_fill(cr);
    setColour(cr, kFinalColour);
    textLeftMiddle(cr, arm.name, b.x() + 1.6 * half, b.y());
  }
  if (!scene.limits.workspace.empty()) {
    cairo_rectangle(cr, plot.x0, plot.y0, plot.x1 - plot.x0, plot.y1 - plot.y0);
    closedPath(cr, view, scene.limits.workspace);
    setColour(cr, kWorkspaceColour, 0.12);
    cairo_fill(cr);
    closedPath(cr, view, scene.limits.workspace);
    setColour(cr, kWorkspaceColour);
    cairo_set_line_width(cr, 1.5 * u);
    strokeDashed(cr, 5.0 * u, 3.5 * u);
  }
  cairo_restore(cr);
}

// Where everything goes: the line unit and font size, the drawing's box and the legend's (in a
// column on the right, or in rows below a tall picture), the scale bar in a strip under the
// drawing.
struct Layout {
  double u = 1.0;  // line unit
  double font = 12.0;
  double swatch = 0.0, row = 0.0, pad = 0.0;  // the legend's
  double inset = 0.0;                         // room for the step labels and line widths around the shapes
  Box plot, legend;
  std::vector<LegendEntry> entries;
};

Layout layOut(cairo_t* cr, const Scene& scene, const RenderOptions& options) {
  const double W = options.width;
  const double H = options.height;
  const unsigned layers = options.layers;
  const double base = std::min(W, H);
  Layout layout;
  layout.u = std::max(0.6, base / 800.0);
  layout.font = std::clamp(base / 42.0, 9.0, 36.0);
  const double font = layout.font;
  cairo_set_font_size(cr, font);
  const double margin = 1.2 * font;
  Box& plot = layout.plot;
  plot = {margin, margin, W - margin, H - margin};
  layout.entries = (layers & kLayerLegend) ? legendEntries(scene, layers) : std::vector<LegendEntry>{};
  const std::vector<LegendEntry>& entries = layout.entries;
  layout.swatch = 2.6 * font;
  layout.row = 1.6 * font;
  layout.pad = 0.7 * font;
  double legend_w = 0.0;
  for (const LegendEntry& e : entries) legend_w = std::max(legend_w, textWidth(cr, e.text));
  legend_w += layout.swatch + 0.6 * font + 2.0 * layout.pad;
  const double legend_h =
      static_cast<double>(entries.size()) * layout.row + 2.0 * layout.pad - (layout.row - font);
  Box& legend = layout.legend;
  const bool legend_right = W >= 0.9 * H || legend_w > 0.6 * W;
  if (!entries.empty()) {
    if (legend_right) {
      legend = {W - margin - legend_w, margin, W - margin, margin + legend_h};
      plot.x1 = legend.x0 - margin;
    } else {
      legend = {margin, H - margin - legend_h, margin + legend_w, H - margin};
      plot.y1 = legend.y0 - margin;
    }
  }
  if (layers & kLayerScale) plot.y1 -= 2.4 * font;
  if (plot.x1 - plot.x0 < 8.0 || plot.y1 - plot.y0 < 8.0) plot = {0.0, 0.0, W, H};  // too small for all
  layout.inset = 1.2 * font;
  return layout;
}

// The world-to-picture map that fits everything drawn into the layout's drawing box.
View fitView(const Scene& scene, unsigned layers, const Layout& layout) {
  const Box& plot = layout.plot;
  const double inset = layout.inset;
  // World bounds of everything drawn.
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY);
  Eigen::Vector2d hi = Eigen::Vector2d::Constant(-INFINITY);
  const auto include = [&](const Eigen::Matrix2Xd& x) {
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      if (!x.col(i).allFinite()) continue;
      lo = lo.cwiseMin(x.col(i));
      hi = hi.cwiseMax(x.col(i));
    }
  };
  include(scene.initial);
  include(scene.target);
  include(scene.final_nominal);
  if (layers & kLayerEnsemble)
    for (const auto& x : scene.ensemble) include(x);
  if (layers & kLayerGhosts)
    for (const Ghost& g : scene.ghosts) include(g.x);
  if (layers & kLayerGrippers)
    for (const GripperPath& p : scene.paths)
      for (const Eigen::Vector2d& q : p.points)
        if (q.allFinite()) include(q);
  if (!lo.allFinite()) lo = hi = Eigen::Vector2d::Zero();
  if ((layers & kLayerLimits) && scene.limits.any()) {
    // The workspace's corners and the arms' bases, where they lie near the rope; far ones would
    // shrink the rope to a speck, and their outlines are cut at the picture's edge instead.
    const double reach = std::max({(hi - lo).maxCoeff(), 1e-6});
    const Eigen::Vector2d near_lo = lo.array() - reach;
    const Eigen::Vector2d near_hi = hi.array() + reach;
    const auto include_near = [&](const Eigen::Vector2d& q) {
      if ((q.array() >= near_lo.array()).all() && (q.array() <= near_hi.array()).all()) {
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
    };
    for (const Eigen::Vector2d& q : scene.limits.workspace) include_near(q);
    for (const Arm& arm : scene.limits.arms) include_near(arm.base);
  }
  Eigen::Vector2d size = hi - lo;
  const double extent = std::max({size.x(), size.y(), 1e-6});
  size = size.cwiseMax(0.05 * extent);
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double pw = std::max(1.0, plot.x1 - plot.x0 - 2.0 * inset);
  const double ph = std::max(1.0, plot.y1 - plot.y0 - 2.0 * inset);
  View view;
  view.scale = std::min(pw / size.x(), ph / size.y());
  view.ox = 0.5 * (plot.x0 + plot.x1) - view.scale * centre.x();
  view.oy = 0.5 * (plot.y0 + plot.y1) + view.scale * centre.y();
  return view;
}

// Each gripper's path with an arrow at its end, and the step numbers where the paths start.
void drawGripperPaths(cairo_t* cr, const Scene& scene, const View& view, const Layout& layout) {
  const double u = layout.u;
  const double font = layout.font;
  for (const GripperPath& path : scene.paths) {
    if (path.points.size() < 2) continue;
    Eigen::Matrix2Xd x(2, static_cast<Eigen::Index>(path.points.size()));
    for (std::size_t i = 0; i < path.points.size(); ++i) x.col(static_cast<Eigen::Index>(i)) = path.points[i];
    strokeRope(cr, view, x, stepColour(path.step), 0.95, 2.6 * u);
    // An arrow at the end, pointing along the last few millimetres of the path.
    const Eigen::Vector2d tip = view(path.points.back());
    Eigen::Vector2d from = tip;
    for (auto it = path.points.rbegin(); it != path.points.rend(); ++it) {
      from = view(*it);
      if ((from - tip).norm() > 6.0 * u) break;
    }
    setColour(cr, stepColour(path.step), 0.95);
    if (tip.allFinite() && from.allFinite()) arrowHead(cr, tip, from, 11.0 * u);
  }
  // Step numbers where each path starts, nudged apart when they would overlap.
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, 0.8 * font);
  const double r = 0.72 * font;
  std::vector<Eigen::Vector2d> placed;
  for (const GripperPath& path : scene.paths) {
    if (path.points.empty() || !path.points.front().allFinite()) continue;
    Eigen::Vector2d c = view(path.points.front());
    for (int tries = 0; tries < 12; ++tries) {
      const bool clash = std::any_of(placed.begin(), placed.end(),
                                     [&](const Eigen::Vector2d& q) { return (q - c).norm() < 2.1 * r; });
      if (!clash) break;
      c.y() -= 2.2 * r;
    }
    placed.push_back(c);
    cairo_new_sub_path(cr);
    cairo_arc(cr, c.x(), c.y(), r, 0.0, 2.0 * M_PI);
    setColour(cr, stepColour(path.step));
    cairo_fill_preserve(cr);
    setColour(cr, hex(0xFFFFFF));
    cairo_set_line_width(cr, 1.5 * u);
    cairo_stroke(cr);
    textCentred(cr, std::to_string(path.step + 1), c.x(), c.y());
  }
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, font);
}

// A ring where each violation of a limit is worst, over everything but the legend.
void drawViolations(cairo_t* cr, const Scene& scene, const View& view, const Layout& layout) {
  const double u = layout.u;
  setColour(cr, kViolationColour, 0.9);
  cairo_set_line_width(cr, 2.2 * u);
  for (const LimitViolation& v : scene.violations) {
    if (!v.position.allFinite()) continue;
    const Eigen::Vector2d c = view(v.position);
    cairo_new_sub_path(cr);
    cairo_arc(cr, c.x(), c.y(), 8.0 * u, 0.0, 2.0 * M_PI);
  }
  cairo_stroke(cr);
}

// A scale bar of a round length under the drawing.
void drawScaleBar(cairo_t* cr, const View& view, const Layout& layout) {
  const double u = layout.u;
  const double font = layout.font;
  const Box& plot = layout.plot;
  const double inset = layout.inset;
  const double length = niceLength(0.25 * (plot.x1 - plot.x0) / view.scale);
  const double px = length * view.scale;
  const double x0 = plot.x0 + inset;
  const double y = plot.y1 + 1.0 * font;
  const double tick = 0.4 * font;
  setColour(cr, kFinalColour);
  cairo_set_line_width(cr, 2.0 * u);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
  cairo_move_to(cr, x0, y - tick);
  cairo_line_to(cr, x0, y + tick);
  cairo_move_to(cr, x0, y);
  cairo_line_to(cr, x0 + px, y);
  cairo_move_to(cr, x0 + px, y - tick);
  cairo_line_to(cr, x0 + px, y + tick);
  cairo_stroke(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  textLeftMiddle(cr, lengthLabel(length), x0 + px + 0.6 * font, y);
}

// The swatch of one legend entry, from sx0 to sx1 on the line at y.
void legendSwatch(cairo_t* cr, const LegendEntry& e, double sx0, double sx1, double y, const Layout& layout) {
  const double u = layout.u;
  const double font = layout.font;
  const double swatch = layout.swatch;
  switch (e.kind) {
    case LegendEntry::Kind::kLine:
    case LegendEntry::Kind::kFaint:
    case LegendEntry::Kind::kStep: {
      cairo_move_to(cr, sx0, y);
      cairo_line_to(cr, sx1, y);
      setColour(cr, e.colour, e.kind == LegendEntry::Kind::kFaint ? e.alpha + 0.15 : 1.0);
      cairo_set_line_width(cr, (e.kind == LegendEntry::Kind::kFaint ? 2.4 : 3.5) * u);
      cairo_stroke(cr);
      if (e.kind == LegendEntry::Kind::kStep) {
        setColour(cr, e.colour);
        arrowHead(cr, {sx1 + 2.0 * u, y}, {sx0, y}, 11.0 * u);
      }
      break;
    }
    case LegendEntry::Kind::kGhost: {
      cairo_move_to(cr, sx0, y);
      cairo_line_to(cr, sx1, y);
      setColour(cr, e.colour, e.alpha);
      cairo_set_line_width(cr, 1.5 * u);
      strokeDashed(cr, 6.0 * u, 4.5 * u);
      break;
    }
    case LegendEntry::Kind::kWorkspace: {
      cairo_rectangle(cr, sx0, y - 0.45 * font, swatch, 0.9 * font);
      setColour(cr, e.colour, 0.12);
      cairo_fill_preserve(cr);
      setColour(cr, e.colour);
      cairo_set_line_width(cr, 1.5 * u);
      strokeDashed(cr, 5.0 * u, 3.5 * u);
      break;
    }
    case LegendEntry::Kind::kReach: {
      cairo_rectangle(cr, sx0, y - 0.45 * font, swatch, 0.9 * font);
      setColour(cr, e.colour, 0.14);
      cairo_fill_preserve(cr);
      setColour(cr, e.colour, 0.8);
      cairo_set_line_width(cr, 1.5 * u);
      cairo_stroke(cr);
      break;
    }
    case LegendEntry::Kind::kViolation: {
      cairo_new_sub_path(cr);
      cairo_arc(cr, 0.5 * (sx0 + sx1), y, 8.0 * u, 0.0, 2.0 * M_PI);
      setColour(cr, e.colour, 0.9);
      cairo_set_line_width(cr, 2.2 * u);
      cairo_stroke(cr);
      break;
    }
    case LegendEntry::Kind::kDots: {
      cairo_move_to(cr, sx0, y);
      cairo_line_to(cr, sx1, y);
      setColour(cr, e.colour);
      cairo_set_line_width(cr, 4.0 * u);
      strokeDashed(cr, 0.0, 8.8 * u);
      break;
    }
  }
}

void drawLegend(cairo_t* cr, const Layout& layout) {
  const double u = layout.u;
  const double font = layout.font;
  const Box& legend = layout.legend;
  const double swatch = layout.swatch;
  const double row = layout.row;
  const double pad = layout.pad;
  const std::vector<LegendEntry>& entries = layout.entries;
  legendFrame(cr, legend.x0, legend.y0, legend.x1, legend.y1, u);
  double y = legend.y0 + pad + 0.5 * font;
  const double sx0 = legend.x0 + pad;
  const double sx1 = sx0 + swatch;
  for (const LegendEntry& e : entries) {
    legendSwatch(cr, e, sx0, sx1, y, layout);
    setColour(cr, kFinalColour);
    textLeftMiddle(cr, e.text, sx1 + 0.6 * font, y);
    y += row;
  }
}

void draw(cairo_t* cr, const Scene& scene, const RenderOptions& options) {
  const unsigned layers = options.layers;
  setColour(cr, hex(0xFFFFFF));
  cairo_paint(cr);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_select_font_face(cr, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  const Layout layout = layOut(cr, scene, options);
  const double u = layout.u;
  const View view = fitView(scene, layers, layout);

  // Back to front.
  if ((layers & kLayerLimits) && scene.limits.any()) drawLimits(cr, scene, view, layout.plot, u, layout.font);
  if (layers & kLayerGhosts) {
    const std::size_t n = scene.ghosts.size();
    for (std::size_t i = 0; i < n; ++i) {
      const double alpha = 0.35 + 0.35 * static_cast<double>(i + 1) / static_cast<double>(n);
      const std::array<double, 2> dashes{6.0 * u, 4.5 * u};
      cairo_set_dash(cr, dashes.data(), 2, 0.0);
      strokeRope(cr, view, scene.ghosts[i].x, kGhostColour, alpha, 1.5 * u);
      cairo_set_dash(cr, nullptr, 0, 0.0);
    }
  }
  if (layers & kLayerEnsemble) {
    for (const auto& x : scene.ensemble) strokeRope(cr, view, x, kEnsembleColour, 0.3, 2.4 * u);
  }
  if (layers & kLayerInitial) {
    strokeRope(cr, view, scene.initial, kInitialColour, 1.0, 4.0 * u);
  }
  if (layers & kLayerTarget) dottedRope(cr, view, scene.target, kTargetColour, 4.0 * u);
  if (layers & kLayerFinal) {
    strokeRope(cr, view, scene.final_nominal, kFinalColour, 1.0, 3.0 * u);
    massDots(cr, view, scene.final_nominal, kFinalColour, 3.2 * u);
  }
  if (layers & kLayerGrippers) drawGripperPaths(cr, scene, view, layout);
  if ((layers & kLayerLimits) && !scene.violations.empty()) drawViolations(cr, scene, view, layout);
  if (layers & kLayerScale) drawScaleBar(cr, view, layout);
  if (!layout.entries.empty()) drawLegend(cr, layout);
}

}  // namespace

unsigned parseRenderLayers(std::string_view list, const std::string& field) {
  unsigned layers = 0;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = trim(list.substr(start, comma - start));
    if (name.empty()) {
      throw InputError(field, fmt::format("empty layer name in \"{}\"; known: {}", list, knownLayers()));
    }
    if (name == "all") {
      layers |= kAllLayers;
    } else {
      const auto it = std::find_if(kLayerNames.begin(), kLayerNames.end(),
                                   [&](const LayerName& l) { return name == l.name; });
      if (it == kLayerNames.end()) {
        throw InputError(field, fmt::format("unknown layer \"{}\"; known: {}", name, knownLayers()));
      }
      layers |= it->flag;
    }
    start = comma + 1;
  }
  return layers;
}

RenderFormat renderFormatFor(const std::filesystem::path& path, const std::string& field) {
  const std::string ext = lowercaseExtension(path);
  if (ext == ".png") return RenderFormat::kPng;
  if (ext == ".svg") return RenderFormat::kSvg;
  if (ext == ".pdf") return RenderFormat::kPdf;
  throw InputError(field, fmt::format("{}: unknown picture format \"{}\"; use .png, .svg or .pdf",
                                      path.string(), ext.empty() ? "(no extension)" : ext));
}

std::string renderPlan(const Task& task, const Plan& plan, const RenderOptions& options,
                       RenderFormat format) {
  checkSize(options.width, "--width");
  checkSize(options.height, "--height");
  const Scene scene = buildScene(task, plan);
  return drawPicture(format, options.width, options.height, [&](cairo_t* cr) { draw(cr, scene, options); });
}

void renderPlanToFile(const Task& task, const Plan& plan, const RenderOptions& options,
                      const std::filesystem::path& path) {
  const RenderFormat format = renderFormatFor(path);
  writeFileAtomically(path, renderPlan(task, plan, options, format));
}

}  // namespace dloplan
