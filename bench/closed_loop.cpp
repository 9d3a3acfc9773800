// Closing the loop (docs/closed_loop.md): plans each task once, then runs the plan on "real"
// ropes that the planner does not know, open loop and closed loop (after every grasp step the
// camera sees the rope with noise and the rest of the plan is replanned from there), and
// reports how many end within 1 cm RMS of the target, the mean terminal cost and the times.
//
//   dloplan_bench_closed_loop [--tasks s_shape,pretzel] [--ropes 16] [--seed 1] [--noise 0.001]
//                             [--fine 1] [--modes open,replan,first] [--replan-std RAD]
//                             [--spread 1] [--threads N] [--animate PATH.html] [--animate-rope K]
//                             [--animate-mode first]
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
  if (!fine) return {restingSystem(material, coarse), task.dt, 1};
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
  return {sequence, schedule.duration(), schedule.pieces(), real.dt, schedule.settle()};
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
};

// Runs the plan on the real rope; with replanning, observes and replans after every step.
Outcome execute(const Task& task, const PlannerOptions& options, const GraspSequence& sequence,
                const Eigen::VectorXd& theta, const RealRope& real, const std::string& mode, double noise,
                double replan_std, std::uint64_t seed, int rope, Recording* recording = nullptr) {
  PlanningTask planning = task.planningTask();
  const Dynamics real_dynamics = Dynamics::make(ModelSettings{}, real.dt);
  RodSystem state = real.system;
  ControlSchedule schedule = task.schedule(sequence);
  Eigen::VectorXd controls = theta;
  NominalRope model_rope = task.rope();
  // The rest shape the replans assume: the task's (the model's rope), or the rope as the camera
  // saw it at rest before the plan (calibrated).
  Eigen::Matrix2Xd rest = task.nominal;
  Outcome outcome;
  const int frame_gap = static_cast<int>(std::lround(1.0 / 30.0 / real.dt));
  ReplanOptions replan_options;
  replan_options.search = mode == "search";
  replan_options.perturbation_std = replan_std;
  int elapsed = 0;  // real time steps run so far
  if (mode == "calibrated") {
    // Three exploratory drags of the rope as it lies (laid back the same way after each), α and
    // μ fitted to them (those the fit tells; the others keep the task's values).
    const auto start = std::chrono::steady_clock::now();
    std::vector<CalibrationTrial> trials;
    const std::vector<dloplan::bench::ExplorationMotion> motions = dloplan::bench::explorationMotions();
    for (std::size_t k = 0; k < motions.size(); ++k) {
      trials.push_back(dloplan::bench::recordExploration(real.system, real.dt, real.scale, task.num_masses,
                                                         task.rest_length, task.dt, motions[k], noise, seed,
                                                         1000 * rope + static_cast<int>(k)));
    }
    CalibrationOptions calibration;
    calibration.noise = std::max(noise, 1e-6);
    const CalibrationSummary fit = calibrate(task.material, task.dt, trials, calibration);
    planning.material = fit.material;
    for (const CalibrationSummary::Parameter& p : fit.parameters) outcome.told += p.identifiable ? 1 : 0;
    outcome.asked = static_cast<int>(fit.parameters.size());
    outcome.calibrate_seconds = seconds(start);
  }
  if (mode == "calibrated" || mode == "first") {
    // The whole plan refined from the rope as the camera sees it before the first step.
    RopeObservation observation;
    Eigen::Matrix2Xd still = Eigen::Matrix2Xd::Zero(2, real.system.initial.x.cols());
    for (int k = 0; k < dloplan::bench::kStillFrames; ++k) {
      still += noisy(real.system.initial.x, noise, seed, rope, 100 + k) / dloplan::bench::kStillFrames;
    }
    observation.points = still;
    if (recording != nullptr) recording->observations.push_back({0, still});
    // The rope lies at rest: the observed shape is its rest shape too, for this replan and the
    // later ones.
    const ObservedRope observed = observeRope(observation, task.nominal, task.nominal, task.rest_length);
    rest = observed.rope.shape;
    model_rope = NominalRope(rest);
    const auto replan_start = std::chrono::steady_clock::now();
    const PlannerSummary summary =
        replan(planning, model_rope, remainingSteps(schedule, controls, 0), replan_options, options);
    outcome.replan_seconds += seconds(replan_start);
    ++outcome.replans;
    controls = summary.best().theta;
  }
  for (int step = 0; mode != "open" && step + 1 < static_cast<int>(sequence.size()); ++step) {
    // One step on the real rope, remembering the frame 1/30 s before its end.
    const ControlSchedule on_real = realSchedule(schedule, real);
    const int until = on_real.stepsPerGrasp();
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
    RopeObservation observation;
    observation.points = noisy(end.x, noise, seed, rope, 2 * step);
    if (recording != nullptr) recording->observations.push_back({elapsed, observation.points});
    if (mode == "velocity") {
      observation.previous = noisy(before.x, noise, seed, rope, 2 * step + 1);
      observation.seconds_before = frame_gap * real.dt;
    }
    // Where the model expects the rope (which tells the observation's direction).
    const RodState expected =
        stateAfterSteps(task.dynamics(), nominalSystem(planning.material, model_rope), schedule, controls, 1);
    const ObservedRope observed = observeRope(observation, expected.x, rest, task.rest_length);
    model_rope = observed.rope;
    const RemainingPlan remaining = remainingSteps(schedule, controls, 1);
    const auto start = std::chrono::steady_clock::now();
    const PlannerSummary summary = replan(planning, observed.rope, remaining, replan_options, options);
    outcome.replan_seconds += seconds(start);
    ++outcome.replans;
    schedule = task.schedule(summary.best().sequence);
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
void motionStudy(const Task& task, const GraspSequence& sequence, const Eigen::VectorXd& theta) {
  const Dynamics dynamics = task.dynamics();
  const ControlSchedule schedule = task.schedule(sequence);
  const RodSystem nominal = nominalSystem(task.material, task.rope());
  const RolloutResult truth = simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta);
  for (int k = 1; k < schedule.numSteps(); ++k) {
    const int until = k * schedule.stepsPerGrasp();
    const int gap = static_cast<int>(std::lround(1.0 / 30.0 / task.dt));
    RodState end, before;
    (void)simulateRollout(dynamics, nominal.rod, nominal.initial, schedule, theta,
                          [&](int t, const RodState& s, std::span<const GripperCommand> /*commands*/) {
                            if (t == until - gap) before = s;
                            if (t == until) end = s;
                          });
    const RemainingPlan remaining = remainingSteps(schedule, theta, k);
    const ControlSchedule rest_schedule = task.schedule(remaining.sequence);
    const auto finalFrom = [&](const Eigen::Matrix2Xd& velocity) {
      const RodSystem restart = nominalSystem(task.material, NominalRope(end.x, task.nominal, velocity));
      return simulateRollout(dynamics, restart.rod, restart.initial, rest_schedule, remaining.theta)
          .final_state.x;
    };
    const Eigen::Matrix2Xd exact = finalFrom(end.v);
    const Eigen::Matrix2Xd at_rest = finalFrom(Eigen::Matrix2Xd::Zero(2, end.x.cols()));
    const Eigen::Matrix2Xd estimated = finalFrom((end.x - before.x) / (gap * task.dt));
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
                    double noise, double replan_std, std::uint64_t seed) {
  Recording closed, open;
  closed.frame_steps = open.frame_steps = static_cast<int>(std::lround(0.02 / real.dt));  // 50 fps
  const Outcome c =
      execute(task, options, best.sequence, best.theta, real, mode, noise, replan_std, seed, rope, &closed);
  const Outcome o =
      execute(task, options, best.sequence, best.theta, real, "open", noise, replan_std, seed, rope, &open);
  if (closed.steps != open.steps) throw std::logic_error("the open and closed runs have other frames");
  Animation a;
  const std::string loop = mode == "first"        ? "replanned before the first step and after every step"
                           : mode == "calibrated" ? "calibrated, then replanned before and after every step"
                                                  : "replanned after every step";
  a.description = fmt::format(
      "{} — a \"real\" rope the planner does not know{}, camera noise {:g} mm: {} (RMS {:.1f} mm from the "
      "target) and open loop (faint, {:.1f} mm)",
      task.description, real.scale > 1 ? " (2N − 1 masses, every other one drawn)" : "", 1e3 * noise, loop,
      1e3 * c.rms, 1e3 * o.rms);
  a.dt = real.dt;
  a.frame_steps = closed.frame_steps;
  a.steps = closed.steps;
  a.systems = {std::move(closed.frames), std::move(open.frames)};
  a.diverged = {false, false};
  a.initial = a.systems.front().front();
  a.target = task.target;
  a.sequence = best.sequence;
  const ControlSchedule schedule = task.schedule(best.sequence);
  a.duration = schedule.duration();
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
  double noise = 1e-3;
  bool fine = true;
  double spread = 1.0;  // 0: real ropes that are the nominal one (a check of the loop itself)
  double replan_std = ReplanOptions{}.perturbation_std;
  int threads = 0;
  std::string animate;
  int animate_rope = 0;
  std::string animate_mode = "first";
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
    else if (flag == "--noise")
      noise = std::stod(value);
    else if (flag == "--fine")
      fine = value != "0";
    else if (flag == "--threads")
      threads = std::stoi(value);
    else if (flag == "--replan-std")
      replan_std = std::stod(value);
    else if (flag == "--spread")
      spread = std::stod(value);
    else if (flag == "--animate")
      animate = value;
    else if (flag == "--animate-rope")
      animate_rope = std::stoi(value);
    else if (flag == "--animate-mode")
      animate_mode = value;
    else {
      fmt::print(stderr, "unknown option {}\n", flag);
      return 2;
    }
  }
  fmt::print(
      "machine: {}, {} hardware threads; threads {}; {} real ropes, seed {}, noise {:g} m, spread {:g}, "
      "replan σ {:g} rad, {}\n",
      dloplan::bench::cpuModel(), std::thread::hardware_concurrency(), threads, ropes, seed, noise, spread,
      replan_std, fine ? "fine real ropes (2N - 1 masses, dt 5e-4)" : "real ropes of the model's resolution");
  for (const std::string& name : tasks) {
    const std::string file =
        name.ends_with(".json") ? name : std::string(DLOPLAN_SOURCE_DIR) + "/examples/" + name + ".json";
    const Task task = loadTask(file);
    const PlannerOptions options = task.plannerOptions(threads);
    const auto start = std::chrono::steady_clock::now();
    const PlannerSummary planned = plan(task.planningTask(), options);
    const double plan_seconds = seconds(start);
    const SequenceOutcome& best = planned.best();
    std::string sequence;
    for (const GraspStep& step : best.sequence) sequence += fmt::format("[{}]", fmt::join(step.points, ","));
    fmt::print("\n{}: plan {} in {:.1f} s, cost {:.4g}\n", name, sequence, plan_seconds, best.cost);
    fmt::print("motion study (nominal rope):\n");
    motionStudy(task, best.sequence, best.theta);
    fmt::print("{:<10} {:>8} {:>10} {:>10} {:>10} {:>12} {:>14} {:>10}\n", "mode", "success", "mean cost",
               "mean rms", "max rms", "replan s", "replan/plan", "calib s");
    for (const std::string& mode : modes) {
      int successes = 0;
      double cost = 0.0, mean_rms = 0.0, max_rms = 0.0, replan_seconds = 0.0, calibrate_seconds = 0.0;
      int replans = 0, told = 0, asked = 0;
      std::vector<std::string> per_rope;
      for (int r = 0; r < ropes; ++r) {
        const RealRope real = makeRealRope(task, seed, r, fine, spread);
        const Outcome o =
            execute(task, options, best.sequence, best.theta, real, mode, noise, replan_std, seed, r);
        if (o.rms < 0.01) ++successes;
        cost += o.cost / ropes;
        mean_rms += o.rms / ropes;
        max_rms = std::max(max_rms, o.rms);
        replan_seconds += o.replan_seconds;
        calibrate_seconds += o.calibrate_seconds / ropes;
        replans += o.replans;
        per_rope.push_back(fmt::format("{:.1f}", 1e3 * o.rms));
        told += o.told;
        asked += o.asked;
      }
      const double per_replan = replans > 0 ? replan_seconds / replans : 0.0;
      fmt::print("{:<10} {:>7.0f}% {:>10.4g} {:>9.2f}mm {:>9.2f}mm {:>12.2f} {:>13.1f}% {:>10.2f}\n", mode,
                 100.0 * successes / ropes, cost, 1e3 * mean_rms, 1e3 * max_rms, per_replan,
                 100.0 * per_replan / plan_seconds, calibrate_seconds);
      fmt::print("  RMS per rope (mm): {}\n", fmt::join(per_rope, " "));
      if (asked > 0)
        fmt::print("  calibration told {} of {} parameters (the others kept the task's)\n", told, asked);
      std::fflush(stdout);
    }
    if (!animate.empty() && name == tasks.front()) {
      writeAnimation(animate, task, options, best, makeRealRope(task, seed, animate_rope, fine, spread),
                     animate_rope, animate_mode, noise, replan_std, seed);
    }
  }
  return 0;
}
