#include "dloplan/io/task.hpp"

#include <fmt/format.h>
#include <cmath>
#include <limits>
#include <optional>

#include "dloplan/common/error.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/model/polyline.hpp"
#include "json_reader.hpp"

namespace dloplan {

namespace {

using detail::json;
using detail::ObjectReader;
using detail::readPolyline;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxMasses = 10000;
constexpr std::size_t kMaxSequences = 100000;
constexpr double kLengthWarning = 0.02;
constexpr double kAbstractedDt = 0.05;
constexpr double kSameRope = 0.1;  // lengths further apart than this are not the same rope

// Where node i of the rope comes from in the file: the point itself when the file has one per
// mass, else the polyline as a whole.
std::string polylineFieldAt(const char* field, Eigen::Index file_points, int n, int i) {
  return file_points == n ? fmt::format("{}[{}]", field, i) : std::string(field);
}

// A rope rebuilt from a file's polyline must be a real polyline: finite, no edge lost to
// rounding (a tiny rest length far from the origin), and never turning back on itself
// (κ = 2 tan(φ/2) is infinite at φ = ±180°).
void checkRebuilt(const Eigen::Matrix2Xd& rope, double rest_length, const char* field,
                  Eigen::Index file_points) {
  const int n = static_cast<int>(rope.cols());
  for (int e = 0; e + 1 < n; ++e) {
    const double edge = (rope.col(e + 1) - rope.col(e)).norm();
    if (!std::isfinite(edge) || !(edge > 0.5 * rest_length)) {
      throw InputError("rod.rest_length", fmt::format("{:g} m cannot be represented at the rope's "
                                                      "coordinates (edge {} comes out {:g} m long)",
                                                      rest_length, e, edge));
    }
  }
  for (int i = 1; i + 1 < n; ++i) {
    // By the cosine of the turn: κ itself is 0/0 there and its rounding is arbitrary.
    const Eigen::Vector2d a = rope.col(i) - rope.col(i - 1);
    const Eigen::Vector2d b = rope.col(i + 1) - rope.col(i);
    if (!(a.dot(b) > std::cos(179.0 * M_PI / 180.0) * a.norm() * b.norm())) {
      throw InputError(
          polylineFieldAt(field, file_points, n, i),
          fmt::format("the rope turns back on itself at mass {} (a bend of about 180°), where its "
                      "bending energy is singular; open the fold a little",
                      i));
    }
  }
}

// `polyline` with exactly n points: as given, or resampled by arc length.
Eigen::Matrix2Xd toMassCount(const Eigen::Matrix2Xd& polyline, int n, const std::string& field,
                             std::vector<std::string>& warnings) {
  if (polyline.cols() != n) return resampleByArcLength(polyline, n);
  const double mean = arcLength(polyline) / (n - 1);
  double worst = 0.0;
  Eigen::Index worst_edge = 0;
  for (Eigen::Index e = 0; e + 1 < n; ++e) {
    const double length = (polyline.col(e + 1) - polyline.col(e)).norm();
    if (length <= 1e-9 * mean) {
      throw InputError(fmt::format("{}[{}]", field, e + 1), "coincides with the point before it");
    }
    const double deviation = std::abs(length / mean - 1.0);
    if (deviation > worst) {
      worst = deviation;
      worst_edge = e;
    }
  }
  if (worst > kLengthWarning) {
    warnings.push_back(
        fmt::format("{}: edge {} is {:.1f} % off the mean edge length; the rope's masses are spaced evenly, "
                    "so the points are used as edge directions only",
                    field, worst_edge, 100.0 * worst));
  }
  return polyline;
}

// Returns grasps.from_rest when the task gives it (its default follows limits.max_acceleration,
// read later).
std::optional<bool> readGrasps(ObjectReader& top, Task& task) {
  GraspSettings& g = task.grasps;
  g.points = defaultGraspPoints(task.num_masses);
  const json* value = top.find("grasps");
  static const json kEmpty = json::object();
  ObjectReader grasps(value != nullptr ? *value : kEmpty, "grasps");
  const int last_point = task.num_masses - 2;
  if (const json* points = grasps.find("points")) {
    if (!points->is_array() || points->empty()) {
      throw InputError("grasps.points",
                       "must be a non-empty list of grasp points, got " + detail::describe(*points));
    }
    g.points.clear();
    for (std::size_t i = 0; i < points->size(); ++i) {
      const int p = detail::toInteger((*points)[i], fmt::format("grasps.points[{}]", i), 0, last_point);
      if (std::find(g.points.begin(), g.points.end(), p) != g.points.end()) {
        throw InputError(fmt::format("grasps.points[{}]", i), fmt::format("point {} is listed twice", p));
      }
      g.points.push_back(p);
    }
  }
  g.sequence_length = grasps.integer("sequence_length", g.sequence_length, 1, 20);
  // A number: every step's duration; a range {"min", "max", "levels"}: the planner decides.
  if (const json* duration = grasps.find("duration"); duration != nullptr && duration->is_object()) {
    ObjectReader range(*duration, "grasps.duration");
    if (range.find("min") == nullptr || range.find("max") == nullptr)
      throw InputError("grasps.duration",
                       "a range needs \"min\" and \"max\" in seconds, e.g. {\"min\": 1, \"max\": 3}");
    task.duration = range.positiveNumber("min", task.duration);
    task.max_duration = range.positiveNumber("max", task.duration);
    task.duration_levels = range.integer("levels", task.duration_levels, 2, 16);
    range.finish();
    if (task.max_duration < task.duration) {
      throw InputError("grasps.duration.max", fmt::format("{} s is less than grasps.duration.min ({} s)",
                                                          task.max_duration, task.duration));
    }
    // min == max: one duration, as a number would give.
    if (task.max_duration == task.duration) task.max_duration = 0.0;
  } else {
    task.duration = grasps.positiveNumber("duration", task.duration);
  }
  task.schedule_settings.pieces = grasps.integer("pieces", task.schedule_settings.pieces, 1, 64);
  task.schedule_settings.settle = grasps.number("settle", task.schedule_settings.settle, 0.0, kInf);
  std::optional<bool> from_rest;
  if (grasps.find("from_rest") != nullptr) from_rest = grasps.boolean("from_rest", false);
  if (const json* sequences = grasps.find("sequences")) {
    if (!sequences->is_array() || sequences->empty()) {
      throw InputError("grasps.sequences",
                       "must be a non-empty list of sequences, got " + detail::describe(*sequences));
    }
    for (std::size_t s = 0; s < sequences->size(); ++s) {
      const json& seq = (*sequences)[s];
      const std::string name = fmt::format("grasps.sequences[{}]", s);
      if (!seq.is_array() || seq.empty()) {
        throw InputError(name, "must be a non-empty list of grasp steps, e.g. [[0], [18, 6]], got " +
                                   detail::describe(seq));
      }
      GraspSequence sequence;
      for (std::size_t k = 0; k < seq.size(); ++k) {
        sequence.push_back(
            detail::readGraspStep(seq[k], fmt::format("{}[{}]", name, k), task.num_masses - 2));
      }
      task.sequences.push_back(std::move(sequence));
    }
  } else {
    const double count = std::pow(static_cast<double>(g.points.size()), g.sequence_length);
    if (count > static_cast<double>(kMaxSequences)) {
      throw InputError("grasps.sequence_length",
                       fmt::format("{} points over {} steps make {:g} sequences, more than {}; "
                                   "shorten the sequence or list grasps.sequences",
                                   g.points.size(), g.sequence_length, count, kMaxSequences));
    }
    std::vector<std::size_t> digits(static_cast<std::size_t>(g.sequence_length), 0);
    for (std::size_t i = 0; i < static_cast<std::size_t>(count); ++i) {
      GraspSequence sequence;
      for (const std::size_t d : digits) sequence.push_back(GraspStep{{g.points[d]}});
      task.sequences.push_back(std::move(sequence));
      for (std::size_t k = digits.size(); k-- > 0;) {  // odometer, last step fastest
        if (++digits[k] < g.points.size()) break;
        digits[k] = 0;
      }
    }
  }
  const std::string search = grasps.string("search", "exhaustive");
  if (search == "exhaustive") {
    task.search.kind = SequenceSearch::Kind::kExhaustive;
  } else if (search == "beam") {
    task.search.kind = SequenceSearch::Kind::kBeam;
  } else {
    throw InputError("grasps.search", fmt::format("must be \"exhaustive\" or \"beam\", got \"{}\"", search));
  }
  task.search.beam_width =
      grasps.integer("beam_width", task.search.beam_width, SequenceSearch::kBeamWidthRange);
  task.search.prefix_iterations = grasps.integer("beam_iterations", task.search.prefix_iterations,
                                                 SequenceSearch::kPrefixIterationsRange);
  if (task.search.kind == SequenceSearch::Kind::kBeam) {
    for (std::size_t s = 1; s < task.sequences.size(); ++s) {
      if (task.sequences[s].size() != task.sequences.front().size()) {
        throw InputError(
            "grasps.search",
            fmt::format("the beam search needs sequences of one length: grasps.sequences[{}] has "
                        "{} steps, grasps.sequences[0] has {}",
                        s, task.sequences[s].size(), task.sequences.front().size()));
      }
    }
  }
  grasps.finish();
  return from_rest;
}

Eigen::Vector2d readPoint(const json& value, const std::string& name) {
  if (!value.is_array() || value.size() != 2)
    throw InputError(name, "must be a point [x, y] in m, got " + detail::describe(value));
  return {detail::toNumber(value[0], name + "[0]"), detail::toNumber(value[1], name + "[1]")};
}

// limits.workspace: a box [[xmin, ymin], [xmax, ymax]] or a convex polygon of 3 or more
// vertices, either orientation (stored counter-clockwise).
void readWorkspace(const json& value, RobotLimits& l) {
  const std::string field = "limits.workspace";
  if (!value.is_array() || value.size() < 2 || !value[0].is_array()) {
    throw InputError(
        field, "must be a box [[xmin, ymin], [xmax, ymax]] or a convex polygon [[x, y], ...] in m, got " +
                   detail::describe(value));
  }
  std::vector<Eigen::Vector2d> points;
  for (std::size_t i = 0; i < value.size(); ++i)
    points.push_back(readPoint(value[i], fmt::format("{}[{}]", field, i)));
  if (points.size() == 2) {
    for (int axis = 0; axis < 2; ++axis) {
      if (!(points[0](axis) < points[1](axis))) {
        throw InputError(
            field, fmt::format("{}min must be less than {}max, got {:g} and {:g}", axis == 0 ? 'x' : 'y',
                               axis == 0 ? 'x' : 'y', points[0](axis), points[1](axis)));
      }
    }
    l.workspace = boxPolygon(points[0], points[1]);
    l.workspace_is_box = true;
    return;
  }
  const std::size_t n = points.size();
  const auto turn = [&](std::size_t i) {
    const Eigen::Vector2d a = points[(i + 1) % n] - points[i];
    const Eigen::Vector2d b = points[(i + 2) % n] - points[(i + 1) % n];
    return a.x() * b.y() - a.y() * b.x();
  };
  double area = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    area += points[i].x() * points[(i + 1) % n].y() - points[(i + 1) % n].x() * points[i].y();
  if (!(std::abs(area) > 0.0)) throw InputError(field, "the polygon has no area");
  if (area < 0.0) std::reverse(points.begin(), points.end());
  for (std::size_t i = 0; i < n; ++i) {
    if (!(turn(i) > 0.0)) {
      throw InputError(
          field, fmt::format("the polygon must be convex with distinct vertices; it turns the wrong way "
                             "at vertex {}",
                             (i + 1) % n));
    }
  }
  l.workspace = std::move(points);
}

Arm readArm(const json& value, std::size_t index) {
  const std::string path = fmt::format("limits.arms[{}]", index);
  ObjectReader arm(value, path);
  Arm a;
  a.name = arm.string("name", fmt::format("arm {}", index));
  const json* base = arm.find("base");
  if (base == nullptr) throw InputError(path + ".base", "is required: the arm's base position [x, y] in m");
  a.base = readPoint(*base, path + ".base");
  if (arm.find("max_reach") == nullptr)
    throw InputError(path + ".max_reach", "is required: the arm's reach in m");
  a.max_reach = arm.positiveNumber("max_reach", 0.0);
  a.min_reach = arm.number("min_reach", 0.0, 0.0, kInf);
  if (!(a.min_reach < a.max_reach)) {
    throw InputError(path + ".min_reach",
                     fmt::format("must be less than max_reach ({:g} m), got {:g}", a.max_reach, a.min_reach));
  }
  if (const json* sector = arm.find("sector")) {
    const std::string field = path + ".sector";
    if (!sector->is_array() || sector->size() != 2) {
      throw InputError(
          field, "must be [from, to] in rad (counter-clockwise from +x), got " + detail::describe(*sector));
    }
    const std::array<double, 2> s{detail::toNumber((*sector)[0], field + "[0]"),
                                  detail::toNumber((*sector)[1], field + "[1]")};
    const double width = s[1] - s[0];
    if (!(width > 0.0) || !(width < 2.0 * M_PI)) {
      throw InputError(
          field, fmt::format("must turn counter-clockwise by less than a full turn from `from` to `to`, "
                             "got {:g} to {:g} rad",
                             s[0], s[1]));
    }
    a.sector = s;
  }
  arm.finish();
  return a;
}

void readLimits(ObjectReader& top, Task& task) {
  const json* value = top.find("limits");
  if (value == nullptr) return;
  ObjectReader limits(*value, "limits");
  RobotLimits& l = task.limits;
  if (const json* workspace = limits.find("workspace")) readWorkspace(*workspace, l);
  const auto optionalPositive = [&](const char* key, std::optional<double>& out) {
    if (limits.find(key) != nullptr) out = limits.positiveNumber(key, 0.0);
  };
  optionalPositive("max_speed", l.max_speed);
  optionalPositive("max_angular_speed", l.max_angular_speed);
  optionalPositive("max_acceleration", l.max_acceleration);
  if (limits.find("min_gripper_distance") != nullptr)
    l.min_gripper_distance = limits.number("min_gripper_distance", 0.0, 0.0, kInf);
  optionalPositive("max_gripper_distance", l.max_gripper_distance);
  if (l.min_gripper_distance && l.max_gripper_distance &&
      !(*l.min_gripper_distance < *l.max_gripper_distance)) {
    throw InputError("limits.max_gripper_distance",
                     fmt::format("must be more than limits.min_gripper_distance ({:g} m), got {:g}",
                                 *l.min_gripper_distance, *l.max_gripper_distance));
  }
  if (const json* arms = limits.find("arms")) {
    if (!arms->is_array() || arms->empty())
      throw InputError(
          "limits.arms",
          "must be a list of arms {\"name\", \"base\", \"max_reach\", ...}, got " + detail::describe(*arms));
    for (std::size_t i = 0; i < arms->size(); ++i) {
      l.arms.push_back(readArm((*arms)[i], i));
      for (std::size_t j = 0; j < i; ++j) {
        if (l.arms[j].name == l.arms[i].name)
          throw InputError(fmt::format("limits.arms[{}].name", i),
                           fmt::format("\"{}\" names two arms", l.arms[i].name));
      }
    }
  }
  if (const json* weights = limits.find("weights")) {
    ObjectReader w(*weights, "limits.weights");
    LimitWeights& lw = l.weights;
    lw.workspace = w.number("workspace", lw.workspace, 0.0, kInf);
    lw.reach = w.number("reach", lw.reach, 0.0, kInf);
    lw.speed = w.number("speed", lw.speed, 0.0, kInf);
    lw.angular_speed = w.number("angular_speed", lw.angular_speed, 0.0, kInf);
    lw.acceleration = w.number("acceleration", lw.acceleration, 0.0, kInf);
    lw.gripper_distance = w.number("gripper_distance", lw.gripper_distance, 0.0, kInf);
    w.finish();
  }
  l.rate_margin = limits.number("rate_margin", l.rate_margin, 0.0, 0.5);
  l.distance_margin = limits.number("distance_margin", l.distance_margin, 0.0, 1.0);
  limits.finish();
}

// Drops the sequences that no arm can execute on the rope as it lies, with a warning; refuses a
// task that has none left.
void keepExecutableSequences(Task& task) {
  if (task.limits.arms.empty()) return;
  std::vector<GraspSequence> kept;
  std::string first_why;
  for (const GraspSequence& sequence : task.sequences) {
    std::string why;
    if (assignArms(task.limits, sequence, task.nominal, &why)) {
      kept.push_back(sequence);
    } else if (first_why.empty()) {
      first_why = why;
    }
  }
  if (kept.empty()) {
    throw InputError("limits.arms", fmt::format("no grasp sequence can be executed by these arms: of the {} "
                                                "sequences, the first fails at {}",
                                                task.sequences.size(), first_why));
  }
  if (kept.size() < task.sequences.size()) {
    task.warnings.push_back(
        fmt::format("limits.arms: {} of the {} grasp sequences cannot be executed by these arms "
                    "and are skipped (the first at {})",
                    task.sequences.size() - kept.size(), task.sequences.size(), first_why));
  }
  task.sequences = std::move(kept);
}

// "model" and "abstracted" (docs/abstracted.md). Needs the material (the damping's default).
void readModel(ObjectReader& top, Task& task) {
  const std::string kind = top.string("model", "full");
  if (kind == "full") {
    task.model.kind = ModelKind::kFull;
  } else if (kind == "abstracted") {
    task.model.kind = ModelKind::kAbstracted;
  } else {
    throw InputError("model", fmt::format("must be \"full\" or \"abstracted\", got \"{}\"", kind));
  }
  // The abstracted model's viscous damping matches our friction's slope at rest, μ/d.
  task.model.damping = task.material.friction / task.material.friction_smoothing;
  const json* value = top.find("abstracted");
  if (value == nullptr) return;
  ObjectReader abstracted(*value, "abstracted");
  task.model.damping = abstracted.number("damping", task.model.damping, 0.0, kInf);
  task.model.implicit.tolerance =
      abstracted.positiveNumber("newton_tolerance", task.model.implicit.tolerance);
  task.model.implicit.max_iterations = abstracted.integer(
      "newton_max_iterations", task.model.implicit.max_iterations, ImplicitEulerOptions::kMaxIterationsRange);
  abstracted.finish();
  if (task.model.kind == ModelKind::kFull) {
    task.warnings.push_back(
        "abstracted: ignored, the task's model is \"full\" (set \"model\": \"abstracted\")");
  }
}

}  // namespace

Placement readPlacement(const std::string& text, const std::string& field) {
  if (text == toString(Placement::kRigidFit)) return Placement::kRigidFit;
  if (text == toString(Placement::kFromStart)) return Placement::kFromStart;
  throw InputError(field, fmt::format("must be \"rigid_fit\" or \"from_start\", got \"{}\"", text));
}

std::vector<int> defaultGraspPoints(int num_masses) {
  std::vector<int> points;
  const int last = num_masses - 2;
  for (int k = 0; k < 4; ++k) {
    const int p = static_cast<int>(std::lround(k * last / 3.0));
    if (points.empty() || points.back() != p) points.push_back(p);
  }
  return points;
}

Task parseTask(std::string_view json_text) {
  const json root = detail::parseJson(json_text);
  ObjectReader top(root, "");
  Task task;
  task.description = top.string("description", "");

  static const json kEmpty = json::object();
  const json* rod_value = top.find("rod");
  ObjectReader rod(rod_value != nullptr ? *rod_value : kEmpty, "rod");
  task.num_masses = rod.integer("num_masses", task.num_masses, 3, kMaxMasses);
  RodMaterial& m = task.material;
  m.mass = rod.positiveNumber("mass", m.mass);
  m.stretch_stiffness = rod.positiveNumber("stretch_stiffness", m.stretch_stiffness);
  m.bending_stiffness = rod.number("bending_stiffness", m.bending_stiffness, 0.0, kInf);
  m.friction = rod.number("friction", m.friction, 0.0, kInf);
  m.friction_smoothing = rod.positiveNumber("friction_smoothing", m.friction_smoothing);
  m.bending_damping = rod.number("bending_damping", m.bending_damping, 0.0, kInf);
  m.stretch_damping = rod.number("stretch_damping", m.stretch_damping, 0.0, kInf);

  const int n = task.num_masses;
  const Eigen::Matrix2Xd initial_points = readPolyline(top.find("initial"), "initial");
  const Eigen::Matrix2Xd target_points = readPolyline(top.find("target"), "target");
  task.initial = toMassCount(initial_points, n, "initial", task.warnings);
  task.target = toMassCount(target_points, n, "target", task.warnings);
  const double initial_length = arcLength(initial_points);
  // A rope moved by earlier steps rests in another shape than it lies in; its length is the
  // rest shape's.
  const json* rest_value = top.find("rest");
  const Eigen::Matrix2Xd rest_points =
      rest_value != nullptr ? readPolyline(rest_value, "rest") : Eigen::Matrix2Xd();
  const double own_length = rest_value != nullptr ? arcLength(rest_points) : initial_length;
  task.rest_length = rod.positiveNumber("rest_length", own_length / (n - 1));
  rod.finish();
  task.nominal = nominalShape(task.initial, task.rest_length);
  checkRebuilt(task.nominal, task.rest_length, "initial", initial_points.cols());
  if (rest_value != nullptr) {
    const double apart = initial_length / arcLength(rest_points) - 1.0;
    if (std::abs(apart) > kSameRope) {
      throw InputError("rest",
                       fmt::format("is {:.4g} m long, the rope lies {:.4g} m long in `initial` ({:+.0f} %): "
                                   "more than {:.0f} % apart, so not the same rope",
                                   arcLength(rest_points), initial_length, 100.0 * apart, 100.0 * kSameRope));
    }
    task.rest = nominalShape(toMassCount(rest_points, n, "rest", task.warnings), task.rest_length);
    checkRebuilt(task.rest, task.rest_length, "rest", rest_points.cols());
  }

  const double rope_length = task.rest_length * (n - 1);
  const auto warnLength = [&](const char* what, double length) {
    const double off = length / rope_length - 1.0;
    if (std::abs(off) > kLengthWarning) {
      task.warnings.push_back(fmt::format("{} is {:.4g} m long, the rope {:.4g} m ({:+.1f} %)", what, length,
                                          rope_length, 100.0 * off));
    }
  };
  warnLength("initial", initial_length);
  warnLength("target", arcLength(target_points));

  const std::optional<bool> from_rest = readGrasps(top, task);
  readModel(top, task);
  const bool abstracted = task.model.kind == ModelKind::kAbstracted;
  // The prior work ran its implicit integrator at Δt = 0.05 s (paper Sec. V-A).
  task.schedule_settings.dt =
      top.positiveNumber("dt", abstracted ? kAbstractedDt : task.schedule_settings.dt);

  const json* robust_value = top.find("robust");
  ObjectReader robust(robust_value != nullptr ? *robust_value : kEmpty, "robust");
  task.ensemble.systems = robust.integer("systems", task.ensemble.systems, EnsembleOptions::kSystemsRange);
  task.ensemble.perturbation_std = robust.number("perturbation_std", task.ensemble.perturbation_std,
                                                 EnsembleOptions::kPerturbationStdRange);
  task.ensemble.rest_perturbation_std = robust.number(
      "rest_perturbation_std", task.ensemble.rest_perturbation_std, EnsembleOptions::kPerturbationStdRange);
  const double seed = robust.number("seed", 1.0, 0.0, 9007199254740992.0);
  if (seed != std::floor(seed))
    throw InputError("robust.seed", fmt::format("must be a whole number, got {}", seed));
  task.ensemble.seed = static_cast<std::uint64_t>(seed);
  // One std for both parameters, or each its own (the latter win).
  constexpr Range<double> kMaterialStd = EnsembleOptions::kMaterialStdRange;
  const double material_std = robust.number("material_std", task.ensemble.bending_std, kMaterialStd);
  task.ensemble.bending_std = robust.number("bending_std", material_std, kMaterialStd);
  task.ensemble.friction_std = robust.number("friction_std", material_std, kMaterialStd);
  task.ensemble.placement =
      readPlacement(robust.string("placement", toString(task.ensemble.placement)), "robust.placement");
  task.refine_systems =
      robust.integer("refine_systems", task.ensemble.systems, EnsembleOptions::kSystemsRange);
  if (task.refine_systems < task.ensemble.systems) {
    throw InputError("robust.refine_systems",
                     fmt::format("must be at least robust.systems ({}): the refinement's systems include the "
                                 "coarse search's, got {}",
                                 task.ensemble.systems, task.refine_systems));
  }
  task.validation_systems =
      robust.integer("validation_systems", task.validation_systems, 0, EnsembleOptions::kSystemsRange.max);
  task.growth_ratio = robust.number("growth_ratio", task.growth_ratio, 1.0, kInf);
  task.growth_rounds = robust.integer("growth_rounds", task.growth_rounds, 0, 16);
  robust.finish();

  const json* mppi_value = top.find("mppi");
  ObjectReader mppi(mppi_value != nullptr ? *mppi_value : kEmpty, "mppi");
  if (abstracted) task.mppi.iterations = 0;
  readFields(mppi, task.mppi);
  if (abstracted && task.mppi.iterations > 0) {
    throw InputError("mppi.iterations",
                     fmt::format("the abstracted model has no coarse search (the batched MPPI kernel "
                                 "implements the full model only); set it to 0 to refine from a zero "
                                 "control, got {}",
                                 task.mppi.iterations));
  }
  mppi.finish();
  if (task.search.kind == SequenceSearch::Kind::kBeam && task.mppi.iterations == 0) {
    throw InputError("grasps.search",
                     "the beam search runs MPPI on the sequences' prefixes; with "
                     "mppi.iterations 0 there is no coarse search (use \"exhaustive\")");
  }

  const json* weights_value = top.find("weights");
  ObjectReader weights(weights_value != nullptr ? *weights_value : kEmpty, "weights");
  readFields(weights, task.weights);
  weights.finish();

  const json* refine_value = top.find("refine");
  ObjectReader refine(refine_value != nullptr ? *refine_value : kEmpty, "refine");
  readFields(refine, task.refine);
  if (!(task.refine.max_damping > task.refine.initial_damping)) {
    throw InputError("refine.initial_damping",
                     fmt::format("must be below refine.max_damping ({}), got {}", task.refine.max_damping,
                                 task.refine.initial_damping));
  }
  readFields(refine, task.screening);
  task.early_stopping = refine.boolean("early_stopping", task.early_stopping);
  refine.finish();
  readLimits(top, task);
  top.finish();
  // An acceleration limit needs grippers that start at rest and a twist without jumps.
  task.schedule_settings.from_rest = from_rest.value_or(task.limits.max_acceleration.has_value());
  keepExecutableSequences(task);

  // Whole time steps per grasp and settle; the schedule checks and names the field.
  const bool range = task.decidesDurations();
  if (range && task.duration < task.schedule_settings.dt) {
    throw InputError("grasps.duration.min", fmt::format("{} s is less than one time step (dt = {} s)",
                                                        task.duration, task.schedule_settings.dt));
  }
  try {
    (void)task.schedule(task.sequences.front());
  } catch (const InputError& e) {
    const std::string field = range && e.field() == "duration" ? "duration.min" : e.field();
    throw InputError("grasps." + field, std::string(e.what()).substr(e.field().size() + 2));
  }
  if (range) (void)wholeTimeSteps(task.max_duration, task.schedule_settings.dt, "grasps.duration.max");

  const Eigen::Matrix2Xd& rest_shape = task.rest.size() != 0 ? task.rest : task.nominal;
  task.stability = estimateStability(Rod::restingIn(task.material, rest_shape), rest_shape);
  // Implicit Euler is stable at any step; the explicit bound concerns the full model only.
  if (abstracted) return task;
  if (!(task.stability.max_dt > 0.0)) {
    throw InputError("rod",
                     fmt::format("the rod's stiffness and mass give no stable time step (highest frequency "
                                 "{:g} rad/s); check mass, stretch_stiffness and bending_stiffness",
                                 task.stability.omega_max));
  }
  if (!(task.schedule_settings.dt <= task.stability.max_dt)) {
    throw InputError(
        "dt",
        fmt::format("{:g} s is unstable for this rod: the largest stable time step is {:.3g} s (highest "
                    "frequency {:.4g} rad/s from stretch_stiffness {:g} N/m, bending_stiffness {:g} N·m², "
                    "mass {:g} kg; damping rate {:.4g} 1/s)",
                    task.schedule_settings.dt, task.stability.max_dt, task.stability.omega_max,
                    m.stretch_stiffness, m.bending_stiffness, m.mass, task.stability.damping));
  }
  if (task.schedule_settings.dt > 0.5 * task.stability.max_dt) {
    task.warnings.push_back(
        fmt::format("dt: {:g} s is more than half the largest stable step at rest ({:.3g} s); large "
                    "deformations may make the rollout unstable",
                    task.schedule_settings.dt, task.stability.max_dt));
  }
  return task;
}

std::string taskWithRope(std::string_view task_json, const Eigen::Matrix2Xd& initial,
                         const Eigen::Matrix2Xd& rest) {
  json root = detail::parseJson(task_json);
  const auto points = [](const Eigen::Matrix2Xd& polyline) {
    json out = json::array();
    for (Eigen::Index i = 0; i < polyline.cols(); ++i) out.push_back({polyline(0, i), polyline(1, i)});
    return out;
  };
  root["initial"] = points(initial);
  root["rest"] = points(rest);
  return root.dump(2) + "\n";
}

PlannerOptions Task::plannerOptions(int threads) const {
  PlannerOptions options;
  options.mppi = mppi;
  options.refine = refine;
  options.screening = screening;
  options.search = search;
  options.execution.threads = threads;
  return options;
}

Task loadTask(const std::filesystem::path& path) {
  return parseTask(readFile(path, path.string()));
}

}  // namespace dloplan
