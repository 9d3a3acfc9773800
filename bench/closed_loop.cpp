// Closing the loop (docs/closed_loop.md): plans each task once, then runs the plan on "real"
// ropes that the planner does not know, open loop and closed loop (after every grasp step the
// camera sees the rope with noise and the rest of the plan is replanned from there), and
// reports how many end within 1 cm RMS of the target, the mean terminal cost and the times.
//
//   dloplan_bench_closed_loop [--tasks s_shape,pretzel] [--ropes 16] [--seed 1] [--plan-seed S] [--noise
//   0.001]
//                             [--fine 1] [--modes open,replan,first] [--replan-std RAD]
//                             [--spread 1] [--threads N] [--animate PATH.html] [--animate-rope K]
//                             [--animate-mode first] [--image-gripper 1] [--save-frames DIR]
//                             [--replan-systems S] [--replan-iterations K] [--replan-dt DT]
//                             [--replan-step-hessian K] [--replan-held-out 0|1] [--replan-expected TOL]
//
// A real rope: the task's rope with its edge directions off by σ 0.2 rad (placed by rigid fit),
// α and μ each scaled by a factor uniform in [0.7, 1.3], and (with --fine 1, the default) a
// structural mismatch: twice as many masses (2N − 1, same length, weight, EI and friction per
// length; springs twice as stiff; Δt 5e-4 s), grasped by the fine pair at the start of the
// coarse pair's edge. The camera sees its masses with Gaussian noise of --noise m per
// coordinate. Modes: "open" runs the plan as planned; "replan" replans without search after
// every step from the observed positions, rope at rest; "velocity" the same with velocities
// from a second frame 1/30 s earlier; "search" replans with --search; "calibrated" first fits α
// and μ to three exploratory drags of the rope (dloplan_bench_calibration's), refines the whole
// plan for them from the rope as seen at rest before the first step, then replans as "replan" does with
// that material; "first" is "calibrated" without the calibration. First, the motion
// study: how far the nominal rope's final shape moves when a step is restarted from its positions at rest
// instead of continuing the motion. --replan-std is the σ of the ensemble around each observation (default
// ReplanOptions'); --spread scales the real ropes' differences (0: the nominal rope itself, a check of the
// loop). --animate writes the first task's real rope number --animate-rope (default 0), closed loop in
// --animate-mode (default first) and open loop (faint), as an HTML animation with the camera's observations.
// With the perception library (DLOPLAN_WITH_PERCEPTION), every mode that observes also runs as
// "<mode>_images" (replan_images, first_images, velocity_images, search_images, calibrated_images):
// the camera is a camera. After each step the real rope is rendered into a synthetic top-down frame
// (tests/support/scene.hpp: 640x480, centred on the task's initial/target bounding box, about 1 mm per
// pixel; camera noise 3 grey levels, blur 0.8 px, a 20 % lighting gradient, JPEG 90, a textured table,
// the rope 8 mm wide) with the gripper still over the grasped part (the step's first grasp point, 2
// rope widths long, 5 cm wide), and dloplan::perception::observe finds its centreline (the rope's
// length from the task, the model's expectation as `previous`); the replan is the mode's. The first
// look before the first step sees the resting rope once, without a gripper. An observation that fails
// (InputError) is reported and counted, and that step falls back to the noisy polyline. The
// calibration's exploratory drags stay polylines with --noise. --image-gripper 0 leaves the gripper out
// of the frames; --save-frames DIR writes every frame and its overlay (observe's debug) there, with a
// line per frame of what was found against the truth. --plan-seed sets the task's robust.seed (the
// ensemble's perturbations and MPPI's noise) for the plan; --seed draws the real ropes and the camera's
// noise. Each share is printed with its count and 95 % Wilson interval. The --replan-* options set
// the replans' budget (ReplanOptions' fields; 0 or a negative value: the task's, as documented
// there); every mode that replans also runs as "<mode>_thorough" (after "_images" when both),
// with the task's budget (replan --thorough), the baseline of docs/closed_loop.md "The replan's
// pace". Per mode it prints the time of each replan before the first step and after a step
// (median, mean, max) and how many were refined at the task's step.

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "dloplan/common/random.hpp"
#include "dloplan/control/rollout.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/model/stability.hpp"
#include "dloplan/planner/planner.hpp"
#include "dloplan/planner/replan.hpp"
#include "dloplan/refine/calibration.hpp"
#include "dloplan/render/animation.hpp"
#include "exploration.hpp"

#ifdef DLOPLAN_WITH_PERCEPTION
#include <opencv2/imgcodecs.hpp>
#include "dloplan/common/error.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/perception/camera.hpp"
#include "dloplan/perception/observe.hpp"
#include "support/scene.hpp"
#endif

#include <algorithm>
#include <optional>

namespace {

using namespace dloplan;

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double rms(const Eigen::Matrix2Xd& a, const Eigen::Matrix2Xd& b) {
  return std::sqrt((a - b).squaredNorm() / static_cast<double>(a.cols()));
}

// A rope the planner does not know, with its own discretization and integrator.
struct RealRope {
  RodSystem system;
  double dt = 1e-3;
  int scale = 1;  // fine masses per coarse edge
};

RealRope makeRealRope(const Task& task, std::uint64_t seed, int index, bool fine, double spread) {
  EnsembleOptions shape;
  shape.seed = seed;
  shape.perturbation_std = 0.2 * spread;
  const NormalStream draws(seed, 77, static_cast<std::uint32_t>(index));
  RodMaterial material = task.material;
  material.bending_stiffness *= 1.0 + spread * (0.6 * draws.uniform(0) - 0.3);
  material.friction *= 1.0 + spread * (0.6 * draws.uniform(1) - 0.3);
  const Eigen::Matrix2Xd coarse =
      perturbedShape(task.nominal, shape, EnsemblePurpose::kEvaluation, index + 1000);
  if (!fine) return {restingSystem(material, coarse), task.schedule_settings.dt, 1};
  const int n = static_cast<int>(coarse.cols());
  const int m = 2 * n - 1;
  Eigen::Matrix2Xd points(2, m);
  for (int i = 0; i < n; ++i) points.col(2 * i) = coarse.col(i);
  for (int i = 0; i + 1 < n; ++i) points.col(2 * i + 1) = 0.5 * (coarse.col(i) + coarse.col(i + 1));
  const double per_point = static_cast<double>(n) / m;
  material.mass *= per_point;
  material.friction *= per_point;
  material.stretch_stiffness *= 2.0;
  material.stretch_damping *= 2.0;
  return {restingSystem(material, points), 5e-4, 2};
}

// The schedule of a plan on the real rope: its grasp points mapped to the real masses.
ControlSchedule realSchedule(const ControlSchedule& schedule, const RealRope& real) {
  GraspSequence sequence = schedule.sequence();
  for (GraspStep& step : sequence) {
    for (int& point : step.points) point *= real.scale;
  }
  return {sequence, schedule.durations(), schedule.pieces(), real.dt, schedule.settle()};
}

// The real rope's masses at the model's resolution.
Eigen::Matrix2Xd asModel(const Eigen::Matrix2Xd& real, int n) {
  return real.cols() == n ? real : resampleByArcLength(real, n);
}

Eigen::Matrix2Xd noisy(const Eigen::Matrix2Xd& x, double noise, std::uint64_t seed, int rope, int frame) {
  const NormalStream draws(seed, 91, static_cast<std::uint32_t>(rope), static_cast<std::uint32_t>(frame));
  Eigen::Matrix2Xd out = x;
  for (Eigen::Index i = 0; i < x.size(); ++i)
    out.data()[i] += noise * draws.normal(static_cast<std::uint32_t>(i));
  return out;
}

// The mode without its suffixes "_images" and "_thorough" (in that order), and which it has.
struct Mode {
  std::string base;
  bool images = false;
  bool thorough = false;  // replans with the task's budget (ReplanOptions::thorough), not a replan's
};
Mode parseMode(const std::string& mode) {
  Mode out{mode};
  const auto strip = [&](std::string_view suffix) {
    if (!out.base.ends_with(suffix)) return false;
    out.base.resize(out.base.size() - suffix.size());
    return true;
  };
  out.thorough = strip("_thorough");
  out.images = strip("_images");
  return out;
}

// What the image observations of one run found.
struct ImageStats {
  int observations = 0;          // frames observed (successful or not)
  int failures = 0;              // InputError: the step fell back to the noisy polyline
  std::vector<double> error_mm;  // per successful observation: mean centreline error to the truth
  std::vector<double> endpoint_mm;
  double observe_seconds = 0.0;  // observe() alone, over every frame
  double render_seconds = 0.0;
  std::vector<std::string> messages;
};

struct ImageCamera;  // with the perception library only

#ifdef DLOPLAN_WITH_PERCEPTION
// The camera above the table: the frame's geometry and look, the rope's length.
struct ImageCamera {
  scene::SceneOptions scene;
  double rope_length = 0.0;
  bool gripper = true;      // the gripper over the grasped part at the release
  std::string save_frames;  // a folder for every frame and its overlay; empty: none
};

ImageCamera imageCamera(const Task& task) {
  ImageCamera c;
  Eigen::Matrix2Xd both(2, task.initial.cols() + task.target.cols());
  both << task.initial, task.target;
  const Eigen::Vector2d low = both.rowwise().minCoeff(), high = both.rowwise().maxCoeff();
  const Eigen::Vector2d size = high - low;
  c.scene.width = 640;
  c.scene.height = 480;
  c.scene.centre_table = 0.5 * (low + high);
  // 1 mm per pixel fits a workspace of 0.6 x 0.45 m with 2 cm to spare; a larger one, coarser.
  c.scene.metres_per_pixel = 0.001 * std::max({1.0, size.x() / 0.6, size.y() / 0.45});
  c.scene.rope_width = 0.008;
  c.scene.table_texture = true;
  c.scene.noise_std = 3.0;
  c.scene.blur_sigma = 0.8;
  c.scene.lighting_gradient = 0.2;
  c.scene.jpeg_quality = 90;
  c.rope_length = task.rest_length * (task.num_masses - 1);
  return c;
}

// One frame of the real rope (`truth`, its masses), the gripper over arc fraction `grasp_at` when
// it is not negative, observed with `previous` as the prior. Empty on an InputError, which is reported.
std::optional<Eigen::Matrix2Xd> observeImage(const ImageCamera& camera, const Eigen::Matrix2Xd& truth,
                                             double grasp_at, const Eigen::Matrix2Xd& previous,
                                             std::uint64_t seed, int rope, int frame, const std::string& what,
                                             ImageStats& stats) {
  scene::SceneOptions o = camera.scene;
  o.centreline = truth;
  if (grasp_at >= 0.0 && camera.gripper)
    o.occluder = scene::Occluder{grasp_at, 2.0 * o.rope_width / camera.rope_length, 0.05};
  o.seed = seed * 1000003ULL + 1000ULL * static_cast<std::uint64_t>(rope) + static_cast<std::uint64_t>(frame);
  const auto render_start = std::chrono::steady_clock::now();
  const scene::Scene frame_image = scene::renderScene(o);
  stats.render_seconds += seconds(render_start);
  const std::string saved = camera.save_frames.empty()
                                ? std::string()
                                : fmt::format("{}/rope{}_frame{}", camera.save_frames, rope, frame);
  if (!saved.empty()) cv::imwrite(saved + ".png", frame_image.bgr);
  ++stats.observations;
  perception::ObserveOptions options;
  options.rope_length = camera.rope_length;
  options.previous = previous;
  options.keep_debug = !camera.save_frames.empty();
  const auto start = std::chrono::steady_clock::now();
  try {
    const perception::Camera cam = perception::parseCamera(frame_image.camera.dump());
    const perception::ImageView view{frame_image.bgr.data, frame_image.bgr.cols, frame_image.bgr.rows,
                                     static_cast<std::ptrdiff_t>(frame_image.bgr.step[0]),
                                     perception::ImageView::Order::bgr};
    const perception::Observation seen = perception::observe(cam, view, nullptr, options);
    stats.observe_seconds += seconds(start);
    checkObservedPoints(seen.positions, camera.rope_length, "observation");
    const scene::CentrelineError error = scene::compareCentrelines(seen.positions, truth, o.rope_width);
    if (!saved.empty()) {
      // The overlay, and one line: what was found against the truth.
      std::ofstream(saved + "_overlay.png", std::ios::binary) << perception::overlayPng(view, seen);
      std::string hidden;
      for (const auto& [from, to] : seen.occluded) hidden += fmt::format(" [{:.3f}, {:.3f}]", from, to);
      fmt::print(
          "  frame {}: rope {}, {}: error {:.2f} mm, ends {:.2f} mm, length {:.3f} of the truth, order {}, "
          "crossings {}, end from {}, bridged (m):{}\n",
          saved, rope, what, error.mean_mm, error.endpoint_mm, error.length_ratio,
          error.order_right ? "right" : "wrong", seen.crossings,
          seen.end == perception::EndReference::previous ? "previous" : "image",
          hidden.empty() ? " none" : hidden);
    }
    stats.error_mm.push_back(error.mean_mm);
    stats.endpoint_mm.push_back(error.endpoint_mm);
    return seen.positions;
  } catch (const InputError& e) {
    stats.observe_seconds += seconds(start);
    ++stats.failures;
    stats.messages.push_back(fmt::format("rope {}, {}: {} (hidden {:.1f} %)", rope, what, e.what(),
                                         100.0 * frame_image.hidden_fraction));
    fmt::print("  observation failed: {}\n", stats.messages.back());
    std::fflush(stdout);
    return std::nullopt;
  }
}
#endif

double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

// One real rope's run, for --animate: its frames at the model's resolution (every `scale`-th
// mass) and what the camera saw after each step.
struct Recording {
  int frame_steps = 1;  // real time steps between frames
  std::vector<int> steps;
  std::vector<Eigen::Matrix2Xd> frames;
  std::vector<AnimationObservation> observations;

  // Frame of the segment that started at real time step `offset`; a segment's first frame is the
  // last one of the segment before.
  void record(int offset, int t, int last, const RodState& state, int scale) {
    if ((t == 0 && offset > 0) || (t % frame_steps != 0 && t != last)) return;
    const Eigen::Index n = (state.x.cols() - 1) / scale + 1;
    Eigen::Matrix2Xd x(2, n);
    for (Eigen::Index i = 0; i < n; ++i) x.col(i) = state.x.col(i * scale);
    steps.push_back(offset + t);
    frames.push_back(std::move(x));
  }
};

struct Outcome {
  double rms = 0.0;
  int told = 0;   // calibrated: parameters the fit told
  int asked = 0;  // and asked for
  double calibrate_seconds = 0.0;
  double cost = 0.0;
  double replan_seconds = 0.0;
  int replans = 0;
  std::vector<double> look_seconds;  // the replan before the first step (first, calibrated)
  std::vector<double> step_seconds;  // each replan after a step
  int at_task_step = 0;              // replans refined at the task's step (ReplanOptions::dt)
  ImageStats images;                 // the image modes' observations
};

// Runs the plan on the real rope; with replanning, observes and replans after every step (in the
// "_images" modes from frames of `camera`, which they need).
Outcome execute(const Task& task, const PlannerOptions& options, const SequenceOutcome& plan,
                const RealRope& real, const std::string& mode_name, double noise,
                const ReplanOptions& replan_base, std::uint64_t seed, int rope, const ImageCamera* camera,
                Recording* recording = nullptr) {
  const Mode parsed = parseMode(mode_name);
  const std::string& mode = parsed.base;
  if (parsed.images && camera == nullptr) throw std::logic_error("an image mode needs the camera");
  PlanningTask planning = task.planningTask();
  const Dynamics real_dynamics = Dynamics::make(ModelSettings{}, real.dt);
  RodSystem state = real.system;
  const GraspSequence& sequence = plan.sequence;
  ControlSchedule schedule = task.schedule(sequence, plan.durations);
  Eigen::VectorXd controls = plan.theta;
  NominalRope model_rope = task.rope();
  // The rest shape the replans assume: the task's (the model's rope), or the rope as the camera
  // saw it at rest before the plan (calibrated).
  Eigen::Matrix2Xd rest = task.nominal;
  Outcome outcome;
  const int frame_gap = static_cast<int>(std::lround(1.0 / 30.0 / real.dt));
  ReplanOptions replan_options = parsed.thorough ? ReplanOptions::thorough(replan_base) : replan_base;
  replan_options.search = mode == "search";
  int elapsed = 0;  // real time steps run so far
  // The camera's view of the real rope's masses `x` (gripper over arc fraction `grasp_at`, none when
  // negative), or
  // nothing when the image could not be observed (or this is not an image mode).
  const auto fromImage = [&](const Eigen::Matrix2Xd& x, double grasp_at, const Eigen::Matrix2Xd& previous,
                             int frame, const std::string& what) -> std::optional<Eigen::Matrix2Xd> {
#ifdef DLOPLAN_WITH_PERCEPTION
    if (parsed.images)
      return observeImage(*camera, x, grasp_at, previous, seed, rope, frame, what, outcome.images);
#else
    (void)x, (void)grasp_at, (void)previous, (void)frame, (void)what;
#endif
    return std::nullopt;
  };
  if (mode == "calibrated") {
    // Three exploratory drags of the rope as it lies (laid back the same way after each), α and
    // μ fitted to them (those the fit tells; the others keep the task's values).
    const auto start = std::chrono::steady_clock::now();
    std::vector<CalibrationTrial> trials;
    const std::vector<dloplan::bench::ExplorationMotion> motions = dloplan::bench::explorationMotions();
    for (std::size_t k = 0; k < motions.size(); ++k) {
      trials.push_back(dloplan::bench::recordExploration(
          real.system, real.dt, real.scale, task.num_masses, task.rest_length, task.schedule_settings.dt,
          motions[k], noise, seed, 1000 * rope + static_cast<int>(k)));
    }
    CalibrationOptions calibration;
    calibration.noise = std::max(noise, 1e-6);
    const CalibrationSummary fit = calibrate(task.material, task.schedule_settings.dt, trials, calibration);
    planning.material = fit.material;
    for (const CalibrationSummary::Parameter& p : fit.parameters) outcome.told += p.identifiable ? 1 : 0;
    outcome.asked = static_cast<int>(fit.parameters.size());
    outcome.calibrate_seconds = seconds(start);
  }
  if (mode == "calibrated" || mode == "first") {
    // The whole plan refined from the rope as the camera sees it before the first step: the mean
    // of a second of noisy frames, or one image of it (no gripper yet).
    RopeObservation observation;
    if (std::optional<Eigen::Matrix2Xd> seen =
            fromImage(real.system.initial.x, -1.0, task.nominal, 0, "before the first step")) {
      observation.points = std::move(*seen);
    } else {
      Eigen::Matrix2Xd still = Eigen::Matrix2Xd::Zero(2, real.system.initial.x.cols());
      for (int k = 0; k < dloplan::bench::kStillFrames; ++k) {
        still += noisy(real.system.initial.x, noise, seed, rope, 100 + k) / dloplan::bench::kStillFrames;
      }
      observation.points = still;
    }
    if (recording != nullptr) recording->observations.push_back({0, observation.points});
    // The rope lies at rest: the observed shape is its rest shape too, for this replan and the
    // later ones.
    const ObservedRope observed = observeRope(observation, task.nominal, task.nominal, task.rest_length);
    rest = observed.rope.shape;
    model_rope = NominalRope(rest);
    const auto replan_start = std::chrono::steady_clock::now();
    const PlannerSummary summary =
        replan(planning, model_rope, remainingSteps(schedule, controls, 0), replan_options, options);
    outcome.replan_seconds += seconds(replan_start);
    outcome.look_seconds.push_back(seconds(replan_start));
    if (summary.dt == task.schedule_settings.dt) ++outcome.at_task_step;
    ++outcome.replans;
    controls = summary.best().theta;
  }
  for (int step = 0; mode != "open" && step + 1 < static_cast<int>(sequence.size()); ++step) {
    // One step on the real rope, remembering the frame 1/30 s before its end.
    const ControlSchedule on_real = realSchedule(schedule, real);
    const int until = on_real.stepLength(0);
    RodState end = state.initial;
    RodState before = state.initial;
    (void)simulateRollout(real_dynamics, state.rod, state.initial, on_real, controls,
                          [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
                            if (t == until - frame_gap) before = s;
                            if (t == until) end = s;
                            if (recording != nullptr && t <= until)
                              recording->record(elapsed, t, until, s, real.scale);
                          });
    state.initial = end;
    elapsed += until;
    // Where the model expects the rope (which tells the observation's direction, and is the
    // image observation's prior).
    const RodState expected =
        stateAfterSteps(task.dynamics(), nominalSystem(planning.material, model_rope), schedule, controls, 1);
    // The gripper that held the rope is still over it at the release: the step's (first) grasp point.
    const std::vector<int>& grasped = schedule.sequence().front().points;
    const double grasp_at =
        grasped.empty() ? -1.0 : static_cast<double>(grasped.front()) / (task.num_masses - 1);
    RopeObservation observation;
    const std::string what = fmt::format("after step {}", step + 1);
    std::optional<Eigen::Matrix2Xd> seen = fromImage(end.x, grasp_at, expected.x, 2 * step + 1, what);
    observation.points = seen ? std::move(*seen) : noisy(end.x, noise, seed, rope, 2 * step);
    if (recording != nullptr) recording->observations.push_back({elapsed, observation.points});
    if (mode == "velocity") {
      std::optional<Eigen::Matrix2Xd> earlier =
          seen ? fromImage(before.x, grasp_at, expected.x, 2 * step + 2, what + ", the earlier frame")
               : std::nullopt;
      if (seen && !earlier)
        observation.points = noisy(end.x, noise, seed, rope, 2 * step);  // both or neither
      observation.previous = earlier ? std::move(*earlier) : noisy(before.x, noise, seed, rope, 2 * step + 1);
      observation.seconds_before = frame_gap * real.dt;
    }
    const ObservedRope observed = observeRope(observation, expected.x, rest, task.rest_length);
    model_rope = observed.rope;
    const RemainingPlan remaining = remainingSteps(schedule, controls, 1);
    const auto start = std::chrono::steady_clock::now();
    const PlannerSummary summary = replan(planning, observed.rope, remaining, replan_options, options);
    outcome.replan_seconds += seconds(start);
    outcome.step_seconds.push_back(seconds(start));
    if (summary.dt == task.schedule_settings.dt) ++outcome.at_task_step;
    ++outcome.replans;
    schedule = task.schedule(summary.best().sequence, summary.best().durations);
    controls = summary.best().theta;
  }
  // The last step (all of them when open loop), settle included.
  const ControlSchedule last_steps = realSchedule(schedule, real);
  const RolloutResult r =
      simulateRollout(real_dynamics, state.rod, state.initial, last_steps, controls,
                      [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
                        if (recording != nullptr)
                          recording->record(elapsed, t, last_steps.numTimeSteps(), s, real.scale);
                      });
  const Eigen::Matrix2Xd final_shape = asModel(r.final_state.x, task.num_masses);
  outcome.rms = r.diverged ? std::numeric_limits<double>::infinity() : rms(final_shape, task.target);
  outcome.cost = task.weights.goal * (final_shape - task.target).squaredNorm();
  return outcome;
}

// How far the nominal rope's final shape moves when the plan is restarted after `k` steps from
// the positions alone (at rest), or with velocities from a frame 1/30 s earlier.
void motionStudy(const Task& task, const SequenceOutcome& plan) {
  const Eigen::VectorXd& theta = plan.theta;
  const Dynamics dynamics = task.dynamics();
  const ControlSchedule schedule = task.schedule(plan.sequence, plan.durations);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const RolloutResult truth = simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta);
  for (int k = 1; k < schedule.numSteps(); ++k) {
    const int until = schedule.stepStart(k);
    const int gap = static_cast<int>(std::lround(1.0 / 30.0 / task.schedule_settings.dt));
    RodState end, before;
    (void)simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta,
                          [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
                            if (t == until - gap) before = s;
                            if (t == until) end = s;
                          });
    const RemainingPlan remaining = remainingSteps(schedule, theta, k);
    const ControlSchedule rest_schedule = task.schedule(remaining.sequence, remaining.durations);
    const auto finalFrom = [&](const Eigen::Matrix2Xd& velocity) {
      const RodSystem restart = nominalSystem(task.material, NominalRope(end.x, task.nominal, velocity));
      return simulateRollout(dynamics, restart.rod, restart.initial, rest_schedule, remaining.theta)
          .final_state.x;
    };
    const Eigen::Matrix2Xd exact = finalFrom(end.v);
    const Eigen::Matrix2Xd at_rest = finalFrom(Eigen::Matrix2Xd::Zero(2, end.x.cols()));
    const Eigen::Matrix2Xd estimated = finalFrom((end.x - before.x) / (gap * task.schedule_settings.dt));
    const auto largest = [&](const Eigen::Matrix2Xd& x) {
      return (x - truth.final_state.x).colwise().norm().maxCoeff();
    };
    fmt::print(
        "  after step {}: fastest mass {:.0f} mm/s; final shape moves (largest mass, RMS): exact state "
        "{:.3f} mm; at rest {:.2f} mm, {:.2f} mm; velocity from a frame 1/30 s earlier {:.2f} mm, {:.2f} "
        "mm\n",
        k, 1e3 * end.v.colwise().norm().maxCoeff(), 1e3 * largest(exact), 1e3 * largest(at_rest),
        1e3 * rms(at_rest, truth.final_state.x), 1e3 * largest(estimated),
        1e3 * rms(estimated, truth.final_state.x));
  }
}

// One real rope closed loop in `mode` (solid) and open loop (faint), with what the camera saw.
void writeAnimation(const std::string& path, const Task& task, const PlannerOptions& options,
                    const SequenceOutcome& best, const RealRope& real, int rope, const std::string& mode,
                    double noise, const ReplanOptions& replan_options, std::uint64_t seed,
                    const ImageCamera* camera) {
  Recording closed, open;
  closed.frame_steps = open.frame_steps = static_cast<int>(std::lround(0.02 / real.dt));  // 50 fps
  const Outcome c =
      execute(task, options, best, real, mode, noise, replan_options, seed, rope, camera, &closed);
  const Outcome o =
      execute(task, options, best, real, "open", noise, replan_options, seed, rope, nullptr, &open);
  if (closed.steps != open.steps) throw std::logic_error("the open and closed runs have other frames");
  Animation a;
  const Mode parsed = parseMode(mode);
  const std::string loop =
      (parsed.base == "first"        ? std::string("replanned before the first step and after every step")
       : parsed.base == "calibrated" ? std::string("calibrated, then replanned before and after every step")
                                     : std::string("replanned after every step")) +
      (parsed.images ? ", observed from camera images" : "");
  a.description = fmt::format(
      "{} — a \"real\" rope the planner does not know{}, {}: {} (RMS {:.1f} mm from the "
      "target) and open loop (faint, {:.1f} mm)",
      task.description, real.scale > 1 ? " (2N − 1 masses, every other one drawn)" : "",
      parsed.images ? std::string("rendered camera frames")
                    : fmt::format("camera noise {:g} mm", 1e3 * noise),
      loop, 1e3 * c.rms, 1e3 * o.rms);
  a.dt = real.dt;
  a.frame_steps = closed.frame_steps;
  a.steps = closed.steps;
  a.systems = {std::move(closed.frames), std::move(open.frames)};
  a.diverged = {false, false};
  a.initial = a.systems.front().front();
  a.target = task.target;
  a.sequence = best.sequence;
  const ControlSchedule schedule = task.schedule(best.sequence, best.durations);
  a.durations = schedule.durations();
  for (int k = 0; k <= schedule.numSteps(); ++k) a.step_starts.push_back(schedule.stepStart(k));
  a.settle = schedule.settle();
  a.observations = std::move(closed.observations);
  a.rope_label = "real rope, " + loop;
  a.others_label = "the same rope, open loop";
  writeFileAtomically(path, animationHtml(a));
  fmt::print("animation of real rope {}: {} ({} {:.1f} mm, open loop {:.1f} mm RMS)\n", rope, path, mode,
             1e3 * c.rms, 1e3 * o.rms);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> tasks = {"s_shape", "pretzel"};
  std::vector<std::string> modes = {"open", "replan", "first"};
  int ropes = 16;
  std::uint64_t seed = 1;
  std::optional<std::uint64_t> plan_seed;  // the task's robust.seed unless given
  double noise = 1e-3;
  bool fine = true;
  double spread = 1.0;          // 0: real ropes that are the nominal one (a check of the loop itself)
  ReplanOptions replan_budget;  // --replan-std, --replan-systems, --replan-iterations, --replan-validation
  int threads = 0;
  std::string animate;
  int animate_rope = 0;
  std::string animate_mode = "first";
  bool image_gripper = true;  // the image modes: the gripper in the frame after each step
  std::string save_frames;    // the image modes: a folder for the frames and their overlays
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string flag = argv[a];
    const std::string value = argv[a + 1];
    if (flag == "--tasks")
      tasks = dloplan::bench::splitList(value);
    else if (flag == "--modes")
      modes = dloplan::bench::splitList(value);
    else if (flag == "--ropes")
      ropes = std::stoi(value);
    else if (flag == "--seed")
      seed = std::stoull(value);
    else if (flag == "--plan-seed")
      plan_seed = std::stoull(value);
    else if (flag == "--noise")
      noise = std::stod(value);
    else if (flag == "--fine")
      fine = value != "0";
    else if (flag == "--threads")
      threads = std::stoi(value);
    else if (flag == "--replan-systems")
      replan_budget.systems = std::stoi(value);
    else if (flag == "--replan-iterations")
      replan_budget.max_iterations = std::stoi(value);
    else if (flag == "--replan-dt")
      replan_budget.dt = std::stod(value);
    else if (flag == "--replan-expected")
      replan_budget.expected_decrease_tolerance = std::stod(value);
    else if (flag == "--replan-step-hessian")
      replan_budget.step_hessian_interval = std::stoi(value);
    else if (flag == "--replan-held-out")
      replan_budget.held_out = value != "0";
    else if (flag == "--replan-std")
      replan_budget.perturbation_std = std::stod(value);
    else if (flag == "--spread")
      spread = std::stod(value);
    else if (flag == "--animate")
      animate = value;
    else if (flag == "--animate-rope")
      animate_rope = std::stoi(value);
    else if (flag == "--animate-mode")
      animate_mode = value;
    else if (flag == "--image-gripper")
      image_gripper = value != "0";
    else if (flag == "--save-frames")
      save_frames = value;
    else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  for (const std::string& mode : modes) {
    const Mode parsed = parseMode(mode);
    if (parsed.base != "open" && parsed.base != "replan" && parsed.base != "first" &&
        parsed.base != "velocity" && parsed.base != "search" && parsed.base != "calibrated") {
      fmt::print(stderr, "--modes: unknown mode {}\n", mode);
      return 2;
    }
    if ((parsed.images || parsed.thorough) && parsed.base == "open") {
      fmt::print(stderr, "--modes: open loop observes nothing: no {}\n", mode);
      return 2;
    }
#ifndef DLOPLAN_WITH_PERCEPTION
    if (parsed.images) {
      fmt::print(stderr,
                 "--modes: {} needs the perception library (configure with -DDLOPLAN_PERCEPTION=ON)\n", mode);
      return 2;
    }
#endif
  }
  fmt::print(
      "machine: {}, {} hardware threads; threads {}; {} real ropes, seed {}, noise {:g} m, spread {:g}, "
      "replan σ {:g} rad, replan systems {}, iterations {}, step Hessian every {} (0: the task's), held-out "
      "systems {}, expected decrease {:g} (< 0: the task's), dt {:g} (0: auto, < 0: the task's), {}\n",
      dloplan::bench::cpuModel(), std::thread::hardware_concurrency(), threads, ropes, seed, noise, spread,
      replan_budget.perturbation_std, replan_budget.systems, replan_budget.max_iterations,
      replan_budget.step_hessian_interval, replan_budget.held_out, replan_budget.expected_decrease_tolerance,
      replan_budget.dt,
      fine ? "fine real ropes (2N - 1 masses, dt 5e-4)" : "real ropes of the model's resolution");
  for (const std::string& name : tasks) {
    const std::string file =
        name.ends_with(".json") ? name : std::string(DLOPLAN_SOURCE_DIR) + "/examples/" + name + ".json";
    Task task = loadTask(file);
    if (plan_seed) task.ensemble.seed = *plan_seed;
    const PlannerOptions options = task.plannerOptions(threads);
#ifdef DLOPLAN_WITH_PERCEPTION
    ImageCamera image_camera = imageCamera(task);
    image_camera.gripper = image_gripper;
    image_camera.save_frames = save_frames;
    const ImageCamera* camera = &image_camera;
    const bool any_images =
        std::any_of(modes.begin(), modes.end(), [](const std::string& m) { return parseMode(m).images; }) ||
        parseMode(animate_mode).images;
    if (any_images) {
      fmt::print(
          "camera: {}x{} px, {:.3g} mm per pixel, centred at ({:.3f}, {:.3f}) m; noise {:g}, blur {:g} px, "
          "lighting gradient {:g}, JPEG {}, textured table; rope {:g} mm wide, {:.3f} m long; {}\n",
          image_camera.scene.width, image_camera.scene.height, 1e3 * image_camera.scene.metres_per_pixel,
          image_camera.scene.centre_table.x(), image_camera.scene.centre_table.y(),
          image_camera.scene.noise_std, image_camera.scene.blur_sigma, image_camera.scene.lighting_gradient,
          image_camera.scene.jpeg_quality, 1e3 * image_camera.scene.rope_width, image_camera.rope_length,
          image_gripper
              ? fmt::format("the gripper over the grasp point after each step, {:g} mm along the rope, 50 mm "
                            "wide",
                            2e3 * image_camera.scene.rope_width)
              : std::string("no gripper in the frames (--image-gripper 0)"));
    }
#else
    const ImageCamera* camera = nullptr;
    (void)image_gripper;
#endif
    const auto start = std::chrono::steady_clock::now();
    const PlannerSummary planned = plan(task.planningTask(), options);
    const double plan_seconds = seconds(start);
    const SequenceOutcome& best = planned.best();
    std::string sequence;
    for (const GraspStep& step : best.sequence) sequence += fmt::format("[{}]", fmt::join(step.points, ","));
    fmt::print("\n{}: plan seed {}, plan {} in {:.1f} s, cost {:.4g}\n", name, task.ensemble.seed, sequence,
               plan_seconds, best.cost);
    fmt::print("motion study (nominal rope):\n");
    motionStudy(task, best);
    fmt::print("{:<18} {:>22} {:>22} {:>10} {:>10} {:>10} {:>10} {:>12} {:>10}\n", "mode",
               "within 1 cm (95 % CI)", "within 5 mm (95 % CI)", "mean cost", "mean rms", "max rms",
               "replan s", "replan/plan", "calib s");
    std::fflush(stdout);
    for (const std::string& mode : modes) {
      int successes = 0, within_5mm = 0;
      double cost = 0.0, mean_rms = 0.0, max_rms = 0.0, replan_seconds = 0.0, calibrate_seconds = 0.0;
      int replans = 0, told = 0, asked = 0;
      ImageStats images;
      std::vector<std::string> per_rope;
      std::vector<double> look_seconds, step_seconds;
      int at_task_step = 0;
      for (int r = 0; r < ropes; ++r) {
        const RealRope real = makeRealRope(task, seed, r, fine, spread);
        const Outcome o = execute(task, options, best, real, mode, noise, replan_budget, seed, r, camera);
        if (o.rms < 0.01) ++successes;
        if (o.rms < 0.005) ++within_5mm;
        cost += o.cost / ropes;
        mean_rms += o.rms / ropes;
        max_rms = std::max(max_rms, o.rms);
        replan_seconds += o.replan_seconds;
        calibrate_seconds += o.calibrate_seconds / ropes;
        replans += o.replans;
        look_seconds.insert(look_seconds.end(), o.look_seconds.begin(), o.look_seconds.end());
        at_task_step += o.at_task_step;
        step_seconds.insert(step_seconds.end(), o.step_seconds.begin(), o.step_seconds.end());
        per_rope.push_back(fmt::format("{:.1f}", 1e3 * o.rms));
        told += o.told;
        asked += o.asked;
        images.observations += o.images.observations;
        images.failures += o.images.failures;
        images.error_mm.insert(images.error_mm.end(), o.images.error_mm.begin(), o.images.error_mm.end());
        images.endpoint_mm.insert(images.endpoint_mm.end(), o.images.endpoint_mm.begin(),
                                  o.images.endpoint_mm.end());
        images.observe_seconds += o.images.observe_seconds;
        images.render_seconds += o.images.render_seconds;
        images.messages.insert(images.messages.end(), o.images.messages.begin(), o.images.messages.end());
      }
      const double per_replan = replans > 0 ? replan_seconds / replans : 0.0;
      const auto share = [ropes](int k) {
        const auto [low, high] = dloplan::bench::wilsonInterval(k, ropes);
        return fmt::format("{}/{} {:.0f}% ({:.0f}-{:.0f})", k, ropes, 100.0 * k / ropes, 100.0 * low,
                           100.0 * high);
      };
      fmt::print("{:<18} {:>22} {:>22} {:>10.4g} {:>8.2f}mm {:>8.2f}mm {:>10.2f} {:>11.1f}% {:>10.2f}\n",
                 mode, share(successes), share(within_5mm), cost, 1e3 * mean_rms, 1e3 * max_rms, per_replan,
                 100.0 * per_replan / plan_seconds, calibrate_seconds);
      fmt::print("  RMS per rope (mm): {}\n", fmt::join(per_rope, " "));
      const auto times = [](const std::vector<double>& v) {
        if (v.empty()) return std::string("none");
        double sum = 0.0;
        for (const double t : v) sum += t;
        return fmt::format("median {:.3f} s, mean {:.3f} s, max {:.3f} s over {}", median(v), sum / v.size(),
                           *std::max_element(v.begin(), v.end()), v.size());
      };
      if (!look_seconds.empty() || !step_seconds.empty())
        fmt::print("  replan before the first step: {}; after a step: {}; {} of {} at the task's step\n",
                   times(look_seconds), times(step_seconds), at_task_step, replans);
      if (asked > 0)
        fmt::print("  calibration told {} of {} parameters (the others kept the task's)\n", told, asked);
      if (parseMode(mode).images) {
        const double frames = std::max(1, images.observations);
        const auto largest = [](const std::vector<double>& v) {
          return v.empty() ? std::numeric_limits<double>::quiet_NaN() : *std::max_element(v.begin(), v.end());
        };
        fmt::print(
            "  images: {} observed, {} observation failures (fell back to the noisy polyline); centreline "
            "error "
            "to the true rope: median {:.2f} mm, max {:.2f} mm (ends: median {:.2f} mm, max {:.2f} mm); "
            "observe "
            "{:.0f} ms per frame (render {:.0f} ms)\n",
            images.observations, images.failures, median(images.error_mm), largest(images.error_mm),
            median(images.endpoint_mm), largest(images.endpoint_mm), 1e3 * images.observe_seconds / frames,
            1e3 * images.render_seconds / frames);
        for (const std::string& m : images.messages) fmt::print("  observation failure: {}\n", m);
      }
      std::fflush(stdout);
    }
    if (!animate.empty() && name == tasks.front()) {
      writeAnimation(animate, task, options, best, makeRealRope(task, seed, animate_rope, fine, spread),
                     animate_rope, animate_mode, noise, replan_budget, seed, camera);
    }
  }
  return 0;
}
