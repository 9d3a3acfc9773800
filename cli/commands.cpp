#include "commands.hpp"
#include "file_arguments.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <sstream>

#include "dloplan/common/error.hpp"
#include "dloplan/common/system_memory.hpp"
#include "dloplan/io/atomic_file.hpp"
#include "dloplan/io/evaluation_file.hpp"
#include "dloplan/io/export.hpp"
#include "dloplan/io/observation.hpp"
#include "dloplan/io/plan.hpp"
#include "dloplan/io/task.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/planner/memory.hpp"
#include "dloplan/planner/replan.hpp"
#include "dloplan/problem/ensemble.hpp"
#include "dloplan/problem/evaluation.hpp"
#include "dloplan/refine/calibration.hpp"
#include "dloplan/render/animation.hpp"
#include "dloplan/render/convergence.hpp"
#include "dloplan/render/render.hpp"
#include "dloplan/render/sweep.hpp"

#include <unistd.h>

#include <atomic>
#include <csignal>

namespace dloplan::cli {

namespace {

// renderFormatFor, with .html named among the choices: render and plan --render animate too.
void pictureOrAnimation(const std::string& path, const std::string& field) {
  try {
    renderFormatFor(path, field);
  } catch (const InputError&) {
    const std::string ext = lowercaseExtension(path);
    throw InputError(field, fmt::format("{}: unknown picture format \"{}\"; use .png, .svg, .pdf or .html",
                                        path, ext.empty() ? "(no extension)" : ext));
  }
}

void printWarnings(const Task& task, const std::string& path, bool quiet) {
  if (quiet) return;
  for (const std::string& w : task.warnings) fmt::print(stderr, "dloplan: warning: {}: {}\n", path, w);
}

// Says what went wrong in a rollout that left the model's range (torn, folded, diverged...).
void printHealth(const RolloutHealth& health, double dt, const std::string& what, bool quiet) {
  if (quiet) return;
  for (const std::string& line : health.describe(dt))
    fmt::print(stderr, "dloplan: warning: {}: {}\n", what, line);
}

}  // namespace

// A task, a plan for it and the schedule that runs the plan under the task.
struct TaskAndPlan {
  Task task;
  Plan plan;
  ControlSchedule schedule;
};

TaskAndPlan loadTaskAndPlan(const std::string& task_path, const std::string& plan_path, bool quiet) {
  Task task = loadNamed(task_path, [](const std::string& p) { return loadTask(p); });
  Plan plan = loadNamed(plan_path, [](const std::string& p) { return loadPlan(p); });
  printWarnings(task, task_path, quiet);
  ControlSchedule schedule = loadNamed(plan_path, [&](const std::string&) { return plan.schedule(task); });
  return {std::move(task), std::move(plan), std::move(schedule)};
}

int runSimulate(const SimulateArgs& args) {
  if (args.every < 1) throw InputError("--every", fmt::format("must be at least 1, got {}", args.every));
  refuseOverwritingInput(args.output, {args.task, args.plan});
  const auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, args.quiet);

  const RodSystem system = nominalSystem(task.material, task.rope());
  const Dynamics integrator = task.dynamics();
  const Trajectory trajectory =
      recordTrajectory(integrator, system.rod, system.initial, schedule, plan.theta, args.every);
  printHealth(trajectory.health, task.dt, "simulate", args.quiet);
  if (trajectory.diverged && !args.quiet) {
    fmt::print(stderr,
               "dloplan: warning: simulate: the trajectory stops at its last finite frame, t = {:.3f} s\n",
               trajectory.frames.back().time);
  }
  writeFileAtomically(args.output, trajectoryToJson(trajectory));
  if (!args.quiet) {
    fmt::print(stderr, "dloplan: wrote {} ({} frames, {:.3f} s)\n", args.output, trajectory.frames.size(),
               trajectory.frames.back().time);
  }
  return trajectory.diverged ? 3 : 0;
}

namespace {

std::string sequenceText(const GraspSequence& sequence) {
  std::string out = "[";
  for (std::size_t k = 0; k < sequence.size(); ++k) {
    out += (k > 0 ? ", [" : "[");
    for (std::size_t g = 0; g < sequence[k].points.size(); ++g) {
      out += (g > 0 ? ", " : "") + std::to_string(sequence[k].points[g]);
    }
    out += "]";
  }
  return out + "]";
}

// Set by SIGINT and SIGTERM during `plan`; the planner stops at its next check and the best
// plan so far is written. (A lock-free atomic store is async-signal-safe.)
std::atomic<bool> g_interrupted{false};
constexpr double kNoLimit = std::numeric_limits<double>::infinity();
extern "C" void onInterrupt(int /*signal*/) {
  g_interrupted.store(true);
}

void checkThreads(int threads) {
  if (threads < 0 || threads > 1024)
    throw InputError("--threads", fmt::format("must be between 0 (all cores) and 1024, got {}", threads));
}

}  // namespace

namespace {

// What `plan` and `replan` share: how the planner runs and where its plan goes.
struct PlannerRun {
  std::string task_path;
  std::string output;
  std::string render;
  int threads = 0;
  std::optional<double> time_limit;
  bool quiet = false;
  bool reproducible = false;
  const ProcessGroup* processes = nullptr;  // all run the planner; only the leader writes and prints
};
using Solve =
    std::function<PlannerSummary(const PlanningTask&, const PlannerOptions&, const PlannerCallback&)>;

// The progress lines on stderr: every coarse-search run and beam stage (on a terminal as one
// line that updates itself, otherwise the last of each round), every refinement iteration on
// a terminal, the screened candidates and the sequences done.
PlannerCallback progressPrinter(const PlanningTask& planning, bool quiet) {
  const bool terminal = !quiet && ::isatty(STDERR_FILENO) != 0;
  return [&planning, quiet, terminal](const PlannerEvent& e) {
    if (quiet) return;
    const std::string& seq = sequenceText(planning.sequences[static_cast<std::size_t>(e.sequence)]);
    if (e.kind == PlannerEvent::Kind::kRefineIteration) {
      if (!terminal) return;
      fmt::print(stderr,
                 "refine {}/{} {}  it {:3d}  cost {:.6g}  |g| {:.3g}  step {:.3g}  λ {:.2g}  {:.1f} s\n",
                 e.sequence + 1, e.num_sequences, seq, e.iteration.iteration, e.iteration.cost,
                 e.iteration.gradient_norm, e.iteration.step_norm, e.iteration.damping, e.elapsed_seconds);
    } else if (e.kind == PlannerEvent::Kind::kCoarseDone || e.kind == PlannerEvent::Kind::kPrefixDone) {
      // Runs of this round (successive halving) or beam stage, and the time left of it at the
      // pace of the runs so far.
      const double remaining = e.round_seconds / e.searched * (e.to_search - e.searched);
      const bool last = e.searched == e.to_search;
      if (!terminal && !last) return;
      const char* start = terminal ? "\r\033[K" : "";
      const char* end = terminal && !last ? "" : "\n";
      if (e.kind == PlannerEvent::Kind::kPrefixDone) {
        const GraspSequence& full = planning.sequences[static_cast<std::size_t>(e.sequence)];
        const GraspSequence prefix(full.begin(), full.begin() + e.prefix_length);
        fmt::print(
            stderr,
            "{}beam stage {}/{} [{}/{}] {}  cost {:.6g}  {:.1f} s elapsed, ~{:.0f} s left in the stage{}",
            start, e.prefix_length, e.num_stages, e.searched, e.to_search, sequenceText(prefix),
            e.sequence_cost, e.elapsed_seconds, remaining, end);
      } else {
        fmt::print(stderr,
                   "{}coarse [{}/{}] {}  cost {:.6g}  best {:.6g}  {:.1f} s elapsed, ~{:.0f} s left{}", start,
                   e.searched, e.to_search, seq, e.sequence_cost, e.best_cost, e.elapsed_seconds, remaining,
                   end);
      }
    } else if (e.kind == PlannerEvent::Kind::kScreened) {
      const double held_out = e.validation_cost;
      fmt::print(stderr,
                 "screened {}/{}: sequence {}/{} {}  cost {:.6g}{} after {} iterations  {:.1f} s elapsed\n",
                 e.candidate + 1, e.num_candidates, e.sequence + 1, e.num_sequences, seq, e.sequence_cost,
                 std::isfinite(held_out) ? fmt::format(" (held-out {:.6g})", held_out) : std::string(),
                 e.iteration.iteration, e.elapsed_seconds);
    } else {
      fmt::print(stderr, "sequence {}/{} {} done: cost {:.6g} (best {:.6g}), {:.1f} s elapsed\n",
                 e.sequence + 1, e.num_sequences, seq, e.sequence_cost, e.best_cost, e.elapsed_seconds);
    }
  };
}

// Refused up front, not killed hours later: the estimate, when it fits in the memory here.
MemoryEstimate checkPlanMemory(const PlanningTask& planning, const PlannerOptions& options,
                               const std::string& task_path) {
  const MemoryEstimate memory = estimatePlanMemory(planning, options);
  if (const auto available = availableMemoryBytes();
      available && memory.bytes > static_cast<double>(*available)) {
    loadNamed(task_path, [&](const std::string&) -> int {
      throw InputError(memory.largest().field,
                       fmt::format("the plan needs about {} of memory ({}), more than the {} available "
                                   "here; lower {}",
                                   formatBytes(memory.bytes), memory.describe(),
                                   formatBytes(static_cast<double>(*available)), memory.largest().field));
    });
  }
  return memory;
}

// SIGINT and SIGTERM set g_interrupted from now on (cleared here).
void catchInterrupts() {
  g_interrupted.store(false);
  struct sigaction action {};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// What the plan chose and how it got there, on stderr.
void printReport(const PlannerSummary& summary, const PlanningTask& planning, const PlannerRun& args) {
  const SequenceOutcome& best = summary.best();
  fmt::print(stderr, "dloplan: chose {} of {} sequences: {}\n", summary.chosen + 1, summary.sequences.size(),
             sequenceText(best.sequence));
  if (!summary.beam.empty()) {
    std::string stages;
    for (const BeamStage& stage : summary.beam) {
      stages += fmt::format("{}{} of {} {}-step prefixes", stages.empty() ? "" : ", ", stage.kept.size(),
                            stage.prefixes.size(), stage.length);
    }
    const auto searched = std::count_if(summary.sequences.begin(), summary.sequences.end(),
                                        [](const SequenceOutcome& o) { return o.coarse; });
    fmt::print(stderr, "dloplan: beam search kept {}; MPPI searched {} of the {} sequences\n", stages,
               searched, summary.sequences.size());
  }
  const auto chosen = static_cast<std::size_t>(summary.chosen);
  const bool warm = chosen < planning.warm_starts.size() && planning.warm_starts[chosen].size() != 0;
  // The beam search starts a sequence from its prefix's control.
  std::string stages = fmt::format("cost {:.6g} at {}", best.initial_cost,
                                   warm                   ? "the plan's own controls"
                                   : summary.beam.empty() ? "zero control"
                                                          : "its prefix's control");
  // With a duration range every cost includes the time term (docs/limits.md).
  if (best.coarse) stages += fmt::format(", {:.6g} after MPPI", best.mppi.final_cost + best.time_cost);
  if (best.refined) {
    stages += fmt::format(", {:.6g} after Gauss–Newton (goal term {:.6g}; {})",
                          best.refine.final_cost + best.time_cost, best.refine.final_terms.goal,
                          toString(best.refine.termination));
  }
  fmt::print(stderr, "dloplan: {}\n", stages);
  if (planning.decidesDurations()) {
    fmt::print(stderr, "dloplan: step durations {} s, chosen among {} s (time term {:.6g} of the cost)\n",
               fmt::join(best.durations, ", "), fmt::join(planning.durationLevels(), ", "), best.time_cost);
  }
  if (best.coarse) {
    // The screened candidates, best MPPI cost first.
    std::vector<const SequenceOutcome*> screened;
    for (const SequenceOutcome& o : summary.sequences) {
      if (o.refined && &o != &best) screened.push_back(&o);
    }
    std::sort(screened.begin(), screened.end(), [](const SequenceOutcome* a, const SequenceOutcome* b) {
      return a->mppi.final_cost < b->mppi.final_cost;
    });
    std::string others;
    for (const SequenceOutcome* o : screened) {
      others += fmt::format(
          "{}{} {:.6g} → {:.6g} ({} it{})", others.empty() ? "" : ", ", sequenceText(o->sequence),
          o->mppi.final_cost + o->time_cost, o->refine.final_cost + o->time_cost, o->refine.iterations.size(),
          std::isfinite(o->validation_cost) ? fmt::format(", held-out {:.6g}", o->validation_cost)
                                            : std::string());
    }
    if (!screened.empty()) {
      fmt::print(stderr, "dloplan: also screened (MPPI → Gauss–Newton): {}\n", others);
    }
  }
  fmt::print(stderr,
             "dloplan: coarse {:.2f} s ({:.3g} mass-steps), refine {:.2f} s, total {:.2f} s; wrote {}\n",
             summary.coarse_seconds, summary.rollout_mass_steps, summary.refine_seconds,
             summary.total_seconds, args.output);
  if (args.processes != nullptr && args.processes->distributed()) {
    const ProcessGroup::Traffic& traffic = args.processes->traffic();
    fmt::print(stderr,
               "dloplan: {} processes: {} collective calls, {:.3g} MB received by rank 0, {:.2f} s in them\n",
               args.processes->size(), traffic.collectives, 1e-6 * traffic.bytes_received, traffic.seconds);
  }
  if (!summary.complete()) {
    fmt::print(stderr, "dloplan: {}: the plan is the best found so far and is marked \"complete\": false\n",
               summary.message);
  }
}

// Runs `solve` on `planning` with the task's solver settings, Ctrl-C and the time limit,
// prints progress and the outcome, writes the plan (with `replan_stats` under "stats") and its
// picture. `render_task` is the task the picture is drawn for.
int solveAndWrite(const Task& task, const Task& render_task, const PlanningTask& planning,
                  const PlannerRun& args, const Solve& solve,
                  const std::optional<ReplanStats>& replan_stats = std::nullopt,
                  const std::function<void()>& after_writing = {}) {
  const bool leader = args.processes == nullptr || args.processes->leader();
  const bool quiet = args.quiet || !leader;
  PlannerOptions options = task.plannerOptions(args.threads);
  options.processes = args.processes;
  if (args.time_limit && !(*args.time_limit > 0.0)) {
    throw InputError("--time-limit",
                     fmt::format("must be a positive number of seconds, got {}", *args.time_limit));
  }
  const MemoryEstimate memory = checkPlanMemory(planning, options, args.task_path);
  catchInterrupts();
  // Ctrl-C or the time limit, whichever comes first; the clock starts with the plan.
  options.execution.stop = TerminationCondition::interrupt(&g_interrupted) ||
                           TerminationCondition::timeLimit(args.time_limit.value_or(kNoLimit));
  const PlannerSummary summary = solve(planning, options, progressPrinter(planning, quiet));
  // 130 after a signal (as a shell reports SIGINT); a time limit is a normal end.
  const bool interrupted = summary.status == PlannerStatus::kInterrupted;
  const int stopped_exit = interrupted ? 130 : 0;
  if (!leader) {  // the same plan as the leader's, which writes it
    return summary.hasResult() && std::isfinite(summary.best().cost) ? stopped_exit : (interrupted ? 130 : 3);
  }
  if (!summary.hasResult()) {
    fmt::print(stderr, "dloplan: error: stopped before any grasp sequence was searched; no plan written\n");
    return interrupted ? 130 : 3;
  }
  if (!std::isfinite(summary.best().cost)) {
    // Every rollout diverged: there is no plan worth writing (and JSON has no infinity).
    fmt::print(stderr,
               "dloplan: error: the rollouts of every sequence diverged (non-finite states); no plan "
               "written. Check the material, dt and the grasps\n");
    return 3;
  }
  PlanMemory recorded{memory.bytes, std::nullopt};
  if (const auto peak = peakResidentBytes()) recorded.peak_bytes = *peak;
  Plan result = makePlan(summary, planning, args.threads, args.reproducible, recorded);
  result.stats->replan = replan_stats;
  // How many processes planned: like the thread count, not part of a reproducible plan, which
  // is the same for any number of them.
  if (!args.reproducible) result.stats->processes = args.processes != nullptr ? args.processes->size() : 1;
  writeFileAtomically(args.output, planToJson(result));
  if (after_writing) after_writing();
  if (!args.quiet) {
    for (const std::string& line : summary.warnings) fmt::print(stderr, "dloplan: warning: plan: {}\n", line);
  }
  if (!args.render.empty()) {
    if (isAnimationPath(args.render)) {
      renderAnimationToFile(render_task, result, AnimationOptions{}, args.render);
    } else {
      renderPlanToFile(render_task, result, RenderOptions{}, args.render);
    }
    if (!args.quiet) fmt::print(stderr, "dloplan: wrote {}\n", args.render);
  }
  if (!args.quiet) printReport(summary, planning, args);
  return stopped_exit;
}

void checkRenderPath(const std::string& render, const std::string& output,
                     std::initializer_list<std::string> inputs) {
  if (render.empty()) return;
  if (!isAnimationPath(render)) pictureOrAnimation(render, "--render");  // before planning
  refuseOverwritingInput(render, inputs);
  if (render == output) throw InputError("--render", "must differ from -o");
}

}  // namespace

int runPlan(const PlanArgs& args, const ProcessGroup& processes) {
  checkThreads(args.threads);
  refuseOverwritingInput(args.output, {args.task});
  checkRenderPath(args.render, args.output, {args.task});
  Task task = loadNamed(args.task, [](const std::string& p) { return loadTask(p); });
  if (args.seed) task.ensemble.seed = *args.seed;
  printWarnings(task, args.task, args.quiet || !processes.leader());
  const PlannerRun run{args.task,       args.output, args.render,       args.threads,
                       args.time_limit, args.quiet,  args.reproducible, &processes};
  return solveAndWrite(task, task, task.planningTask(), run,
                       [](const PlanningTask& planning, const PlannerOptions& options,
                          const PlannerCallback& progress) { return plan(planning, options, progress); });
}

int runReplan(const ReplanArgs& args, const ProcessGroup& processes) {
  checkThreads(args.threads);
  refuseOverwritingInput(args.output, {args.task, args.plan, args.observed});
  if (!args.task_output.empty()) {
    refuseOverwritingInput(args.task_output, {args.task, args.plan, args.observed});
    if (args.task_output == args.output) throw InputError("--task-out", "must differ from -o");
  }
  checkRenderPath(args.render, args.output, {args.task, args.plan, args.observed});
  const bool quiet = args.quiet || !processes.leader();  // the others say nothing
  auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, quiet);
  if (args.seed) task.ensemble.seed = *args.seed;
  if (args.perturbation_std && !EnsembleOptions::kPerturbationStdRange.contains(*args.perturbation_std)) {
    throw InputError("--perturbation-std",
                     fmt::format("must be between 0 and π rad, got {}", *args.perturbation_std));
  }
  if (args.after < 0 || args.after >= schedule.numSteps()) {
    throw InputError("--after",
                     fmt::format("the plan has {} grasp steps, so 0 to {} of them can have run; got {}",
                                 schedule.numSteps(), schedule.numSteps() - 1, args.after));
  }
  const double rope_length = task.rest_length * (task.num_masses - 1);
  const RopeObservation observation =
      loadNamed(args.observed, [&](const std::string& p) { return loadObservation(p, rope_length); });

  const ObservedRope observed =
      observeAfterSteps(task, schedule, plan.theta, args.after, observation, "--after");
  const Eigen::Matrix2Xd rest = observed.rope.restShape();
  if (!quiet) {
    if (observed.flipped) {
      fmt::print(stderr, "dloplan: {}: the positions run from the rope's other end; reversed them\n",
                 args.observed);
    }
    fmt::print(
        stderr,
        "dloplan: observed rope after {} of {} steps: {:.3g} mm RMS from where the plan expected it{}\n",
        args.after, schedule.numSteps(), 1e3 * observed.rms_to_expected,
        observation.previous ? ", velocities from the earlier frame" : ", at rest");
  }

  const RemainingPlan remaining = remainingSteps(schedule, plan.theta, args.after);
  ReplanOptions replan_options;
  replan_options.search = args.search;
  if (args.perturbation_std) replan_options.perturbation_std = *args.perturbation_std;
  const PlanningTask original = task.planningTask();
  const PlanningTask next = replanningTask(original, observed.rope, remaining, replan_options);
  // The task of the observed rope: what simulate, evaluate and render need for the new plan.
  Task observed_task = task;
  observed_task.initial = observed.rope.shape;
  observed_task.nominal = observed.rope.shape;
  observed_task.rest = rest;
  const ReplanStats replan_stats{args.after,
                                 args.search,
                                 observed.flipped,
                                 observation.previous ? "from the earlier frame" : "at rest",
                                 observed.rms_to_expected,
                                 next.ensemble.perturbation_std};
  const PlannerRun run{args.task,       args.output, args.render,       args.threads,
                       args.time_limit, args.quiet,  args.reproducible, &processes};
  return solveAndWrite(
      task, observed_task, next, run,
      [&](const PlanningTask& /*planning*/, const PlannerOptions& options, const PlannerCallback& progress) {
        return replan(original, observed.rope, remaining, replan_options, options, progress);
      },
      replan_stats,
      [&] {
        if (args.task_output.empty()) return;  // (only the leader gets here)
        writeFileAtomically(args.task_output,
                            taskWithRope(readFile(args.task, args.task), observed.rope.shape, rest));
        if (!args.quiet)
          fmt::print(stderr, "dloplan: wrote {} (the task of the observed rope)\n", args.task_output);
      });
}

int runCalibrate(const CalibrateArgs& args) {
  std::vector<std::string> inputs = args.trials;
  inputs.push_back(args.task);
  for (const std::string& input : inputs) refuseOverwritingInput(args.output, {input});
  if (!(args.noise > 0.0 && args.noise < 1.0)) {
    throw InputError("--noise",
                     fmt::format("must be a positive number of metres below 1, got {}", args.noise));
  }
  const Task task = loadNamed(args.task, [](const std::string& p) { return loadTask(p); });
  printWarnings(task, args.task, args.quiet);
  if (task.model.kind != ModelKind::kFull) {
    throw InputError(args.task + ": model",
                     "calibration fits the full model's rod; remove \"model\": \"abstracted\"");
  }
  CalibrationOptions options;
  options.noise = args.noise;
  options.parameters.clear();
  std::stringstream names(args.fit);
  for (std::string name; std::getline(names, name, ',');) {
    const auto parameter = rodParameterFromString(name);
    if (!parameter) {
      throw InputError("--fit",
                       fmt::format("unknown rod parameter \"{}\"; choose from bending_stiffness, friction, "
                                   "stretch_stiffness, friction_smoothing, mass, bending_damping, "
                                   "stretch_damping",
                                   name));
    }
    if (std::find(options.parameters.begin(), options.parameters.end(), *parameter) !=
        options.parameters.end()) {
      throw InputError("--fit", fmt::format("{} is named twice", name));
    }
    if (!(valueOf(task.material, *parameter) > 0.0)) {
      throw InputError("--fit",
                       fmt::format("{} is 0 in the task; give rod.{} a positive starting value (it is "
                                   "fitted by its logarithm)",
                                   name, name));
    }
    options.parameters.push_back(*parameter);
  }
  if (options.parameters.empty()) throw InputError("--fit", "names no parameter");
  std::vector<CalibrationTrial> trials;
  for (const std::string& path : args.trials) {
    const TrialFile file = loadNamed(path, [&](const std::string& p) { return loadTrial(p, task); });
    if (file.flipped > 0 && !args.quiet) {
      fmt::print(stderr, "dloplan: {}: {} frame(s) listed from the rope's other end; reversed them\n", path,
                 file.flipped);
    }
    trials.push_back(file.trial);
  }
  const CalibrationSummary summary = calibrate(task.material, task.dt, trials, options);
  writeFileAtomically(args.output, calibrationToJson(summary, args.trials));
  if (!args.quiet) {
    for (const CalibrationSummary::Parameter& p : summary.parameters) {
      const std::string spread = std::isfinite(p.relative_std)
                                     ? fmt::format("± {:.2g} %", 100.0 * p.relative_std)
                                     : std::string("unbounded");
      if (p.identifiable) {
        fmt::print("{:<19} {:.4g} → {:.4g} ({})\n", toString(p.parameter), p.start, p.value, spread);
      } else {
        fmt::print("{:<19} not identifiable: {} ({}; the fit found {:.4g}); kept at {:.4g}\n",
                   toString(p.parameter), p.reason, spread, p.estimate, p.value);
      }
    }
    fmt::print("residual RMS {:.3g} mm over {} trial(s); {} iterations, {}; {:.2f} s\n",
               1e3 * summary.residual_rms, trials.size(), summary.iterations, summary.termination,
               summary.seconds);
    fmt::print(stderr, "dloplan: wrote {}\n", args.output);
  }
  return 0;
}

namespace {

std::string millimetres(double metres) {
  return std::isfinite(metres) ? fmt::format("{:.3g} mm", 1e3 * metres) : std::string("-");
}

// One line of `evaluate`'s summary.
std::string evaluationLine(const EvaluationResult& r) {
  const int successes = static_cast<int>(std::lround(r.success_rate * r.systems));
  return fmt::format(
      "success {:.0f} % ({} of {} within {} RMS), RMS median {}, p90 {}, max {}; terminal cost {:.4g} ± "
      "{:.4g}{}",
      100.0 * r.success_rate, successes, r.systems, millimetres(r.tolerance), millimetres(r.median_rms),
      millimetres(r.p90_rms), millimetres(r.max_rms), r.mean_terminal_cost, r.std_terminal_cost,
      r.diverged > 0 ? fmt::format(" ({} diverged)", r.diverged) : "");
}

}  // namespace

int runEvaluate(const EvaluateArgs& args) {
  checkThreads(args.threads);
  if (args.systems < 1 || args.systems > 100000) {
    throw InputError("--systems", fmt::format("must be between 1 and 100000, got {}", args.systems));
  }
  if (args.perturbation_std && !EnsembleOptions::kPerturbationStdRange.contains(*args.perturbation_std)) {
    throw InputError("--perturbation-std",
                     fmt::format("must be between 0 and pi rad, got {}", *args.perturbation_std));
  }
  if (args.material_std && !EnsembleOptions::kMaterialStdRange.contains(*args.material_std)) {
    throw InputError("--material-std", fmt::format("must be between 0 and 2, got {}", *args.material_std));
  }
  if (!(args.tolerance > 0.0) || !std::isfinite(args.tolerance)) {
    throw InputError("--tolerance", fmt::format("must be a positive distance in m, got {}", args.tolerance));
  }
  std::optional<Placement> placement;
  if (!args.placement.empty()) placement = readPlacement(args.placement, "--placement");
  if (!args.plot.empty()) {
    if (!args.sweep) throw InputError("--plot", "draws a sweep: add --sweep");
    renderFormatFor(args.plot, "--plot");
    refuseOverwritingInput(args.plot, {args.task, args.plan, args.compare});
    if (args.plot == args.output) throw InputError("--plot", "must differ from -o");
  }
  if (!args.compare.empty() && args.plot.empty()) throw InputError("--compare", "is drawn by --plot: add it");
  refuseOverwritingInput(args.output, {args.task, args.plan, args.compare});
  const auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, args.quiet);
  std::vector<SweepPoint> compared;
  if (!args.compare.empty())
    compared = loadNamed(args.compare, [](const std::string& p) { return loadSweep(p); });

  EvaluationReport report;
  report.dt = task.dt;
  EvaluationOptions& options = report.options;
  options.systems = task.ensemble;
  options.systems.systems = args.systems;
  if (args.seed) options.systems.seed = *args.seed;
  if (args.perturbation_std) options.systems.perturbation_std = *args.perturbation_std;
  if (args.material_std) options.systems.bending_std = options.systems.friction_std = *args.material_std;
  if (placement) options.systems.placement = *placement;
  options.tolerance = args.tolerance;
  options.threads = args.threads;
  const Dynamics dynamics = task.dynamics();
  report.result = evaluateControl(dynamics, task.material, task.rope(), task.target, task.weights.goal,
                                  schedule, plan.theta, options);
  const EvaluationResult& r = report.result;
  const std::string what = fmt::format("evaluate (worst of {} systems)", r.systems);
  printHealth(r.health, task.dt, what, args.quiet);
  if (r.diverged == r.systems) {
    fmt::print(
        stderr,
        "dloplan: error: the rollouts of all {} systems diverged (non-finite states); nothing written. "
        "Check the plan, the material and dt\n",
        r.systems);
    return 3;
  }
  if (args.sweep) {
    report.sweep = evaluateSweep(dynamics, task.material, task.rope(), task.target, task.weights.goal,
                                 schedule, plan.theta, options, kDefaultSweep);
  }
  writeFileAtomically(args.output, evaluationToJson(report));
  if (!args.plot.empty()) {
    std::vector<SweepCurve> curves{{std::filesystem::path(args.plan).filename().string(), report.sweep}};
    if (!compared.empty())
      curves.push_back({std::filesystem::path(args.compare).filename().string(), compared});
    renderSweepToFile(curves, SweepPlotOptions{}, args.plot);
  }
  if (!args.quiet) {
    const EnsembleOptions& s = options.systems;
    fmt::print("{} new ropes (σ {:g} rad, α std {:g}, μ std {:g}, {}, seed {}): {}\n", r.systems,
               s.perturbation_std, s.bending_std, s.friction_std, toString(s.placement), s.seed,
               evaluationLine(r));
    for (const SweepPoint& p : report.sweep) {
      fmt::print("  σ {:<6g} {}\n", p.perturbation_std, evaluationLine(p.result));
    }
    fmt::print(stderr, "dloplan: wrote {}{}\n", args.output, args.plot.empty() ? "" : " and " + args.plot);
  }
  return 0;
}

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
    const auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, args.quiet);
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
  const auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, args.quiet);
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

int runExport(const ExportArgs& args) {
  const ExportFormat format = exportFormatFor(args.output, "-o");
  if (!std::isfinite(args.rate) || !(args.rate > 0.0)) {
    throw InputError("--rate",
                     fmt::format("must be a positive number of samples per second, got {}", args.rate));
  }
  refuseOverwritingInput(args.output, {args.task, args.plan});
  const auto [task, plan, schedule] = loadTaskAndPlan(args.task, args.plan, args.quiet);

  const RodSystem system = nominalSystem(task.material, task.rope());
  const Dynamics integrator = task.dynamics();
  const GripperExport exported =
      exportGrippers(integrator, system.rod, system.initial, schedule, plan.theta, args.rate, "--rate");
  printHealth(exported.health, task.dt, "export", args.quiet);
  if (exported.diverged) {
    // A robot must never get a motion the model could not follow.
    fmt::print(stderr,
               "dloplan: error: the rollout diverged (positions became non-finite); no gripper trajectories "
               "written. Check the plan, the material and dt\n");
    return 3;
  }
  if (!args.quiet && task.limits.any()) {
    const std::vector<LimitViolation> violations = checkLimits(
        integrator, system.rod, system.initial, schedule, plan.theta, task.limits, plan.armAssignment(task));
    for (const std::string& line : limitWarnings(violations, task.limits))
      fmt::print(stderr, "dloplan: warning: {}\n", line);
  }
  writeFileAtomically(args.output,
                      format == ExportFormat::kCsv ? exportToCsv(exported) : exportToJson(exported));
  if (!args.quiet) {
    std::size_t samples = 0;
    for (const GripperMotion& m : exported.grippers) samples += m.samples.size();
    fmt::print(stderr, "dloplan: wrote {} ({} grippers over {} steps, {} samples at {:g} Hz, {:.3f} s)\n",
               args.output, exported.grippers.size(), schedule.numSteps(), samples, exported.rate,
               exported.final_time);
  }
  return 0;
}

}  // namespace dloplan::cli
